"""Derive the equivalent motorcycle of Amati et al. (2011) by Kane's method and
write the numeric module ``ttw_core/models/_sharp71_generated.py``.

Run from the repository root::

    python tools/derive_sharp71.py            # writes the module
    python tools/derive_sharp71.py --check    # only compares with the hand derivation

This is an independent derivation of ``ttw_core/models/sharp71.py::build_parts``
(the hand Newton-Euler derivation) extended by optional coordinates:

* ``frame_twist`` (theta): the steering head H, carrying the steered front body
  B1, rotates relative to the rear frame R about an axis normal to the steering
  axis in the plane of symmetry (direction x1 = (cos eta, 0, sin eta)) that
  crosses the steering axis at height ``h_twist`` (Sharp & Alstead 1980; Amati
  2011 Sect. 3.1, Table 3); spring ``k_twist``, damper ``c_twist``.
* ``front_lateral_flex`` (yf): H translates along R's lateral axis; spring
  ``k_flex``, damper ``c_flex``. (The twist axis moves with it.)
* ``rider_lean`` (phr): the rider's upper body D (mass ``m_r``, central
  inertia ``Jr_x, Jr_z, Jr_xz``, centre of mass ``x_r`` ahead of G at height
  ``h_r``) hinged to R about the longitudinal axis at height ``h_hinge``;
  spring ``k_r``, damper ``c_r``. Its mass and inertia are *taken out of* the
  rear body so the totals of Table 4 are unchanged.

Model (the same physics as the hand derivation; every sign as in sharp71.py):

* ISO axes, x forward, y left, z up. Frames: N (ground), Y (yaw psi about z,
  rate r), R (roll phi about the ground line Y.x through O, the ground point
  below the total centre of mass G), H (twist), B1 (steer delta about the
  steering axis s = (-sin eta, 0, cos eta) of H), D (rider lean about R.x).
* Generalised speeds u = (v, r, phi', delta', theta', yf', phr') with v the
  lateral velocity of O in the yawing frame: ``v_O = V Y.x + v Y.y`` at the
  constant forward speed V (a parameter).
* Bodies: rear body (total minus front minus rider), front body B1 (m1, central
  inertia J1x, J1y, J1z, J1xz in (x1, y1, s)), rider D, and two massless rotors
  (front, rear) with polar inertia Jp1, Jp2 spinning at V/R01, V/R02 relative
  to their carriers (their transverse inertia is already in B1 and R).
* Geometry from the equivalent parameters: G1 = (c1, 0, h1); the steering
  axis passes at distance e behind G1 (normal to the axis); the front contact
  material point P1 = (a, 0, 0) lies at the normal trail e1 behind the axis.
  Table 4's lever arms are not those of a single rigid geometry (the mismatch
  e + e1 - (c1 - a) cos eta - h1 sin eta is 5.7 mm for the 29 mm trail and
  differs for 15 / 46 mm since only e1 changes); like the hand derivation we
  keep e (mass offset) and e1 (trail) independent: P1 pivots about the line
  parallel to the steering axis at distance e1 ahead of it (fixed in H). For
  consistent data the two lines coincide and B1 is one rigid body.
* Loads: gravity at each centre of mass; static normal loads Fz1, Fz2 (vertical,
  constant) applied at the geometric contact points C_i = P_i - rt gamma_i Y.y
  (crown-radius migration, Eq. 4; gamma_i the camber of wheel i) as points of
  the wheel's carrier; tyre side forces Fy_i along Y.y at C_i and aligning
  moments Mz_i about z on the carrier; the steering torque T and the damping
  c_delta between B1 and H; the joint springs and dampers between H/R and D/R.
* Tyre kinematics: slip alpha_i = (heading of the wheel's ground line relative
  to Y) - (lateral velocity of the contact material point)/V; camber gamma_i
  = (axle . N.z).

Linearisation about straight running (q = u = 0, loads Fy = Mz = T = 0):
``M q'' + (C0 + V C1) q' + K q = F T + wF^T Fy + wM^T Mz`` with
``alpha = sq q + sqd q' / V`` and ``gamma = gq q``.
"""

from __future__ import annotations

