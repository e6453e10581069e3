"""Tests of the equivalent motorcycle model (Amati 2011 Sect. 3.4, Appendix 2).

References used here, none written by us:
* Meijaard et al. 2007 (Proc. R. Soc. A 463) canonical matrices of the Whipple
  benchmark (printed in their Appendix A; transcription in
  ``meijaard2007_reference.py``): with very stiff, camber-free, trail-free,
  lag-free knife-edge tyres the equivalent model must converge to them.
* Amati 2011 Table 4 (e1 = 0.0287 m) and the qualitative picture of Sect. 5.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
import scipy.integrate
from numpy.testing import assert_allclose

import meijaard2007_reference as ref
from ttw_core.models import SpeedError, build_model
from ttw_core.models.sharp71 import Sharp71Equivalent
from ttw_core.params.presets import get_preset
from ttw_core.params.ttw import EquivalentMotorcycleParameters


def model_for(trail_mm: int = 29) -> Sharp71Equivalent:
    p = get_preset(f"ttw_ct{trail_mm}")
    return build_model(p.model, p.params)


def test_table4_normal_trail_from_ground_trail():
    # Table 4 lists e1 = 0.0287 m ('CT, x1 direction') for the 29 mm set with eta = 0.1442 rad.
    assert get_preset("ttw_ct29").params.e1_m == pytest.approx(0.0287, abs=5e-5)


# -- stiff-tyre limit: the Whipple benchmark ------------------------------------------

def _meijaard_as_equivalent(C_per_load: float) -> EquivalentMotorcycleParameters:
    """Meijaard 2007 Table 1 bodies lumped into the two bodies of the equivalent model."""
    t = ref.TABLE1
    w, c, lam, g = t["w"], t["c"], t["lambda"], t["g"]

    def wheel(Ixx, Iyy):
        return np.diag([Ixx, Iyy, Ixx])

    def pa(m, x, z):  # parallel-axis tensor of a point mass at (x, 0, z) (z down)
        r = np.array([x, 0.0, z])
        return m * (r @ r * np.eye(3) - np.outer(r, r))

    IB = np.array([[t["IBxx"], 0, t["IBxz"]], [0, t["IByy"], 0], [t["IBxz"], 0, t["IBzz"]]])
    IH = np.array([[t["IHxx"], 0, t["IHxz"]], [0, t["IHyy"], 0], [t["IHxz"], 0, t["IHzz"]]])
    bodies = [(t["mR"], 0.0, -t["rR"], wheel(t["IRxx"], t["IRyy"])), (t["mB"], t["xB"], t["zB"], IB),
              (t["mH"], t["xH"], t["zH"], IH), (t["mF"], w, -t["rF"], wheel(t["IFxx"], t["IFyy"]))]
    mT = sum(b[0] for b in bodies)
    xT = sum(b[0] * b[1] for b in bodies) / mT
    zT = sum(b[0] * b[2] for b in bodies) / mT
    TT = sum(I + pa(m, x - xT, z - zT) for m, x, z, I in bodies)
    front = bodies[2:]
    mA = sum(b[0] for b in front)
    xA = sum(b[0] * b[1] for b in front) / mA
    zA = sum(b[0] * b[2] for b in front) / mA
    IA = sum(I + pa(m, x - xA, z - zA) for m, x, z, I in front)
    uA = (xA - w - c) * math.cos(lam) - zA * math.sin(lam)
    s_down = np.array([math.sin(lam), 0.0, math.cos(lam)])      # steering axis, pointing down
    x1 = np.array([math.cos(lam), 0.0, -math.sin(lam)])
    # ISO axes (z up): tensor xz entries change sign (front body: J1xz is a tensor entry).
    return EquivalentMotorcycleParameters(
        total_mass_kg=mT, front_mass_kg=mA, front_Jx_kgm2=1.0, front_Jy_kgm2=1.0,
        front_Jz_kgm2=float(s_down @ IA @ s_down), front_Jxz_kgm2=float(-(x1 @ IA @ s_down)),
        # Jx, Jy about the ground point below G (parallel axes from the central TT);
        # Jxz is the product integral(x z dm) in z-up axes = the z-down tensor entry TT[0, 2].
        Jx_kgm2=TT[0, 0] + mT * zT ** 2, Jy_kgm2=TT[1, 1] + mT * zT ** 2, Jz_kgm2=TT[2, 2], Jxz_kgm2=float(TT[0, 2]),
        a_m=w - xT, b_m=xT, c1_m=xA - xT, c2_m=mA * (xA - xT) / (mT - mA), e_m=uA,
        castor_trail_m=c, castor_angle_rad=lam, h_m=-zT, h1_m=-zA, steer_damping_Nms_per_rad=0.0,
        R01_m=t["rF"], R02_m=t["rR"], Jp1_kgm2=t["IFyy"], Jp2_kgm2=t["IRyy"],
        C1alpha_per_load=C_per_load, C2alpha_per_load=C_per_load, C1gamma_per_load=0.0, C2gamma_per_load=0.0,
        C1Mz_per_load_m=0.0, C2Mz_per_load_m=0.0, front_relaxation_length_m=0.0, rear_relaxation_length_m=0.0,
        crown_radius_m=0.0, Fz1_N=mT * g * xT / w, Fz2_N=mT * g * (w - xT) / w, gravity_mps2=g)


def _whipple_eigs(v: float) -> np.ndarray:
    M, C1, K0, K2 = (np.array(x) for x in (ref.M, ref.C1, ref.K0, ref.K2))
    g = ref.TABLE1["g"]
    A = np.block([[np.zeros((2, 2)), np.eye(2)],
                  [-np.linalg.solve(M, g * K0 + v * v * K2), -np.linalg.solve(M, v * C1)]])
    return np.linalg.eigvals(A)


def _slow_roots(C: float, v: float, target: np.ndarray) -> np.ndarray:
    model = Sharp71Equivalent(_meijaard_as_equivalent(C))
    lam = np.linalg.eigvals(model.state_matrices([v])[0][0])
    slow = lam[(np.abs(lam) < 60) & (np.abs(lam) > 1e-9)]
    assert slow.size == 4          # 8 roots: 4 Whipple, 2 structural zeros, 2 fast tyre roots
    return slow[np.argmin(np.abs(slow[:, None] - target[None, :]), axis=0)]


@pytest.mark.parametrize("v", [2.0, 4.0, 5.0, 8.0])
def test_stiff_tyres_converge_to_the_whipple_benchmark(v):
    """Every inertia, gyroscopic and gravity/trail term of the equivalent model is
    checked at once: as tyre stiffness grows the slip constraints become the
    Whipple model's rolling constraints and the roots converge, like 1/C, to the
    benchmark's (Meijaard 2007). The error falls tenfold per decade of C, and the
    Richardson extrapolation of C/Fz = 1e4 and 1e5 hits the benchmark to < 1e-6."""
    target = _whipple_eigs(v)
    r3, r4, r5 = (_slow_roots(C, v, target) for C in (1e3, 1e4, 1e5))
    e3, e4, e5 = (np.abs(r - target).max() for r in (r3, r4, r5))
    assert 8 < e3 / e4 < 12 and 8 < e4 / e5 < 12
    extrapolated = (10 * r5 - r4) / 9
    assert np.abs(extrapolated - target).max() < 1e-6 * np.abs(target).max()


# -- units: every entry has the dimension it must have ------------------------------

_BASE = {"kg": (1, 0, 0), "m": (0, 1, 0), "s": (0, 0, 1), "N": (1, 1, -2), "rad": (0, 0, 0), "1": (0, 0, 0)}


def _unit_dims(unit: str) -> np.ndarray:
    """Dimension exponents (M, L, T) of a unit string such as 'N m s/rad' or 'kg m^2'."""
    num, _, den = unit.partition("/")
    total = np.zeros(3)
    for part, sign in ((num, 1), (den, -1)):
        for tok in part.split():
            m = re.fullmatch(r"([A-Za-z1]+)(?:\^(-?\d+))?", tok)
            assert m, f"unparsed unit token {tok!r} in {unit!r}"
            total += sign * int(m.group(2) or 1) * np.array(_BASE[m.group(1)])
    return total


def _scaled_params(p, factors):
    """Express every parameter in other units: mass x fM, length x fL, time x fT."""
    fM, fL, fT = factors
    data = {}
    for name, info in type(p).model_fields.items():
        value = getattr(p, name)
        if isinstance(value, (int, float)) and info.json_schema_extra:
            d = _unit_dims(info.json_schema_extra["unit"])
            data[name] = value * fM ** d[0] * fL ** d[1] * fT ** d[2]
    return p.model_copy(update=data)


def test_every_matrix_entry_has_consistent_dimensions():
    """Rescale all parameters to other units (kg x 3, m x 2, s x 5): each entry of
    M, C, K, F must scale exactly by the dimension its row and column imply
    (row y: force, rows psi/phi/delta: moments; column y: length, others angles)."""
    p = get_preset("ttw_ct29").params
    fM, fL, fT = 3.0, 2.0, 5.0
    q = _scaled_params(p, (fM, fL, fT))
    v = 18.0
    M, C, K, F = (x[0] for x in Sharp71Equivalent(p).second_order(np.array([v])))
    M2, C2, K2, F2 = (x[0] for x in Sharp71Equivalent(q).second_order(np.array([v * fL / fT])))
    eq_len = np.array([0, 1, 1, 1])  # row y is a force, others force x length
    co_len = np.array([1, 0, 0, 0])  # column y is a length, others angles
    for X, X2, t_pow in ((M, M2, 0), (C, C2, 1), (K, K2, 2)):
        for i in range(4):
            for j in range(4):
                # [M_ij] = (row force or moment) / (column acceleration): kg m^(1 + eq - co);
                # C and K carry s^-1 and s^-2 more.
                expect = fM * fL ** (1 + eq_len[i] - co_len[j]) * fT ** (-t_pow)
                assert X2[i, j] == pytest.approx(X[i, j] * expect, rel=1e-12, abs=1e-12 * np.abs(X).max() * expect), (i, j)
    assert_allclose(F2[:, 0], F[:, 0])  # steer torque input enters a moment equation per N m


def test_quasi_static_lag_terms_vanish_at_high_speed():
    model = model_for(29)
    c = model.speed_coefficients()
    M, C, K, _ = (x[0] for x in model.second_order(np.array([1e6])))
    assert_allclose(M, c["M0"], rtol=1e-9, atol=1e-9)
    assert_allclose((C - c["C0"]) / 1e6, c["C1"], atol=1e-7)  # + Cm1/V^2 ~ 2e-8


def test_gyroscopic_terms_are_skew_symmetric_and_vanish_without_spin():
    p = get_preset("ttw_ct29").params
    with_spin = Sharp71Equivalent(p).speed_coefficients()["C1"]
    no_spin = Sharp71Equivalent(p.with_overrides(Jp1_kgm2=1e-12, Jp2_kgm2=1e-12)).speed_coefficients()["C1"]
    G = with_spin - no_spin
    assert_allclose(G, -G.T, atol=1e-9)
    assert np.abs(G).max() > 1.0   # the spin does matter (J_p/R ~ 3 kg m)
    # without spin only the centripetal terms m V r and m1 e V r remain
    expected = np.zeros((4, 4))
    expected[0, 1] = p.total_mass_kg
    expected[2, 1] = -p.total_mass_kg * p.h_m
    expected[3, 1] = p.front_mass_kg * p.e_m
    assert_allclose(no_spin, expected, atol=1e-9)


def test_lateral_tyre_damping_is_positive():
    # The printed C11 = -(C1a + C2a)/V would make lateral tyre damping negative.
    model = model_for(29)
    C = model.second_order(np.array([18.0]))[1][0]
    p = model.params
    assert C[0, 0] == pytest.approx((p.C1alpha_per_load * p.Fz1_N + p.C2alpha_per_load * p.Fz2_N) / 18.0)


def test_contact_point_migration_counted_once():
    p = get_preset("ttw_ct29").params
    K = Sharp71Equivalent(p).second_order(np.array([18.0]))[2][0]
    expected = -p.total_mass_kg * p.gravity_mps2 * p.h_m + (p.Fz1_N + p.Fz2_N) * p.crown_radius_m
    assert K[2, 2] == pytest.approx(expected)


# -- speed range --------------------------------------------------------------------

@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), 1.0])
def test_speeds_outside_the_model_range_raise_naming_the_argument(bad):
    model = model_for(29)
    with pytest.raises(SpeedError, match="speeds_mps"):
        model.state_matrices([bad])


def test_singular_speed_is_where_the_mass_matrix_loses_rank():
    model = model_for(29)
    v = model.min_speed_mps()
    assert 1.0 < v < 5.0
    M = model.second_order(np.array([v, 1.05 * v]))[0]
    assert abs(np.linalg.det(M[0])) < 1e-6 * abs(np.linalg.det(M[1]))


# -- independent time-domain check of the eigenvalues --------------------------------

def _esprit_poles(y: np.ndarray, dt: float, order: int) -> np.ndarray:
    """Continuous-time poles of a multichannel free response by ESPRIT (plain numpy).

    Written here, on purpose, without the project's fitting code: a block Hankel
    matrix of the samples, its ``order`` leading left singular vectors, and the
    shift invariance between their first and last rows.
    """
    n_ch, n = y.shape
    L = n // 2
    H = np.vstack([np.lib.stride_tricks.sliding_window_view(y[c], n - L + 1)[:L] for c in range(n_ch)])
    # rows: channel-major blocks of L delays; re-order to delay-major for the shift structure
    H = H.reshape(n_ch, L, -1).transpose(1, 0, 2).reshape(n_ch * L, -1)
    U = np.linalg.svd(H, full_matrices=False)[0][:, :order]
    U1, U2 = U[:-n_ch], U[n_ch:]
    z = np.linalg.eigvals(np.linalg.lstsq(U1, U2, rcond=None)[0])
    return np.log(z.astype(complex)) / dt


@pytest.mark.parametrize("trail_mm,speed_kmh", [(15, 40.0), (29, 65.0), (46, 100.0)])
def test_eigenvalues_match_the_nonlinear_equations_at_small_amplitude(trail_mm, speed_kmh):
    """Each oscillatory eigenvalue against a free decay of the *nonlinear* equations.

    The trajectory comes from ``nonlinear_system`` (Magic-Formula tyres, exact lag
    states, its own first-order assembly), integrated by DOP853 at an amplitude of
    1e-5 rad, never from the state matrix; the poles are read off the samples by an
    ESPRIT written in this file. The exact linearisation of that system is the model
    with the ``tyre_relaxation_lag`` effect, whose eigenvalues are compared.
    """
    from ttw_core.effects import get_effect
    preset = get_preset(f"ttw_ct{trail_mm}")
    model = build_model(preset.model, preset.params, effects=[get_effect("tyre_relaxation_lag")()])
    V = speed_kmh / 3.6
    A = model.state_matrices([V])[0][0]
    lam, vecs = np.linalg.eig(A)
    nls = model.nonlinear_system(V)
    assert nls.state_names == model.state_names
    u0 = np.zeros(1)
    checked = 0
    for k in np.flatnonzero(lam.imag > 0.5):
        x0 = vecs[:, k].real / np.max(np.abs(vecs[:, k])) * 1e-5
        periods = 4.0
        t_end = min(periods * 2 * np.pi / lam[k].imag, 2.0 / abs(lam[k].real))
        dt = t_end / 400
        t = np.arange(0.0, t_end, dt)
        sol = scipy.integrate.solve_ivp(lambda _t, x: nls.rhs(_t, x, u0), (0, t[-1]), x0, t_eval=t,
                                        method="DOP853", rtol=1e-11, atol=1e-16)
        assert sol.success
        poles = _esprit_poles(sol.y / np.abs(sol.y).max(axis=1, keepdims=True).clip(1e-30), dt, 2)
        p = poles[np.argmax(poles.imag)]
        assert p.real == pytest.approx(lam[k].real, rel=1e-4)
        assert p.imag == pytest.approx(lam[k].imag, rel=1e-4)
        checked += 1
    assert checked >= 2            # weave and wobble at least


def test_printed_inertia_entries_where_appendix_2_is_self_consistent():
    """Eq. A12 as printed: M11 = m, M13 = -m h, M33 = Jx (Jx about the ground line)."""
    p = get_preset("ttw_ct29").params
    M = model_for(29).parts.M_mech          # the mechanical inertia (Eq. A12 without the lag terms)
    assert M[0, 0] == pytest.approx(p.total_mass_kg)
    assert M[0, 2] == pytest.approx(-p.total_mass_kg * p.h_m)
    assert M[2, 2] == pytest.approx(128.984)                 # Table 4's Jx, used as printed
    assert M[0, 1] == 0.0                                     # G is the total centre of mass
    # Yaw-roll coupling: the tensor entry -integral(x z dm) = +19.62 kg m^2 (Table 4 Jxz = -19.62
    # read as the product of inertia, the sign the two-body layout gives).
    assert M[1, 2] == pytest.approx(19.62) and M[2, 1] == pytest.approx(19.62)


def test_roll_inertia_reading_moves_the_weave_as_documented():
    """The README's reading table: ours against Jx read as central (adds m h^2)."""
    p = get_preset("ttw_ct29").params
    V = 65 / 3.6

    def weave(params):
        A = build_model("sharp71_equivalent", params).state_matrices([V])[0][0]
        lam = np.linalg.eigvals(A)
        osc = lam[lam.imag > 0.5]
        return osc[np.argmin(osc.imag)]
    ours = weave(p)
    central = weave(p.with_overrides(Jx_kgm2=p.Jx_kgm2 + p.total_mass_kg * p.h_m ** 2))
    assert ours.real == pytest.approx(-3.05, abs=0.02) and ours.imag == pytest.approx(10.07, abs=0.02)
    assert abs(central - ours) > 1.0          # the reading matters: more than 1 1/s on the weave


