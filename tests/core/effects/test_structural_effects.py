"""frame_torsional_compliance, frame_lateral_compliance, rider_lean: coupled dofs from the
generated Kane model (tools/derive_sharp71.py).

References: Amati 2011 Table 3 (stiffness 1.98e5 N m/rad and 5.64e5 N/m, damping
15.81 N m s/rad and 97.67 N s/m) and Sect. 5 (the compliance modes are "almost
three and five times" the wobble frequency and only slightly affect weave and
wobble, in the 16-dof multibody model)."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from ttw_core.effects import get_effect
from ttw_core.models import build_model
from ttw_core.models.sharp71 import build_parts
from ttw_core.params.presets import get_preset
from ttw_core.stability import eigen_sweep

P29 = get_preset("ttw_ct29").params
STRUCTURAL = {"frame_torsional_compliance": "frame_twist", "frame_lateral_compliance": "front_lateral_flex",
              "rider_lean": "rider_lean"}
V65 = 65 / 3.6


def model(*effects, params=P29):
    return build_model("sharp71_equivalent", params, effects=list(effects))


def eig(m, v=V65):
    return np.linalg.eigvals(m.state_matrices([v])[0][0])


def matched_error(lam_base, lam):
    """Max relative distance of each base eigenvalue to the nearest eigenvalue of lam."""
    err = [np.min(np.abs(lam - x)) / max(abs(x), 1.0) for x in lam_base]
    return max(err)


@pytest.mark.parametrize("name", sorted(STRUCTURAL))
def test_coordinates_states_and_table3_values(name):
    m = model(get_effect(name)())
    dof = STRUCTURAL[name]
    assert m.all_dof_names == ("y", "psi", "phi", "delta", dof)
    assert m.state_names[:5] == m.all_dof_names and m.state_names[5:] == tuple(f"{d}_dot" for d in m.all_dof_names)
    sys = m.linearize(V65)
    assert sys.M.shape == (5, 5) and sys.A.shape == (10, 10)
    k = {"frame_torsional_compliance": 1.98e5, "frame_lateral_compliance": 5.64e5, "rider_lean": 1e4}[name]
    c = {"frame_torsional_compliance": 15.81, "frame_lateral_compliance": 97.67, "rider_lean": 156.0}[name]
    P = m.assembly.parts                              # mechanical part (tyres are added on top)
    assert P.C_mech0[4, 4] == pytest.approx(c)        # Table 3 damping (rider: Sharp 1994)
    assert P.C_mech0[4, :4].tolist() == [0, 0, 0, 0]
    assert P.K_mech[4, 4] == pytest.approx(k, rel=0.05)   # spring (+ small gravity / normal-load terms)
    assert_allclose(sys.M[:4, :4], model().linearize(V65).M)  # base block untouched: totals kept


@pytest.mark.parametrize("name", sorted(STRUCTURAL))
def test_infinite_stiffness_reproduces_the_base_model(name):
    base = eig(model())
    lam = eig(model(get_effect(name).zero_strength()))
    assert matched_error(base, lam) < 1e-7
    # convergence like 1/k towards the rigid joint
    cls = get_effect(name)
    key = [p.name for p in cls.parameters if p.name.startswith("stiffness")][0]
    errs = [matched_error(base, eig(model(cls(**{key: k})))) for k in (1e7, 1e8, 1e9)]
    assert errs[0] > errs[1] > errs[2]
    assert 5 < errs[0] / errs[1] < 20 and 5 < errs[1] / errs[2] < 20


def test_all_structural_dofs_together_in_a_fixed_order():
    effects = [get_effect(n)() for n in ("rider_lean", "frame_lateral_compliance", "frame_torsional_compliance")]
    m = model(*effects)
    assert m.all_dof_names[4:] == ("frame_twist", "front_lateral_flex", "rider_lean")
    assert_allclose(m.state_matrices([V65])[0], model(*effects[::-1]).state_matrices([V65])[0])
    # twist and lateral flex move the same body: coupled inertia (m1 times the twist-axis lever)
    M = m.assembly.parts.M_mech
    assert abs(M[4, 5]) > 1.0 and M[5, 5] == pytest.approx(P29.front_mass_kg)
    assert M[4, 6] == 0.0 and M[5, 6] == 0.0          # the rider is on the rear frame


def test_default_compliance_modes_are_stiff_and_only_nudge_weave_and_wobble():
    """Amati 2011 Sect. 5: modes 3 and 4 at ~3x and ~5x the wobble frequency; weave and
    wobble only slightly affected (multibody model)."""
    grid = np.array([55.0, 60.0, 65.0, 70.0, 75.0]) / 3.6
    base = eigen_sweep(model(), grid, critical_speeds=False)
    f_wob = base.mode("wobble").frequency_hz[2]
    for name in ("frame_torsional_compliance", "frame_lateral_compliance"):
        s = eigen_sweep(model(get_effect(name)()), grid, critical_speeds=False)
        extra = s.mode(STRUCTURAL[name] + "_oscillation")
        assert 2.5 < extra.frequency_hz[2] / f_wob < 6.0
        for lab in ("weave", "wobble"):
            d = abs(s.mode(lab).eigenvalues[2] - base.mode(lab).eigenvalues[2])
            assert 1e-4 < d / abs(base.mode(lab).eigenvalues[2]) < 0.05


def test_rider_lean_totals_are_unchanged_and_a_soft_rider_matters():
    eff = get_effect("rider_lean")()
    m = model(eff)
    sys = m.linearize(V65)
    # rider row: hinge inertia Jr_x + m_r (h_r - h_hinge)^2; gravity lowers the restraint stiffness
    d = eff.cg_height_m - eff.hinge_height_m
    assert sys.M[4, 4] == pytest.approx(eff.roll_inertia_kgm2 + eff.mass_kg * d * d)
    assert sys.K[4, 4] == pytest.approx(eff.stiffness_Nm_per_rad - eff.mass_kg * P29.gravity_mps2 * d)
    assert sys.M[4, 2] == pytest.approx(eff.roll_inertia_kgm2 - eff.mass_kg * eff.cg_height_m * (-d))
    soft = model(eff.with_values(stiffness_Nm_per_rad=800.0, damping_Nms_per_rad=50.0))
    assert matched_error(eig(model()), eig(soft)) > 1e-3
    with pytest.raises(ValueError, match="rider_lean"):
        model(eff.with_values(mass_kg=100.0, cg_height_m=2.5))


def test_structural_effects_in_the_nonlinear_path_linearise_to_the_linear_path():
    effects = [get_effect(n)() for n in STRUCTURAL] + [get_effect("tyre_relaxation_lag")()]
    m = model(*effects)
    system = m.nonlinear_system(V65)
    assert system.state_names == m.state_names
    n = len(system.state_names)
    J = np.zeros((n, n))
    for j in range(n):
        e = np.zeros(n); e[j] = 1e-7
        J[:, j] = (system.rhs(0, e, np.zeros(1)) - system.rhs(0, -e, np.zeros(1))) / 2e-7
    A = m.state_matrices([V65])[0][0]
    assert_allclose(J, A, atol=1e-6 * np.abs(A).max())
    out = system.outputs(np.eye(n)[:, [m.state_names.index("psi_dot")]])
    assert out["yaw_rate"][0] == 1.0 and out["steer_angle"][0] == 0.0


def test_geometry_parameters_move_the_coupling():
    """The twist axis height sets the front contact's lateral lever (wF): at the
    ground the twist is nearly a pure camber change."""
    lo = model(get_effect("frame_torsional_compliance")(axis_height_m=0.0)).assembly.parts
    hi = model(get_effect("frame_torsional_compliance")(axis_height_m=0.5)).assembly.parts
    assert abs(lo.wF[0, 4]) < 0.05 < abs(hi.wF[0, 4])
    assert lo.gq[0, 4] == pytest.approx(np.cos(P29.castor_angle_rad))   # camber per twist
    assert lo.sq[0, 4] == pytest.approx(np.sin(P29.castor_angle_rad))   # heading per twist
    assert_allclose(build_parts(P29).M_mech, lo.M_mech[:4, :4])