import argparse
import datetime
import sys
import time
from pathlib import Path

import sympy as sp
from sympy.physics.mechanics import (KanesMethod, Point, ReferenceFrame, RigidBody, dynamicsymbols, inertia,
                                     outer)

ROOT = Path(__file__).resolve().parents[1]
TARGET = ROOT / "ttw_core" / "models" / "_sharp71_generated.py"

COORDINATES = ("y", "psi", "phi", "delta", "frame_twist", "front_lateral_flex", "rider_lean")
BASE_SYMBOLS = ("m", "m1", "Jx", "Jy", "Jz", "Jxz", "J1x", "J1y", "J1z", "J1xz", "a", "b", "c1", "e", "e1",
                "eta", "h", "h1", "g", "Fz1", "Fz2", "rt", "Jp1", "Jp2", "R01", "R02", "c_delta")
DOF_SYMBOLS = {
    "frame_twist": ("k_twist", "c_twist", "h_twist"),
    "front_lateral_flex": ("k_flex", "c_flex"),
    "rider_lean": ("m_r", "Jr_x", "Jr_z", "Jr_xz", "h_hinge", "h_r", "x_r", "k_r", "c_r"),
}
#: Values of the dof symbols when the dof is not active (no rider mass: the rear body is then
#: total minus front, exactly the hand derivation's bodies).
#: The whole vehicle's ``Jx, Jy, Jz, Jxz`` are its CENTRAL inertia-tensor entries (about G, z up);
#: ``ttw_core.models.sharp71.generator_values`` converts the parameter set's readings (Jx, Jy about
#: the ground below G, Jxz the product integral(x z dm)) once, through ``central_inertia_kgm2``.
NEUTRAL_VALUES = {"k_twist": 1.0, "c_twist": 0.0, "h_twist": 0.25, "k_flex": 1.0, "c_flex": 0.0,
                  "m_r": 0.0, "Jr_x": 0.0, "Jr_z": 0.0, "Jr_xz": 0.0, "h_hinge": 0.55, "h_r": 0.9, "x_r": 0.0,
                  "k_r": 1.0, "c_r": 0.0}


