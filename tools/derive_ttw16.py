"""Derive the 16-DOF TTW multibody model (Amati et al. 2011, Sect. 3.1-3.2, Table 2, Figs 4-5)
and the Meijaard 2007 bicycle assembled from the same building blocks, by Kane's method,
and write plain numpy code to ``ttw_core/models/_ttw16_generated.py``.

Run from the repository root::

    python tools/derive_ttw16.py            # writes the module
    python tools/derive_ttw16.py --check    # regenerates in memory, fails if the committed module differs

Building blocks (each a small function below, shared by both assemblies):

* :func:`rigid_body` - a body with its mass centre and central inertia dyadic;
* revolute joints - ``frame.orientnew('Axis', angle, axis)`` about an axis through a point,
  and prismatic joints (a point moved along a body axis);
* :func:`rolling_wheel` - an axisymmetric wheel spinning relative to its carrier (spin rate
  a generalised speed), with a round (toroidal) tyre profile of crown radius ``rt``: its
  crown centre C, its contact point P = C - rt Z (so Eq. 4's overturning moment comes from
  where the forces act, the contact-point migration), the tyre axes of Appendix 1
  (xt = a x Z / |a x Z| on the ground, yt = Z x xt, camber sin(gamma) = a . Z) and the
  tyre loads (Fx along xt, Fy along yt, Fz along Z at the material contact point, Mz about
  Z on the carrier) as symbols. The tyre *model* (radial spring, Magic Formula, lag) is
  numpy code at run time (``ttw_core/models/ttw16_tyres.py``), not part of the derivation.

Kinematics (ISO axes, x forward, y left, z up): the ground point O moves at
``V Y.x + v Y.y`` (Y the yawing frame; V the constant forward speed: the longitudinal
freedom of Table 2 is constrained, assumption 3 of Sect. 3), the rear body's reference
point B0 = O + z Z, and the rear body R is rotated yaw psi (about Z), roll phi (about the
yawed x) and pitch theta (about the rolled y) about B0. B0 is the ground point below the
whole vehicle's centre of mass G in the reference configuration.

Generated per assembly (``ttw``, ``bicycle``): ``mass_matrix(q, p)``, ``forcing(q, u, p)``
(Kane's forcing without the tyre loads), ``load_map(q, p)`` (d forcing / d loads),
``tyre_kinematics(q, u, p)`` and ``linear_terms(p, L0)``: the analytic derivatives of all
of these at straight running (q = 0, u = u0), used for the eigen-analysis.
Equilibrium speeds u0: every rate zero except the wheel spins, V / R0.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import sympy as sp
from sympy.physics.mechanics import KanesMethod, Particle, Point, ReferenceFrame, RigidBody, dynamicsymbols, inertia

ROOT = Path(__file__).resolve().parents[1]
TARGET = ROOT / "ttw_core" / "models" / "_ttw16_generated.py"

# ----------------------------------------------------------------------------------------------
# building blocks
# ----------------------------------------------------------------------------------------------


def rigid_body(name, frame, point, mass, ixx, iyy, izz, ixz=0):
    """A rigid body with central inertia (xz-symmetric) in ``frame`` [kg, kg m^2]."""
    return RigidBody(name, point, frame, mass, (inertia(frame, ixx, iyy, izz, 0, 0, ixz), point))


class Assembly:
    """Accumulates coordinates, speeds, bodies, loads and wheels for one Kane derivation."""

    def __init__(self, name):
        self.name = name
        self.N = ReferenceFrame("N")
        self.q, self.u, self.kd = [], [], []
        self.q_names = []
        self.bodies, self.loads = [], []
        self.wheels = []
        self.params = []
        self.spin_u = []           # (speed symbol, rolling radius symbol) of each wheel

    def sym(self, name):
        s = sp.Symbol(name, real=True)
        if s not in self.params:
            self.params.append(s)
        return s

    def coordinate(self, name):
        q = dynamicsymbols(f"q_{name}")
        u = dynamicsymbols(f"u_{name}")
        self.q.append(q); self.u.append(u); self.kd.append(q.diff() - u); self.q_names.append(name)
        return q, u

    def speed_only(self, name):
        u = dynamicsymbols(f"u_{name}")
        self.u.append(u)
        return u

    def fixed_point(self, name, base, frame, x, y, z):
        """A point of ``frame`` at (x, y, z) (frame axes) from ``base``, velocity by rigid-body theory."""
        P = base.locatenew(name, x * frame.x + y * frame.y + z * frame.z)
        P.v2pt_theory(base, self.N, frame)
        return P

    def gravity(self, body, g):
        self.loads.append((body.masscenter, -body.mass * g * self.N.z))

    def rolling_wheel(self, name, carrier, hub, mass, it, ip, R0, rt, O, g):
        """Axisymmetric wheel on ``carrier`` about carrier.y through ``hub`` with a round tyre.

        Adds the spin speed (a generalised speed; the spin angle is ignorable), the wheel body,
        its weight and the tyre loads (symbols Fx, Fy, Fz, Mz); records the tyre kinematics.
        """
        N = self.N
        ws = self.speed_only(f"spin_{name}")
        self.spin_u.append((ws, R0))
        W = ReferenceFrame(f"W_{name}")
        W.set_ang_vel(N, carrier.ang_vel_in(N) + ws * carrier.y)
        body = RigidBody(f"wheel_{name}", hub, W, mass, (inertia(carrier, it, ip, it), hub))
        self.bodies.append(body)
        self.gravity(body, g)
        a = carrier.y
        s = a.dot(N.z)                                      # sin(camber)
        cg = sp.sqrt(1 - s ** 2)
        down = (N.z - s * a) / cg                           # in-plane unit vector towards the ground
        C = hub.locatenew(f"C_{name}", -(R0 - rt) * down)    # crown centre
        xt = a.cross(N.z) / cg
        yt = N.z.cross(xt)
        P = C.locatenew(f"P_{name}", -rt * N.z)             # contact point (migrated, Eq. 4)
        r_hp = P.pos_from(hub)
        v_hub = hub.vel(N)
        v_mat = v_hub + W.ang_vel_in(N).cross(r_hp)         # material point of the wheel at P
        v_car = v_hub + carrier.ang_vel_in(N).cross(r_hp)   # point of the carrier at P
        Fx, Fy, Fz, Mz = (sp.Symbol(f"{k}_{name}", real=True) for k in ("Fx", "Fy", "Fz", "Mz"))
        Pm = Point(f"Pm_{name}")
        Pm.set_vel(N, v_mat)
        self.loads.append((Pm, Fx * xt + Fy * yt + Fz * N.z))
        self.loads.append((carrier, Mz * N.z))
        h_C = C.pos_from(O).dot(N.z)
        self.wheels.append(dict(name=name, loads=(Fx, Fy, Fz, Mz), s=s, h_C=h_C,
                                v_lat=v_car.dot(yt), v_long=v_mat.dot(xt), v_fwd=v_car.dot(xt)))


def rear_body_frames(A):
    """Yaw, roll, pitch of the rear body about B0; O on the ground at V Y.x + v Y.y."""
    N = A.N
    V = A.sym("V")
    u_v = A.speed_only("v")
    z, u_z = A.coordinate("z")
    psi, _ = A.coordinate("psi")
    theta, _ = A.coordinate("theta")
    phi, _ = A.coordinate("phi")
    Y = N.orientnew("Y", "Axis", (psi, N.z))
    Rl = Y.orientnew("Rl", "Axis", (phi, Y.x))
    R = Rl.orientnew("R", "Axis", (theta, Rl.y))
    O = Point("O")
    O.set_vel(N, V * Y.x + u_v * Y.y)
    B0 = O.locatenew("B0", z * N.z)
    B0.set_vel(N, V * Y.x + u_v * Y.y + u_z * N.z)
    return V, O, B0, R




def build_ttw():
    """The TTW of Sect. 2-3 (Table 2's freedoms; see ttw_core/params/ttw16.py for every symbol)."""
    A = Assembly("ttw")
    N = A.N
    S = A.sym
    g = S("g")
    V, O, B0, R = rear_body_frames(A)
    phi_fr, u_phi_fr = A.coordinate("phi_fr")
    y_fr, u_y_fr = A.coordinate("y_fr")
    phi_l, _ = A.coordinate("phi_l")
    delta, _ = A.coordinate("delta")
    z1, _ = A.coordinate("z1")
    z2, _ = A.coordinate("z2")
    z3, _ = A.coordinate("z3")
    # rear body (with driver, Sect. 3 assumption 2)
    Gr = A.fixed_point("Gr", B0, R, S("x_r"), 0, S("z_r"))
    rear = rigid_body("rear", R, Gr, S("m_r"), S("Irxx"), S("Iryy"), S("Irzz"), S("Irxz"))
    # compliant joint: lateral translation along R.y, then rotation about the elastic axis R.x at (x_j, z_j)
    J0 = A.fixed_point("J0", B0, R, S("x_j"), 0, S("z_j"))
    Jf = J0.locatenew("Jf", y_fr * R.y)
    Jf.set_vel(N, J0.vel(N) + R.ang_vel_in(N).cross(y_fr * R.y) + u_y_fr * R.y)
    F = R.orientnew("F", "Axis", (phi_fr, R.x))

    def fpoint(name, x, y, z):           # a point of the front body given by its reference position
        return A.fixed_point(name, Jf, F, x - S("x_j"), y, z - S("z_j"))

    Gf = fpoint("Gf", S("x_f"), 0, S("z_f"))
    front = rigid_body("front", F, Gf, S("m_f"), S("Ifxx"), S("Ifyy"), S("Ifzz"), S("Ifxz"))
    # steering column: revolute about the castor axis (-sin eta, 0, cos eta) of F
    eta, lam, rho = S("eta"), S("lam"), S("rho_link")
    Cc = fpoint("Cc", S("x_c"), 0, S("z_c"))
    col_axis = -sp.sin(eta) * F.x + sp.cos(eta) * F.z
    Fc = F.orientnew("Fc", "Axis", (delta, col_axis))
    column = RigidBody("column", Cc, Fc, S("m_c"),
                       (inertia(F, S("Jc_t"), S("Jc_t"), S("Jc_t")) + (S("J_col") - S("Jc_t")) * (col_axis | col_axis), Cc))
    # tilting lever: revolute about F.x through (x_l, z_l)
    Cl = fpoint("Cl", S("x_l"), 0, S("z_l"))
    Fl = F.orientnew("Fl", "Axis", (phi_l, F.x))
    lever = RigidBody("lever", Cl, Fl, S("m_l"), (inertia(Fl, S("J_l"), S("Jl_t"), S("Jl_t")), Cl))
    A.bodies += [rear, front, column, lever]
    for b in (rear, front, column, lever):
        A.gravity(b, g)
    # front corners: wishbone parallelogram = translation z_i along F.z (equal arms: the upright stays
    # parallel to the front body, so the wheel leans with it), upright steering rho*delta about the king pin
    for name, side, zi in (("fl", 1, z1), ("fr", -1, z2)):
        kx, ky = S("x_a") + S("trail"), side * (S("half_track") - S("kp_offset"))
        K0 = fpoint(f"K0_{name}", kx, ky, 0)
        Ki = K0.locatenew(f"K_{name}", zi * F.z)
        Ki.set_vel(N, K0.vel(N) + F.ang_vel_in(N).cross(zi * F.z) + zi.diff() * F.z)
        kp = (-sp.tan(eta) * F.x - side * sp.tan(lam) * F.y + F.z)
        kp = kp / sp.sqrt(1 + sp.tan(eta) ** 2 + sp.tan(lam) ** 2)
        U = F.orientnew(f"U_{name}", "Axis", (rho * delta, kp))
        hub = Ki.locatenew(f"H_{name}", (S("x_a") - kx) * U.x + (side * S("half_track") - ky) * U.y + S("R01") * U.z)
        hub.v2pt_theory(Ki, N, U)
        upright = rigid_body(f"upright_{name}", U, hub, S("m_u"), S("Iu"), S("Iu"), S("Iu"))
        A.bodies.append(upright); A.gravity(upright, g)
        A.rolling_wheel(name, U, hub, S("m_w1"), S("It1"), S("Ip1"), S("R01"), S("rt1"), O, g)
    # rear corner: trailing arm as a translation z3 along R.z at the rear axle (x_b < 0)
    H30 = A.fixed_point("H30", B0, R, S("x_b"), 0, S("R02"))
    H3 = H30.locatenew("H3", z3 * R.z)
    H3.set_vel(N, H30.vel(N) + R.ang_vel_in(N).cross(z3 * R.z) + z3.diff() * R.z)
    arm = Particle("arm", H3, S("m_a3"))
    A.bodies.append(arm); A.loads.append((H3, -S("m_a3") * g * N.z))
    A.rolling_wheel("r", R, H3, S("m_w3"), S("It3"), S("Ip3"), S("R02"), S("rt3"), O, g)
    return A


def build_bicycle():
    """Meijaard 2007's benchmark bicycle from the same blocks (rear frame + rider, front frame, wheels).

    Meijaard's parameters are converted to z up by the caller (``ttw_core/models/ttw16_bicycle.py``);
    B0 is the rear contact point; the steering axis passes through the front contact at trail c.
    """
    A = Assembly("bicycle")
    N = A.N
    S = A.sym
    g = S("g")
    V, O, B0, R = rear_body_frames(A)
    delta, _ = A.coordinate("delta")
    GB = A.fixed_point("GB", B0, R, S("xB"), 0, S("zB"))
    rear = rigid_body("rear", R, GB, S("mB"), S("IBxx"), S("IByy"), S("IBzz"), S("IBxz"))
    lam = S("lam")
    # steering axis through the point on the ground at w + c, tilted back by lam
    Ks = A.fixed_point("Ks", B0, R, S("w") + S("c"), 0, 0)
    axis = -sp.sin(lam) * R.x + sp.cos(lam) * R.z
    H = R.orientnew("H", "Axis", (delta, axis))
    GH = Ks.locatenew("GH", (S("xH") - S("w") - S("c")) * H.x + S("zH") * H.z)
    GH.v2pt_theory(Ks, N, H)
    fork = rigid_body("fork", H, GH, S("mH"), S("IHxx"), S("IHyy"), S("IHzz"), S("IHxz"))
    A.bodies += [rear, fork]
    A.gravity(rear, g); A.gravity(fork, g)
    Hr = A.fixed_point("Hr", B0, R, 0, 0, S("rR"))
    A.rolling_wheel("r", R, Hr, S("mR"), S("IRxx"), S("IRyy"), S("rR"), S("rtR"), O, g)
    Hf = Ks.locatenew("Hf", -S("c") * H.x + S("rF") * H.z)
    Hf.v2pt_theory(Ks, N, H)
    A.rolling_wheel("f", H, Hf, S("mF"), S("IFxx"), S("IFyy"), S("rF"), S("rtF"), O, g)
    return A


# ----------------------------------------------------------------------------------------------
# Kane's equations and the terms at straight running
# ----------------------------------------------------------------------------------------------


def _derivative_at(expr_list, var, eq):
    """d expr / d var at the point ``eq`` for each expression: every other variable is set to its
    value first (a linear-time replacement that collapses the trees), then one derivative is taken."""
    others = {k: v for k, v in eq.items() if k != var}
    return [e.xreplace(others).diff(var).xreplace({var: eq[var]}) for e in expr_list]


def derive(A):
    t0 = time.time()
    N = A.N
    tyre_loads = [s for w in A.wheels for s in w["loads"]]
    loads_no_tyres = [ld for ld in A.loads if not (ld[1].free_symbols(N) & set(tyre_loads))]
    tyre_ld = [ld for ld in A.loads if ld[1].free_symbols(N) & set(tyre_loads)]
    kane = KanesMethod(N, q_ind=A.q, u_ind=A.u, kd_eqs=A.kd)
    kane.kanes_equations(A.bodies, loads_no_tyres)
    Mm = kane.mass_matrix
    f = kane.forcing
    print(f"[{A.name}] Kane: {time.time() - t0:.1f} s ({len(A.q)} q, {len(A.u)} u)", file=sys.stderr)
    kd_sub = {q.diff(): dynamicsymbols(f"u_{n}") for q, n in zip(A.q, A.q_names)}
    # load map: partial velocities (angular for torques) dotted with each load's direction
    Wcols = []
    for obj, vec in tyre_ld:
        vel = (obj.vel(N) if isinstance(obj, Point) else obj.ang_vel_in(N)).subs(kd_sub)
        for s in tyre_loads:
            d = vec.diff(s, N) if s in vec.free_symbols(N) else None
            if d is None or d == 0:
                continue
            col = [vel.diff(u, N).dot(d) for u in A.u]
            Wcols.append((tyre_loads.index(s), col))
    Wm = sp.zeros(len(A.u), len(tyre_loads))
    for j, col in Wcols:
        for r, e in enumerate(col):
            Wm[r, j] += e
    qs = [sp.Symbol(f"q{i}", real=True) for i in range(len(A.q))]
    us = [sp.Symbol(f"u{i}", real=True) for i in range(len(A.u))]
    rep = dict(zip(A.q, qs)); rep.update(dict(zip(A.u, us)))

    def plain(e):
        return e.xreplace(kd_sub).xreplace(rep)

    Mm, f0, Wm = plain(Mm), plain(f), plain(Wm)
    kin = []
    for w in A.wheels:
        s, h, vl, vg, vf = (plain(w[k]) for k in ("s", "h_C", "v_lat", "v_long", "v_fwd"))
        hd = sum(h.diff(qs[j]) * us[A.u.index(dynamicsymbols(f"u_{A.q_names[j]}"))] for j in range(len(qs)))
        kin += [s, h, hd, vl, vg, vf]
    kin = sp.Matrix(kin)
    print(f"[{A.name}] forms: {time.time() - t0:.1f} s", file=sys.stderr)
    V = A.sym("V")
    eq = {q: sp.S(0) for q in qs}
    for k in range(len(A.u)):
        eq[us[k]] = sp.S(0)
    for ws, R0 in A.spin_u:
        eq[us[A.u.index(ws)]] = V / R0
    Lsym = sp.Matrix(tyre_loads)

    def jac_at(mat, vars_):
        flat = list(mat)
        cols = [_derivative_at(flat, x, eq) for x in vars_]
        return sp.Matrix(len(flat), len(vars_), lambda i, j: cols[j][i])

    WL = Wm * Lsym
    lin = dict(M0=Mm.xreplace(eq), f_q=jac_at(f0, qs), f_u=jac_at(f0, us), W0=Wm.xreplace(eq),
               WL_q=jac_at(WL, qs), kin0=kin.xreplace(eq), kin_q=jac_at(kin, qs), kin_u=jac_at(kin, us))
    print(f"[{A.name}] linear terms: {time.time() - t0:.1f} s", file=sys.stderr)
    info = dict(q_names=list(A.q_names), u_names=[str(u.func.__name__)[2:] for u in A.u],
                wheel_names=[w["name"] for w in A.wheels], params=[str(p) for p in A.params],
                loads=[str(s) for s in Lsym])
    return dict(A=A, qs=qs, us=us, M=Mm, f0=f0, W=Wm, kin=kin, lin=lin, info=info, Lsym=list(Lsym))


# ----------------------------------------------------------------------------------------------
# code emission
# ----------------------------------------------------------------------------------------------


def _emit_function(name, args_doc, unpack, outputs, printer):
    """outputs: list of (varname, Matrix)."""
    entries, shapes = [], []
    for var, mat in outputs:
        shapes.append((var, mat.shape))
        entries += list(mat)
    t0 = time.time()
    subs, reduced = sp.cse(entries, symbols=sp.numbered_symbols("x"), optimizations=None)
    print(f"  cse {name}: {len(entries)} entries, {len(subs)} subexpressions, {time.time() - t0:.1f} s", file=sys.stderr)
    lines = [f"def {name}({args_doc}):"]
    lines += ["    " + u for u in unpack]
    for lhs, rhs in subs:
        lines.append(f"    {lhs} = {printer.doprint(rhs)}")
    k = 0
    for var, (r, c) in shapes:
        lines.append(f"    {var} = np.zeros(({r}, {c}))")
        for i in range(r):
            for j in range(c):
                e = reduced[k]; k += 1
                if e != 0:
                    lines.append(f"    {var}[{i}, {j}] = {printer.doprint(e)}")
    lines.append("    return " + ", ".join(v for v, _ in outputs))
    return "\n".join(lines) + "\n"


def _split_constant(subs, params):
    """Split CSE subexpressions into those of the parameters alone and the rest (order kept)."""
    const = set(params)
    head, tail = [], []
    for lhs, rhs in subs:
        if rhs.free_symbols <= const:
            const.add(lhs)
            head.append((lhs, rhs))
        else:
            tail.append((lhs, rhs))
    return head, tail


def _emit_rhs_terms(key, R, printer):
    """``<key>_constants(p)`` and ``<key>_rhs_terms(q, u, p, c)``: M, f, W and the tyre kinematics
    from ONE common-subexpression pass over all four (the four separate functions repeat the body
    rotations, positions and partial velocities), with the subexpressions of the parameters alone
    moved to ``constants`` (once per speed)."""
    info = R["info"]
    psyms = [sp.Symbol(n, real=True) for n in info["params"]]
    M, f0, W, kin = R["M"], R["f0"], R["W"], R["kin"]
    entries = list(M) + list(f0) + list(W) + list(kin)
    t0 = time.time()
    subs, reduced = sp.cse(entries, symbols=sp.numbered_symbols("cs"), optimizations=None)
    head, tail = _split_constant(subs, psyms)
    reserved = {"q", "u", "p", "consts", "M", "f", "W", "kin"}
    clash = ({str(lhs) for lhs, _ in subs} & (set(info["params"]) | reserved)) | (set(info["params"]) & reserved)
    if clash:
        raise RuntimeError(f"{key}: subexpression names clash with parameter or argument names: {sorted(clash)}")
    print(f"  cse {key}_rhs_terms: {len(entries)} entries, {len(head)} + {len(tail)} subexpressions, "
          f"{time.time() - t0:.1f} s", file=sys.stderr)
    cnames = [str(lhs) for lhs, _ in head]
    used = set()
    for _, rhs in tail:
        used |= rhs.free_symbols
    for e in reduced:
        used |= e.free_symbols
    lines = [f"def {key}_constants(p):",
             f'    """The parameter-only subexpressions of {key}_rhs_terms (p as in {key.upper()}_INFO)."""']
    lines += [f"    {n} = p[{i}]" for i, n in enumerate(info["params"])]
    lines += [f"    {lhs} = {printer.doprint(rhs)}" for lhs, rhs in head]
    lines.append("    return (" + "".join(f"{n}, " for n in cnames) + ")")
    lines += ["", "", f"def {key}_rhs_terms(q, u, p, consts):",
              f'    """(M, f, W, kin) as {key}_mass_matrix, {key}_forcing (flat), {key}_load_map and '
              f'{key}_tyre_kinematics (a list), consts = {key}_constants(p)."""']
    lines += [f"    q{i} = q[{i}]" for i in range(len(R["qs"])) if R["qs"][i] in used]
    lines += [f"    u{i} = u[{i}]" for i in range(len(R["us"])) if R["us"][i] in used]
    lines += [f"    {n} = p[{i}]" for i, n in enumerate(info["params"]) if psyms[i] in used]
    if cnames:
        lines.append("    (" + "".join(f"{n}, " for n in cnames) + ") = consts")
    lines += [f"    {lhs} = {printer.doprint(rhs)}" for lhs, rhs in tail]
    k = 0
    out = {}
    for var, mat in (("M", M), ("f", f0), ("W", W), ("kin", kin)):
        vals = [printer.doprint(e) if e != 0 else "0.0" for e in reduced[k:k + len(mat)]]
        k += len(mat)
        r, cols = mat.shape
        out[var] = [vals[i * cols:(i + 1) * cols] for i in range(r)]
    for var in ("M", "W"):
        rows = ",\n        ".join("[" + ", ".join(row) + "]" for row in out[var])
        lines.append(f"    {var} = np.array([\n        {rows}])")
    lines.append("    f = np.array([" + ", ".join(row[0] for row in out["f"]) + "])")
    lines.append("    kin = [" + ", ".join(row[0] for row in out["kin"]) + "]")
    lines.append("    return M, f, W, kin")
    return "\n".join(lines) + "\n"


def emit(results) -> str:
    from sympy.printing.numpy import NumPyPrinter
    printer = NumPyPrinter({"fully_qualified_modules": False})
    out = ['"""Generated by tools/derive_ttw16.py (Kane\'s method, sympy.physics.mechanics). Do not edit.',
           "",
           "Plain numpy: no sympy at run time. For each assembly (``ttw``, ``bicycle``) the names of the",
           "coordinates q, speeds u, wheels, parameters p and tyre loads L (Fx, Fy, Fz, Mz per wheel) and",
           "the functions mass_matrix(q, p), forcing(q, u, p), load_map(q, p), tyre_kinematics(q, u, p)",
           "(per wheel: sin camber, crown-centre height, its rate, lateral, longitudinal (material) and",
           "forward contact velocity) and linear_terms(p, L0) (their derivatives at straight running).",
           "Scalar code (math functions): pass lists or arrays of floats, one state at a time.",
           '"""', "", "from math import cos, sin, sqrt, tan", "", "import numpy as np", "", ""]
    for key, R in results.items():
        info = R["info"]
        out.append(f"{key.upper()}_INFO = {info!r}\n\n")
        punpack = [f"{p} = p[{i}]" for i, p in enumerate(info["params"])]
        qunpack = [f"q{i} = q[{i}]" for i in range(len(R["qs"]))]
        uunpack = [f"u{i} = u[{i}]" for i in range(len(R["us"]))]
        Lunpack = [f"{s} = L0[{i}]" for i, s in enumerate(info["loads"])]
        out.append(_emit_function(f"{key}_mass_matrix", "q, p", qunpack + punpack, [("M", R["M"])], printer))
        out.append("\n")
        out.append(_emit_function(f"{key}_forcing", "q, u, p", qunpack + uunpack + punpack,
                                  [("f", R["f0"])], printer))
        out.append("\n")
        out.append(_emit_function(f"{key}_load_map", "q, p", qunpack + punpack, [("W", R["W"])], printer))
        out.append("\n")
        out.append(_emit_function(f"{key}_tyre_kinematics", "q, u, p", qunpack + uunpack + punpack,
                                  [("k", R["kin"])], printer))
        out.append("\n")
        lin = R["lin"]
        out.append(_emit_function(f"{key}_linear_terms", "p, L0", punpack + Lunpack,
                                  [(k, lin[k]) for k in ("M0", "f_q", "f_u", "W0", "WL_q", "kin0", "kin_q", "kin_u")],
                                  printer))
        out.append("\n")
        out.append(_emit_rhs_terms(key, R, printer))
        out.append("\n\n")
    return "\n".join(out).rstrip() + "\n"


def generate() -> str:
    results = {"ttw": derive(build_ttw()), "bicycle": derive(build_bicycle())}
    return emit(results)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--check", action="store_true", help="fail if the committed module differs from a fresh derivation")
    ap.add_argument("--output", default=None, help="write here instead of ttw_core/models/_ttw16_generated.py")
    args = ap.parse_args(argv)
    t0 = time.time()
    text = generate()
    print(f"derived in {time.time() - t0:.1f} s", file=sys.stderr)
    if args.check:
        old = TARGET.read_text() if TARGET.exists() else ""
        if old != text:
            print(f"{TARGET.relative_to(ROOT)} is stale: run python tools/derive_ttw16.py", file=sys.stderr)
            return 1
        print(f"{TARGET.relative_to(ROOT)} is up to date", file=sys.stderr)
        return 0
    target = Path(args.output) if args.output else TARGET
    target.write_text(text)
    print(f"wrote {target}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
