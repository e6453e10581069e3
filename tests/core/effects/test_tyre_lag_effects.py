"""tyre_relaxation_lag and tyre_carcass_compliance: exact lag states (Amati 2011 Eq. A10).

The linear path with a lag effect must equal the linearisation of the model's
nonlinear path (whose tyre curves have the Table 4 slopes at zero), which the
time-history code relies on."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from ttw_core.effects import get_effect
from ttw_core.models import SpeedError, build_model
from ttw_core.params.presets import get_preset

P29 = get_preset("ttw_ct29").params
LAG = get_effect("tyre_relaxation_lag")
CARCASS = get_effect("tyre_carcass_compliance")


def model(*effects, params=P29):
    return build_model("sharp71_equivalent", params, effects=list(effects))


def numeric_jacobian(system, h=1e-7):
    n = len(system.state_names)
    u0 = np.zeros(len(system.input_names))
    J = np.zeros((n, n))
    for j in range(n):
        e = np.zeros(n); e[j] = h
        J[:, j] = (system.rhs(0.0, e, u0) - system.rhs(0.0, -e, u0)) / (2 * h)
    e = np.array([1e-3])
    Bu = (system.rhs(0.0, np.zeros(n), e) - system.rhs(0.0, np.zeros(n), -e)) / 2e-3
    return J, Bu


@pytest.mark.parametrize("speed", [0.5, 3.0, 65 / 3.6, 40.0])
def test_state_matrices_equal_the_linearised_nonlinear_path(speed):
    m = model(LAG())
    system = m.nonlinear_system(speed)
    assert system.state_names == m.state_names
    assert m.state_names[8:] == ("front_slip_lagged", "rear_slip_lagged")
    A, B = (x[0] for x in m.state_matrices([speed]))
    J, Bu = numeric_jacobian(system)
    assert_allclose(J, A, rtol=0, atol=1e-6 * np.abs(A).max())
    assert_allclose(Bu, B[:, 0], rtol=1e-9, atol=1e-12)


def test_state_matrices_equal_the_descriptor_and_the_legacy_lag_descriptor():
    m = model(LAG())
    v = np.array([1.0, 18.0, 30.0])
    A, B = m.state_matrices(v)
    E, A2, B2 = m.descriptor(v)
    assert_allclose(A, np.linalg.solve(E, A2), rtol=1e-12, atol=1e-9)
    E3, A3, B3 = model().lag_state_descriptor(v)
    assert_allclose(E, E3) and assert_allclose(A2, A3)


def test_below_the_quasi_static_singular_speed_the_lag_model_works():
    base, lag = model(), model(LAG())
    vmin = base.min_speed_mps()
    assert vmin > 1.0 and lag.min_speed_mps() == 0.0
    lam = np.linalg.eigvals(lag.state_matrices([0.2 * vmin, 0.5])[0])
    assert np.all(np.isfinite(lam))
    for bad in (0.0, -1.0, np.nan):
        with pytest.raises(SpeedError, match="speeds_mps"):
            lag.state_matrices([bad])
    with pytest.raises(SpeedError):
        lag.nonlinear_system(0.0)


def test_override_of_the_relaxation_lengths_reaches_both_paths():
    eff = LAG(front_relaxation_length_m=0.1, rear_relaxation_length_m=0.05)
    m = model(eff)
    ref = model(params=P29.with_overrides(front_relaxation_length_m=0.1, rear_relaxation_length_m=0.05))
    assert_allclose(m.state_matrices([12.0])[0], model(LAG(), params=ref.params).state_matrices([12.0])[0])
    A = m.state_matrices([12.0])[0][0]
    J, _ = numeric_jacobian(m.nonlinear_system(12.0))
    assert_allclose(J, A, atol=1e-6 * np.abs(A).max())
    # the lag row of the front tyre: alphabar' = (V / sigma) (alpha - alphabar)
    k = m.state_names.index("front_slip_lagged")
    assert A[k, k] == pytest.approx(-12.0 / 0.1)


def test_lag_model_converges_to_the_quasi_static_base_at_high_speed():
    """|lambda| sigma / V -> 0: the exact and quasi-static forms agree (Appendix 2)."""
    base, lag = model(), model(LAG())
    errs = []
    for v in (10.0, 40.0, 160.0):
        q = np.linalg.eigvals(base.state_matrices([v])[0][0])
        l = np.linalg.eigvals(lag.state_matrices([v])[0][0])
        osc = q[q.imag > 1.0]
        errs.append(np.max(np.min(np.abs(l[:, None] - osc[None, :]), axis=0) / np.abs(osc)))
    assert errs[2] < errs[1] < errs[0] and errs[2] < 2e-3


@pytest.mark.parametrize("cls", [LAG, CARCASS])
def test_zero_strength_is_the_base_model_without_relaxation(cls):
    """Zero relaxation length (or a rigid carcass): no lag states, the lag-free base model."""
    p0 = P29.with_overrides(front_relaxation_length_m=0.0, rear_relaxation_length_m=0.0)
    m = model(cls.zero_strength())
    assert m.extra_state_names == () and m.state_names == model(params=p0).state_names
    v = np.array([2.0, 18.0])
    assert_allclose(m.state_matrices(v)[0], model(params=p0).state_matrices(v)[0], rtol=1e-13, atol=1e-10)
    assert m.nonlinear_system(5.0).state_names == m.state_names
    assert model(cls.zero_strength(), params=p0).min_speed_mps() == 0.0


def test_one_lagged_tyre_adds_one_state():
    m = model(LAG(rear_relaxation_length_m=0.0))
    assert m.extra_state_names == ("front_slip_lagged",)
    A = m.state_matrices([15.0])[0][0]
    J, _ = numeric_jacobian(m.nonlinear_system(15.0))
    assert_allclose(J, A, atol=1e-6 * np.abs(A).max())


def test_carcass_compliance_relaxation_length_is_stretched_string():
    """sigma_i = C_ialpha * compliance_i * (1 + k1 V + k2 V^2) (Pacejka 2002 Ch. 5; Eq. A11 shape)."""
    eff = CARCASS(front_compliance_m_per_N=2e-6, rear_compliance_m_per_N=3e-6,
                  speed_coefficient_per_mps=0.01, speed2_coefficient_per_mps2=0.001)
    m = model(eff)
    C1 = P29.C1alpha_per_load * P29.Fz1_N
    for v in (5.0, 20.0):
        A = m.state_matrices([v])[0][0]
        k = m.state_names.index("front_slip_lagged")
        sigma = C1 * 2e-6 * (1 + 0.01 * v + 0.001 * v * v)
        assert A[k, k] == pytest.approx(-v / sigma, rel=1e-12)
        J, _ = numeric_jacobian(m.nonlinear_system(v))
        assert_allclose(J, A, atol=1e-6 * np.abs(A).max())
    # default: zero-speed compliance from Table 4's sigma, so at V -> 0 the two lag effects agree
    no_speed = CARCASS(speed_coefficient_per_mps=0.0, speed2_coefficient_per_mps2=0.0)
    assert_allclose(model(no_speed).state_matrices([7.0])[0], model(LAG()).state_matrices([7.0])[0],
                    rtol=1e-12, atol=1e-9)