def derive():
    """Kane's equations of the full model, linearised. Returns (symbols, matrices dict)."""
    S = {name: sp.Symbol(name, real=True) for name in BASE_SYMBOLS}
    for names in DOF_SYMBOLS.values():
        S.update({name: sp.Symbol(name, real=True) for name in names})
    V = sp.Symbol("V", positive=True)
    m, m1, Jx, Jy, Jz, Jxz = (S[k] for k in ("m", "m1", "Jx", "Jy", "Jz", "Jxz"))
    J1x, J1y, J1z, J1xz = (S[k] for k in ("J1x", "J1y", "J1z", "J1xz"))
    a, b, c1, e, e1, eta, h, h1, g = (S[k] for k in ("a", "b", "c1", "e", "e1", "eta", "h", "h1", "g"))
    Fz1, Fz2, rt, Jp1, Jp2, R01, R02, c_delta = (S[k] for k in ("Fz1", "Fz2", "rt", "Jp1", "Jp2", "R01", "R02",
                                                                 "c_delta"))
    k_tw, c_tw, h_tw = (S[k] for k in DOF_SYMBOLS["frame_twist"])
    k_fl, c_fl = (S[k] for k in DOF_SYMBOLS["front_lateral_flex"])
    m_r, Jr_x, Jr_z, Jr_xz, h_hinge, h_r, x_r, k_r, c_r = (S[k] for k in DOF_SYMBOLS["rider_lean"])
    Fy1, Fy2, Mz1, Mz2, T = dynamicsymbols("Fy1 Fy2 Mz1 Mz2 T")

    y, psi, phi, delta, th, yf, phr = q = dynamicsymbols("y psi phi delta theta yf phr")
    v, r, wphi, wdel, wth, vyf, wphr = u = dynamicsymbols("v r wphi wdelta wtheta vyf wphr")
    kd = [qi.diff() - ui for qi, ui in zip(q, u)]
    se, ce = sp.sin(eta), sp.cos(eta)

    # -- frames ---------------------------------------------------------------------
    N = ReferenceFrame("N")
    Y = N.orientnew("Y", "Axis", (psi, N.z)); Y.set_ang_vel(N, r * N.z)
    R = Y.orientnew("R", "Axis", (phi, Y.x)); R.set_ang_vel(Y, wphi * Y.x)
    x1R = ce * R.x + se * R.z
    H = R.orientnew("H", "Axis", (th, x1R)); H.set_ang_vel(R, wth * x1R)
    sH = -se * H.x + ce * H.z
    x1H = ce * H.x + se * H.z
    B1 = H.orientnew("B1", "Axis", (delta, sH)); B1.set_ang_vel(H, wdel * sH)
    x1B = ce * B1.x + se * B1.z
    sB = -se * B1.x + ce * B1.z            # = sH (rotation about it)
    D = R.orientnew("D", "Axis", (phr, R.x)); D.set_ang_vel(R, wphr * R.x)
    W1 = B1.orientnew("W1", "Axis", (0, B1.y)); W1.set_ang_vel(B1, (V / R01) * B1.y)
    W2 = R.orientnew("W2", "Axis", (0, R.y)); W2.set_ang_vel(R, (V / R02) * R.y)

    # -- points (reference geometry in R coordinates, origin O) ---------------------------
    O = Point("O"); O.set_vel(N, V * Y.x + v * Y.y)
    # steering axis through A_G = G1_0 - e x1; twist axis crosses it at height h_tw (point Tw)
    AGx, AGz = c1 - e * ce, h1 - e * se
    t_tw = (h_tw - AGz) / ce
    Twx, Twz = AGx - t_tw * se, AGz + t_tw * ce
    Tw = O.locatenew("Tw", Twx * R.x + Twz * R.z); Tw.v2pt_theory(O, N, R)
    Tp = Tw.locatenew("Tp", yf * R.y); Tp.set_vel(R, vyf * R.y); Tp.v1pt_theory(Tw, N, R)
    AG = Tp.locatenew("AG", (AGx - Twx) * H.x + (AGz - Twz) * H.z); AG.v2pt_theory(Tp, N, H)
    G1 = AG.locatenew("G1", e * x1B); G1.v2pt_theory(AG, N, B1)
    APx, APz = a + e1 * ce, e1 * se
    AP = Tp.locatenew("AP", (APx - Twx) * H.x + (APz - Twz) * H.z); AP.v2pt_theory(Tp, N, H)
    P1 = AP.locatenew("P1", -e1 * x1B); P1.v2pt_theory(AP, N, B1)
    gam1 = B1.y.dot(N.z)
    C1 = P1.locatenew("C1", -rt * gam1 * Y.y); C1.v2pt_theory(AP, N, B1)
    P2 = O.locatenew("P2", -b * R.x); P2.v2pt_theory(O, N, R)
    gam2 = R.y.dot(N.z)
    C2 = P2.locatenew("C2", -rt * gam2 * Y.y); C2.v2pt_theory(O, N, R)
    Hh = O.locatenew("Hh", h_hinge * R.z); Hh.v2pt_theory(O, N, R)
    Gr = Hh.locatenew("Gr", x_r * D.x + (h_r - h_hinge) * D.z); Gr.v2pt_theory(Hh, N, D)
    m2 = m - m1 - m_r
    G2x = (-m1 * c1 - m_r * x_r) / m2
    G2z = (m * h - m1 * h1 - m_r * h_r) / m2
    G2 = O.locatenew("G2", G2x * R.x + G2z * R.z); G2.v2pt_theory(O, N, R)

    # -- inertia: rear body = total - front - rider (all about their centres, in R) -------
    U = outer(R.x, R.x) + outer(R.y, R.y) + outer(R.z, R.z)

    def pa(mass, rx, rz):          # point mass at (rx, 0, rz) relative to G
        rv = rx * R.x + rz * R.z
        return mass * ((rv & rv) * U - outer(rv, rv))

    x1_0, s_0 = ce * R.x + se * R.z, -se * R.x + ce * R.z
    I1_ref = J1x * outer(x1_0, x1_0) + J1y * outer(R.y, R.y) + J1z * outer(s_0, s_0) \
        + J1xz * (outer(x1_0, s_0) + outer(s_0, x1_0))
    Ir_ref = inertia(R, Jr_x, Jr_x, Jr_z, 0, 0, Jr_xz)   # pitch entry irrelevant in lateral motion
    I_tot = inertia(R, Jx, Jy, Jz, 0, 0, Jxz)
    I_rear = I_tot - I1_ref - pa(m1, c1, h1 - h) - Ir_ref - pa(m_r, x_r, h_r - h) - pa(m2, G2x, G2z - h)
    I1 = J1x * outer(x1B, x1B) + J1y * outer(B1.y, B1.y) + J1z * outer(sB, sB) \
        + J1xz * (outer(x1B, sB) + outer(sB, x1B))
    Ir = inertia(D, Jr_x, Jr_x, Jr_z, 0, 0, Jr_xz)
    bodies = [RigidBody("rear", G2, R, m2, (I_rear, G2)), RigidBody("front", G1, B1, m1, (I1, G1)),
              RigidBody("rider", Gr, D, m_r, (Ir, Gr)),
              RigidBody("rotor1", G1, W1, 0, (Jp1 * outer(B1.y, B1.y), G1)),
              RigidBody("rotor2", P2, W2, 0, (Jp2 * outer(R.y, R.y), P2))]

    # -- loads -----------------------------------------------------------------------
    Tsteer = (T - c_delta * wdel) * sH
    Ttw = -(k_tw * th + c_tw * wth) * x1R
    Ffl = -(k_fl * yf + c_fl * vyf) * R.y
    Tr = -(k_r * phr + c_r * wphr) * R.x
    loads = [(G1, -m1 * g * N.z), (G2, -m2 * g * N.z), (Gr, -m_r * g * N.z),
             (C1, Fz1 * N.z + Fy1 * Y.y), (C2, Fz2 * N.z + Fy2 * Y.y),
             (B1, Mz1 * N.z + Tsteer), (R, Mz2 * N.z - Ttw - Tr), (H, -Tsteer + Ttw),
             (Tp, Ffl), (Tw, -Ffl), (D, Tr)]

    t0 = time.time()
    kane = KanesMethod(N, q_ind=list(q), u_ind=list(u), kd_eqs=kd)
    kane.kanes_equations(bodies, loads)
    MM, forcing = kane.mass_matrix, kane.forcing
    print(f"Kane's equations: {time.time() - t0:.1f} s", file=sys.stderr)

    op = {x: 0 for x in list(q) + list(u) + [Fy1, Fy2, Mz1, Mz2, T]}
    udots = [x.diff() for x in u]

    def at_op(expr):
        return sp.simplify(expr.subs({ud: 0 for ud in udots}).subs(op))

    n = len(q)
    t0 = time.time()
    M = MM.subs(op).applyfunc(sp.simplify)
    Cfull = (-forcing.jacobian(u)).subs(op).applyfunc(sp.simplify)
    K = (-forcing.jacobian(q)).subs(op).applyfunc(sp.simplify)
    F = forcing.jacobian([T]).subs(op).applyfunc(sp.simplify)
    wF = forcing.jacobian([Fy1, Fy2]).T.subs(op).applyfunc(sp.simplify)
    wM = forcing.jacobian([Mz1, Mz2]).T.subs(op).applyfunc(sp.simplify)
    C1m = Cfull.diff(V).applyfunc(sp.simplify)
    C0m = Cfull.subs(V, 0).applyfunc(sp.simplify)
    assert (Cfull - C0m - V * C1m).applyfunc(sp.simplify) == sp.zeros(n, n), "C is not affine in V"
    assert forcing.subs(op).applyfunc(sp.simplify) == sp.zeros(n, 1), "straight running is not an equilibrium"

    # tyre kinematics
    def heading(frame):
        t = frame.y.cross(N.z)
        return t.dot(Y.y) / t.dot(Y.x)

    rows_sq, rows_sqd, rows_gq = [], [], []
    for frame, P, gam in ((B1, P1, gam1), (R, P2, gam2)):
        hd = heading(frame)
        vy = P.vel(N).dot(Y.y)
        rows_sq.append([at_op(sp.diff(hd, qi)) for qi in q])
        rows_sqd.append([at_op(-sp.diff(vy, ui)) for ui in u])
        rows_gq.append([at_op(sp.diff(gam, qi)) for qi in q])
        assert at_op(vy.diff(V)) == 0
    sq, sqd, gq = sp.Matrix(rows_sq), sp.Matrix(rows_sqd), sp.Matrix(rows_gq)
    print(f"linearisation: {time.time() - t0:.1f} s", file=sys.stderr)
    mats = {"M": M, "C0": C0m, "C1": C1m, "K": K, "F": F, "wF": wF, "wM": wM, "sq": sq, "sqd": sqd, "gq": gq}
    return S, mats