# -- the qualitative picture of Sect. 5 ----------------------------------------------

def test_weave_wobble_and_trail_sensitivity_of_section_5():
    from ttw_core.stability import eigen_sweep
    speeds = np.array([40.0, 65.0, 100.0, 120.0]) / 3.6
    sweeps = {ct: eigen_sweep(model_for(ct), speeds) for ct in (15, 29, 46)}
    for s in sweeps.values():
        assert {"weave", "wobble", "capsize"} <= set(s.labels)
        assert np.all(s.mode("weave").frequency_hz < s.mode("wobble").frequency_hz)
        assert s.mode("capsize").real_part_per_s[-1] > 0          # capsize unstable at 120 km/h
        assert np.all(s.mode("weave").oscillatory) and np.all(s.mode("wobble").oscillatory)
    k = 1  # 65 km/h
    d_wobble = abs(sweeps[46].mode("wobble").real_part_per_s[k] - sweeps[15].mode("wobble").real_part_per_s[k])
    d_weave = abs(sweeps[46].mode("weave").real_part_per_s[k] - sweeps[15].mode("weave").real_part_per_s[k])
    f_wobble = abs(sweeps[46].mode("wobble").frequency_hz[k] - sweeps[15].mode("wobble").frequency_hz[k])
    f_weave = abs(sweeps[46].mode("weave").frequency_hz[k] - sweeps[15].mode("weave").frequency_hz[k])
    assert d_wobble > 3 * d_weave      # wobble damping much more sensitive to the castor trail
    assert f_wobble > 5 * f_weave


def test_outputs_include_tilt_lever_angle_with_the_paper_ratio():
    model = model_for(29)
    names, units, Cy = model.output_matrix(18.0)
    assert names[:2] == ("steer_angle", "roll_angle")
    row = Cy[names.index("tilt_lever_angle")]
    assert row[model.state_names.index("phi")] == pytest.approx(5 / 6)


def test_lag_state_form_converges_to_quasi_static_form_at_high_speed():
    """The exact lag states (Eq. A10) and the quasi-static expansion of Appendix 2
    agree when |lambda| sigma / V is small, and part ways as it grows."""
    model = model_for(29)
    def roots(v):
        q = np.linalg.eigvals(model.state_matrices([v])[0][0])
        E, A, _ = model.lag_state_descriptor(np.array([v]))
        l = np.linalg.eigvals(np.linalg.solve(E[0], A[0]))
        return q, l
    errs = []
    for v in (10.0, 40.0, 160.0):
        q, l = roots(v)
        osc = q[q.imag > 1.0]
        errs.append(max(np.min(np.abs(l[:, None] - osc[None, :]), axis=0) / np.abs(osc)))
    assert errs[2] < errs[1] < errs[0]
    assert errs[2] < 2e-3
