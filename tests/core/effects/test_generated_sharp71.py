"""The generated Kane model (tools/derive_sharp71.py -> ttw_core/models/_sharp71_generated.py).

Two independent checks:

1. HARD REQUIREMENT: with no optional dofs the generated base block equals the
   hand derivation ``Sharp71Equivalent.second_order`` / ``build_parts`` (the
   generator also proves this symbolically at generation time).
2. Every entry, including the couplings of frame_twist, front_lateral_flex and
   rider_lean, against a plain-numpy derivation written here from rotation
   matrices: M from the kinetic energy (position and angular-velocity
   Jacobians), K from the generalised forces of gravity and of the normal loads
   at the migrating contact points (complex-step partial velocities of the
   material point at contact, differentiated by central differences), C1 from
   the centripetal (V r) and rotor-gyroscopic terms, and the tyre kinematics
   (heading, camber, contact material-point velocity).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from numpy.testing import assert_allclose

from ttw_core.effects import get_effect
from ttw_core.models import _sharp71_generated as gen
from ttw_core.models import build_model
from ttw_core.models.sharp71 import build_parts, generator_values
from ttw_core.params.presets import get_preset

ALL = ("frame_torsional_compliance", "frame_lateral_compliance", "rider_lean")


def full_values(params, **overrides):
    structural = [c for name in ALL for c in get_effect(name)().contributions()]
    vals = generator_values(params, structural)
    vals.update(overrides)
    return vals


@pytest.mark.parametrize("preset", ["ttw_ct15", "ttw_ct29", "ttw_ct46"])
def test_generated_base_block_equals_the_hand_derivation(preset):
    p = get_preset(preset).params
    P = build_parts(p)
    G = gen.evaluate(generator_values(p, []))
    for name, hand in (("M", P.M_mech), ("C0", P.C_mech0), ("C1", P.C_mech1), ("K", P.K_mech), ("F", P.F)):
        block = G[name][:4, :4] if name != "F" else G[name][:4]
        assert_allclose(block, hand, rtol=1e-13, atol=1e-12 * np.abs(hand).max(), err_msg=name)
    for name in ("wF", "wM", "sq", "sqd", "gq"):
        assert_allclose(G[name][:, :4], getattr(P, name), rtol=1e-13, atol=1e-15, err_msg=name)
    # and through the model's matrices at several speeds
    model = build_model("sharp71_equivalent", p)
    v = np.array([5.0, 18.0, 33.0])
    M, C, K, F = model.second_order(v)
    c = model.speed_coefficients()
    assert_allclose(M, c["M0"] + c["M2"] / v[:, None, None] ** 2)


@settings(max_examples=25, deadline=None)
@given(scale=st.lists(st.floats(0.7, 1.3), min_size=12, max_size=12), j1xz=st.floats(-0.2, 0.2),
       rider=st.booleans())
def test_generated_base_block_equals_hand_for_perturbed_parameters(scale, j1xz, rider):
    """Random (valid) parameter sets, with and without the rider dof present: the base
    block never depends on the optional bodies (the totals of Table 4 are kept)."""
    p0 = get_preset("ttw_ct29").params
    names = ["front_mass_kg", "front_Jz_kgm2", "Jx_kgm2", "Jz_kgm2", "e_m", "castor_trail_m", "castor_angle_rad",
             "h_m", "h1_m", "crown_radius_m", "Jp1_kgm2", "c1_m"]
    p = p0.model_copy(update={n: getattr(p0, n) * s for n, s in zip(names, scale)} | {"front_Jxz_kgm2": j1xz})
    P = build_parts(p)
    structural = get_effect("rider_lean")().contributions() if rider else ()
    G = gen.evaluate(generator_values(p, list(structural)))
    for name, hand in (("M", P.M_mech), ("C1", P.C_mech1), ("K", P.K_mech)):
        assert_allclose(G[name][:4, :4], hand, rtol=1e-12, atol=1e-11 * np.abs(hand).max(), err_msg=name)


# -- independent numeric derivation ---------------------------------------------------

def rot(axis, angle):
    k = np.asarray(axis, dtype=float)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]], dtype=complex)
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * (K @ K)


def vee(W):
    return np.array([W[2, 1], W[0, 2], W[1, 0]])


class Geometry:
    """Poses of the bodies as functions of q (plain numpy; complex-safe)."""

    def __init__(self, p):
        self.p = p
        eta = p["eta"]
        self.x1 = np.array([math.cos(eta), 0, math.sin(eta)])
        self.s = np.array([-math.sin(eta), 0, math.cos(eta)])
        ex, ey, ez = np.eye(3)
        self.ex, self.ey, self.ez = ex, ey, ez
        self.G1 = np.array([p["c1"], 0, p["h1"]])
        self.AG = self.G1 - p["e"] * self.x1
        t = (p["h_twist"] - self.AG[2]) / math.cos(eta)
        self.Tw = self.AG + t * self.s
        self.P1 = np.array([p["a"], 0, 0])
        self.AP = self.P1 + p["e1"] * self.x1
        self.P2 = np.array([-p["b"], 0, 0])
        self.Hh = np.array([0, 0, p["h_hinge"]])
        self.Gr = np.array([p["x_r"], 0, p["h_r"]])
        m, m1, mr = p["m"], p["m1"], p["m_r"]
        m2 = m - m1 - mr
        self.G2 = (m * np.array([0, 0, p["h"]]) - m1 * self.G1 - mr * self.Gr) / m2
        self.m2 = m2

    def frames(self, q):
        y, psi, phi, delta, th, yf, phr = q
        Ry = rot(self.ez, psi)
        Rr = Ry @ rot(self.ex, phi)
        O = np.array([0, y, 0])
        Rh = rot(self.x1, th)
        Rs = rot(self.s, delta)
        world = lambda x: O + Rr @ x
        head = lambda x: self.Tw + yf * self.ey + Rh @ (x - self.Tw)        # H point (R coordinates)
        return {"Ry": Ry, "R": Rr, "B1": Rr @ Rh @ Rs, "D": Rr @ rot(self.ex, phr), "world": world,
                "head": head, "Rs": Rs, "Rh": Rh, "O": O, "yf": yf, "phr": phr}

    # material points: (carrier rotation, position map of material coordinates xi)
    def front_point(self, q, xi):       # xi: offset from the pivot AP in B1 coordinates
        f = self.frames(q)
        return f["world"](f["head"](self.AP + f["Rs"] @ xi))

    def front_cg(self, q):
        f = self.frames(q)
        return f["world"](f["head"](self.AG + f["Rs"] @ (self.G1 - self.AG)))

    def rear_point(self, q, xi):
        return self.frames(q)["world"](xi)

    def rider_cg(self, q):
        f = self.frames(q)
        return f["world"](self.Hh + rot(self.ex, f["phr"]) @ (self.Gr - self.Hh))

    def contact(self, q, front):
        """Geometric contact point (crown migration) and the material coordinates there."""
        f = self.frames(q)
        Rb = f["B1"] if front else f["R"]
        gam = (Rb @ self.ey)[2]
        Yy = f["Ry"] @ self.ey
        if front:
            P = self.front_point(q, self.P1 - self.AP)
            C = P - self.p["rt"] * gam * Yy
            # invert world(head(AP + Rs xi)) = C
            xR = f["R"].T @ (C - f["O"])
            xH = self.Tw + f["Rh"].T @ (xR - self.Tw - f["yf"] * self.ey)
            return C, f["Rs"].T @ (xH - self.AP)
        P = self.rear_point(q, self.P2)
        C = P - self.p["rt"] * gam * Yy
        return C, f["R"].T @ (C - f["O"])


def jac(fun, n=7, h=1e-20):
    """Complex-step Jacobian at q = 0 of a vector function of q."""
    return np.column_stack([np.imag(fun(1j * h * np.eye(n)[j])) / h for j in range(n)])


def numeric_model(p):
    g = Geometry(p)
    n = 7
    q0 = np.zeros(n)

    def ang_jac(name):
        def w(qc, j):
            Rb = g.frames(qc)[name]
            return Rb
        cols = []
        for j in range(n):
            dq = np.zeros(n, complex); dq[j] = 1e-20j
            Rb = g.frames(dq)[name]
            cols.append(vee(np.imag(Rb) / 1e-20))       # dR/dq_j R^T at q = 0 (R = I there)
        return np.column_stack(cols)

    x1, s, ey = g.x1, g.s, g.ey
    I1 = (p["J1x"] * np.outer(x1, x1) + p["J1y"] * np.outer(ey, ey) + p["J1z"] * np.outer(s, s)
          + p["J1xz"] * (np.outer(x1, s) + np.outer(s, x1)))
    Ir = np.array([[p["Jr_x"], 0, p["Jr_xz"]], [0, p["Jr_x"], 0], [p["Jr_xz"], 0, p["Jr_z"]]])
    It = np.array([[p["Jx"], 0, p["Jxz"]], [0, p["Jy"], 0], [p["Jxz"], 0, p["Jz"]]])

    def pa(mass, r):
        return mass * ((r @ r) * np.eye(3) - np.outer(r, r))

    Gt = np.array([0, 0, p["h"]])
    I2 = It - I1 - pa(p["m1"], g.G1 - Gt) - Ir - pa(p["m_r"], g.Gr - Gt) - pa(g.m2, g.G2 - Gt)
    Jw = {"R": ang_jac("R"), "B1": ang_jac("B1"), "D": ang_jac("D")}
    Jv = {"rear": jac(lambda q: g.rear_point(q, g.G2)), "front": jac(g.front_cg), "rider": jac(g.rider_cg)}
    bodies = (("rear", "R", g.m2, I2), ("front", "B1", p["m1"], I1), ("rider", "D", p["m_r"], Ir))
    M = sum(mass * Jv[b].T @ Jv[b] + Jw[f].T @ I @ Jw[f] for b, f, mass, I in bodies)
    # C1: centripetal V r on every mass, and rotor gyroscopics (spin momentum along y)
    C1 = np.zeros((n, n))
    for b, f, mass, I in bodies:
        C1[:, 1] += mass * Jv[b][1]
    for f, hs in (("B1", p["Jp1"] / p["R01"]), ("R", p["Jp2"] / p["R02"])):
        W = Jw[f]
        for i in range(n):
            for j in range(n):
                C1[i, j] += hs * np.cross(W[:, j], ey) @ W[:, i]
    # K: -dQ/dq of gravity and normal loads at the material points under the contact

    def Q(q):
        out = np.zeros(n)
        for fun, mass in ((lambda qq: g.rear_point(qq, g.G2), g.m2), (g.front_cg, p["m1"]), (g.rider_cg, p["m_r"])):
            out += -mass * p["g"] * jac(lambda dq: fun(q + dq))[2]
        for front, Fz in ((True, p["Fz1"]), (False, p["Fz2"])):
            _, xi = g.contact(q, front)
            point = (lambda qq: g.front_point(qq, xi)) if front else (lambda qq: g.rear_point(qq, xi))
            out += Fz * jac(lambda dq: point(q + dq))[2]
        return out

    h = 1e-5
    K = -np.column_stack([(Q(h * np.eye(n)[k]) - Q(-h * np.eye(n)[k])) / (2 * h) for k in range(n)])
    K[4, 4] += p["k_twist"]; K[5, 5] += p["k_flex"]; K[6, 6] += p["k_r"]
    # tyres
    wF = np.vstack([jac(lambda q: g.front_point(q, g.P1 - g.AP))[1], jac(lambda q: g.rear_point(q, g.P2))[1]])
    wM = np.vstack([Jw["B1"][2], Jw["R"][2]])
    sqd = -wF

    def heading(q, name):
        f = g.frames(q)
        t = f["Ry"].T @ np.cross(f[name] @ ey, g.ez)
        return t[1] / t[0]

    sq = np.vstack([jac(lambda q: np.atleast_1d(heading(q, "B1")))[0], jac(lambda q: np.atleast_1d(heading(q, "R")))[0]])
    gq = np.vstack([jac(lambda q: np.atleast_1d((g.frames(q)["B1"] @ ey)[2]))[0],
                    jac(lambda q: np.atleast_1d((g.frames(q)["R"] @ ey)[2]))[0]])
    return {"M": M, "C1": C1, "K": K, "wF": wF, "wM": wM, "sq": sq, "sqd": sqd, "gq": gq}


@pytest.mark.parametrize("case", ["table4", "perturbed"])
def test_every_generated_entry_matches_an_independent_numeric_derivation(case):
    p = full_values(get_preset("ttw_ct29").params)
    if case == "perturbed":   # break every special value (J1xz = 0, Jr_xz = 0, ...) of the presets
        p.update(J1xz=0.07, Jr_xz=0.3, eta=0.35, h_twist=0.41, x_r=0.23, e=0.03, rt=0.05, J1y=2.0, Jy=200.0)
    G = gen.evaluate(p)
    N = numeric_model(p)
    for name in ("M", "C1", "K", "wF", "wM", "sq", "sqd", "gq"):
        scale = np.abs(G[name]).max()
        assert_allclose(G[name], N[name], rtol=0, atol=2e-7 * scale, err_msg=name)
    C0 = np.zeros((7, 7)); C0[3, 3] = p["c_delta"]; C0[4, 4] = p["c_twist"]; C0[5, 5] = p["c_flex"]
    C0[6, 6] = p["c_r"]
    assert_allclose(G["C0"], C0, atol=1e-12)
    F = np.zeros((7, 1)); F[3] = 1.0
    assert_allclose(G["F"], F, atol=1e-14)


def test_generated_mass_matrix_is_symmetric_positive_definite_and_gravity_conservative():
    p = full_values(get_preset("ttw_ct29").params)
    G = gen.evaluate(p)
    assert_allclose(G["M"], G["M"].T, atol=1e-12)
    assert np.all(np.linalg.eigvalsh(G["M"]) > 0)
    assert_allclose(G["K"], G["K"].T, atol=1e-9 * np.abs(G["K"]).max())
    no_spin = gen.evaluate({**p, "Jp1": 0.0, "Jp2": 0.0})["C1"]
    gyro = G["C1"] - no_spin                      # rotor gyroscopics: skew-symmetric
    assert_allclose(gyro + gyro.T, 0.0, atol=1e-12)
    assert np.abs(gyro).max() > 1.0
    assert np.all(no_spin[:, [0, 2, 3, 4, 5, 6]] == 0)   # without spin only the centripetal V r column


@pytest.mark.slow
def test_regenerating_the_module_reproduces_the_committed_one():
    """Runs tools/derive_sharp71.py (Kane + symbolic comparison with the hand
    derivation, ~6 min): the base block must equal the hand derivation symbolically
    and the emitted source must equal the committed module (date line aside)."""
    import importlib.util
    import pathlib
    root = pathlib.Path(__file__).resolve().parents[3]
    spec = importlib.util.spec_from_file_location("derive_sharp71", root / "tools" / "derive_sharp71.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    S, mats = mod.derive()
    assert mod.compare_with_hand(S, mats) == []
    fresh = [l for l in mod.emit(S, mats).splitlines() if not l.startswith("Generated ")]
    committed = [l for l in mod.TARGET.read_text().splitlines() if not l.startswith("Generated ")]
    assert fresh == committed