def hand_base(S):
    """The hand derivation of sharp71.build_parts, transcribed symbolically (base block).

    In the generator's central symbols: build_parts's M33 (Jx about the ground line) is
    ``Jx + m h^2`` and its yaw-roll entry (the tensor entry -Jxz_kgm2) is ``Jxz``.
    """
    m, m1, Jx, Jz, Jxz = (S[k] for k in ("m", "m1", "Jx", "Jz", "Jxz"))
    J1z, J1xz, a, b, c1, e, e1, eta, h, h1, g = (S[k] for k in ("J1z", "J1xz", "a", "b", "c1", "e", "e1", "eta",
                                                                  "h", "h1", "g"))
    Fz1, Fz2, rt, Jp1, Jp2, R01, R02, cd = (S[k] for k in ("Fz1", "Fz2", "rt", "Jp1", "Jp2", "R01", "R02",
                                                            "c_delta"))
    se, ce = sp.sin(eta), sp.cos(eta)
    ys = m1 * e * c1 + J1z * ce + J1xz * se
    rs = -m1 * e * h1 - J1z * se + J1xz * ce
    M = sp.Matrix([[m, 0, -m * h, m1 * e], [0, Jz, Jxz, ys], [-m * h, Jxz, Jx + m * h * h, rs],
                   [m1 * e, ys, rs, J1z + m1 * e * e]])
    hs1 = Jp1 / R01
    hs = hs1 + Jp2 / R02
    C1 = sp.Matrix([[0, m, 0, 0], [0, 0, hs, -hs1 * se], [0, -(m * h + hs), 0, -hs1 * ce],
                    [0, m1 * e + hs1 * se, hs1 * ce, 0]])
    C0 = sp.zeros(4, 4); C0[3, 3] = cd
    SA = m1 * g * e + Fz1 * e1
    K = sp.zeros(4, 4)
    K[2, 2] = -m * g * h + (Fz1 + Fz2) * rt
    K[2, 3] = K[3, 2] = SA - Fz1 * rt * se
    K[3, 3] = -SA * se + Fz1 * rt * se * se
    F = sp.Matrix([0, 0, 0, 1])
    wF = sp.Matrix([[1, a, 0, -e1], [1, -b, 0, 0]])
    wM = sp.Matrix([[0, 1, 0, ce], [0, 1, 0, 0]])
    sq = sp.Matrix([[0, 0, 0, ce], [0, 0, 0, 0]])
    sqd = sp.Matrix([[-1, -a, 0, e1], [-1, b, 0, 0]])
    gq = sp.Matrix([[0, 0, 1, -se], [0, 0, 1, 0]])
    return {"M": M, "C0": C0, "C1": C1, "K": K, "F": F, "wF": wF, "wM": wM, "sq": sq, "sqd": sqd, "gq": gq}


def compare_with_hand(S, mats) -> list[str]:
    """Symbolic entry-by-entry comparison of the base block with the hand derivation."""
    hand = hand_base(S)
    neutral = {S[k]: v for k, v in NEUTRAL_VALUES.items()}
    out = []
    for name, Hm in hand.items():
        G = mats[name]
        rows, cols = Hm.shape
        for i in range(rows):
            for j in range(cols):
                d = sp.simplify(sp.expand_trig((G[i, j] - Hm[i, j]).subs(neutral)))
                if d != 0:
                    out.append(f"{name}[{i},{j}]: generated - hand = {d}")
        # the rider's symbols must not enter the base block even when the rider is there
        for i in range(rows):
            for j in range(cols):
                d = sp.simplify(sp.expand_trig(G[i, j] - Hm[i, j]))
                if d != 0 and not any(f"{name}[{i},{j}]" in s for s in out):
                    out.append(f"{name}[{i},{j}] depends on dof symbols: {d}")
    return out


def emit(S, mats) -> str:
    """Plain-numpy source of the generated module."""
    names = ["M", "C0", "C1", "K", "F", "wF", "wM", "sq", "sqd", "gq"]
    entries, where = [], []
    for name in names:
        A = mats[name]
        for i in range(A.shape[0]):
            for j in range(A.shape[1]):
                if A[i, j] != 0:
                    entries.append(A[i, j]); where.append((name, i, j))
    subs, reduced = sp.cse(entries, symbols=sp.numbered_symbols("x"), optimizations="basic")
    used = sorted({str(s) for e in entries for s in e.free_symbols})
    from sympy.printing.pycode import PythonCodePrinter
    printer = PythonCodePrinter({"fully_qualified_modules": True})
    lines = []
    for sym in BASE_SYMBOLS + tuple(k for v in DOF_SYMBOLS.values() for k in v):
        if sym in used:
            lines.append(f"    {sym} = float(p[{sym!r}])")
    for lhs, rhs in subs:
        lines.append(f"    {lhs} = {printer.doprint(rhs)}")
    shapes = {name: mats[name].shape for name in names}
    for name in names:
        lines.append(f"    {name} = np.zeros({shapes[name]})")
    for (name, i, j), expr in zip(where, reduced):
        lines.append(f"    {name}[{i}, {j}] = {printer.doprint(expr)}")
    lines.append("    return {" + ", ".join(f"{n!r}: {n}" for n in names) + "}")
    body = "\n".join(lines)
    unused = sorted(set(BASE_SYMBOLS) - set(used))
    header = f'''"""GENERATED by tools/derive_sharp71.py - do not edit by hand.

Linearised equations of the equivalent motorcycle (Amati 2011 Sect. 3.4,
Appendix 2) with the optional coordinates frame_twist, front_lateral_flex and
rider_lean, derived by Kane's method (sympy.physics.mechanics); see the
generator's docstring for the model and its assumptions. Straight running at
forward speed V::

    M q'' + (C0 + V C1) q' + K q = F T + wF^T Fy + wM^T Mz,
    alpha = sq q + sqd q' / V,    gamma = gq q,

q = {COORDINATES}; rows of wF, wM, sq, sqd, gq: (front tyre, rear tyre).
Symbols not entering any entry: {unused}.
Generated {datetime.date.today().isoformat()} with sympy {sp.__version__}.
"""

import math

import numpy as np

COORDINATES = {COORDINATES!r}
BASE_SYMBOLS = {BASE_SYMBOLS!r}
DOF_SYMBOLS = {DOF_SYMBOLS!r}
NEUTRAL_VALUES = {NEUTRAL_VALUES!r}
UNUSED_SYMBOLS = {tuple(unused)!r}


def evaluate(p):
    """All matrices for symbol values ``p`` (a mapping name -> float, SI).

    Returns a dict with M, C0, C1, K ({len(COORDINATES)} x {len(COORDINATES)}), F ({len(COORDINATES)} x 1) and
    wF, wM, sq, sqd, gq (2 x {len(COORDINATES)}).
    """
'''
    return header + body + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--check", action="store_true", help="only compare with the hand derivation")
    args = ap.parse_args(argv)
    S, mats = derive()
    diffs = compare_with_hand(S, mats)
    if diffs:
        print("base block differs from the hand derivation:", file=sys.stderr)
        for d in diffs:
            print("  " + d, file=sys.stderr)
    else:
        print("base block equals the hand derivation (symbolically)", file=sys.stderr)
    if not args.check:
        TARGET.write_text(emit(S, mats))
        print(f"wrote {TARGET.relative_to(ROOT)}", file=sys.stderr)
    return 1 if diffs else 0


if __name__ == "__main__":
    sys.exit(main())
