"""Declared parameter uncertainty: the presets' priors, how a prior enters the joint fit,
and the criterion (ttw_core.validation.parameters / jointfit / diagnose)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ttw_core.io import TrackLog
from ttw_core.models import build_model
from ttw_core.params.presets import MEIJAARD2007_UNCERTAINTY, PRESETS, TTW16_UNCERTAINTY, TTW_UNCERTAINTY, get_preset
from ttw_core.simulation import HalfSinePulse, simulate
from ttw_core.validation import fit_logs, resolve
from ttw_core.validation.diagnose import DEFAULT_RECALIBRATION, candidate_specs, criterion, recalibration_names
from ttw_core.validation.parameters import PRIOR_SPAN


def _model(params=None):
    p = get_preset("ttw_ct29")
    return build_model(p.model, params or p.params)


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_every_preset_declares_documented_uncertainties(name):
    params = PRESETS[name].params
    table = {"whipple_benchmark": MEIJAARD2007_UNCERTAINTY, "sharp71_equivalent": TTW_UNCERTAINTY,
             "ttw_multibody": TTW16_UNCERTAINTY}[PRESETS[name].model]
    assert params.uncertainty == {k: u.sd for k, u in table.items()}
    for key, u in table.items():
        value = getattr(params, key)
        assert u.reason and any(tok in u.reason for tok in ("%", "mm", "cm")), key
        # a standard deviation between 1 % and 50 % of the value: an uncertainty, not a free parameter
        assert 0.01 * abs(value) <= u.sd <= 0.5 * abs(value), (key, value, u.sd)


def test_ttw_priors_cover_inertias_geometry_tyres_and_steering():
    keys = set(TTW_UNCERTAINTY)
    assert {"Jx_kgm2", "Jxz_kgm2", "h_m", "Jp1_kgm2", "Jp2_kgm2", "C1alpha_per_load", "C2alpha_per_load",
            "C1gamma_per_load", "C1Mz_per_load_m", "steer_damping_Nms_per_rad", "front_relaxation_length_m",
            "castor_trail_m"} <= keys


def test_resolve_attaches_the_declared_prior_and_bounds_it_by_sigmas():
    model = _model()
    p = resolve(model, "Jxz_kgm2")
    assert p.has_prior and p.prior_mean == pytest.approx(-19.62) and p.prior_sd == 5.0
    assert not p.log_scale
    assert p.lower == pytest.approx(-19.62 - PRIOR_SPAN * 5.0) and p.upper == pytest.approx(-19.62 + PRIOR_SPAN * 5.0)
    assert p.prior_z(-9.62) == pytest.approx(2.0)
    # an undeclared field keeps the flat search range; an explicit sd overrides the declaration
    q = resolve(model, "Jz_kgm2")
    assert not q.has_prior and q.log_scale
    assert resolve(model, "h_m", prior_sd=0.05).prior_sd == 0.05
    assert not resolve(model, "h_m", use_declared_prior=False).has_prior
    with pytest.raises(ValueError, match="h_m"):
        resolve(model, "h_m", prior_sd=-1.0)


def test_candidates_come_from_the_declared_uncertainty_with_a_fallback():
    model = _model()
    specs = candidate_specs(model, effects=[])
    assert [s.name for s in specs] == list(TTW_UNCERTAINTY)
    assert all(s.free[0].has_prior for s in specs)
    bare = _model(get_preset("ttw_ct29").params.model_copy(update={"uncertainty": {}}))
    assert recalibration_names(bare) == DEFAULT_RECALIBRATION
    assert [s.name for s in candidate_specs(bare, effects=[])] == list(DEFAULT_RECALIBRATION)
    assert not any(s.free[0].has_prior for s in candidate_specs(bare, effects=[]))


def _logs(model, noise=0.01, seed=3):
    rng = np.random.default_rng(seed)
    logs = []
    for kmh, peak, start, dur in [(45.0, 18.0, 0.05, 0.05), (80.0, -24.0, 0.02, 0.04)]:
        r = simulate(model, kmh / 3.6, HalfSinePulse(peak, dur, start), duration_s=2.0, pre_trigger_s=0.3)
        ch = {n: r.outputs[n] + noise * np.abs(r.outputs[n]).max() * rng.standard_normal(r.time_s.size)
              for n in ("steer_angle", "tilt_lever_angle")}
        logs.append(TrackLog(time_s=r.time_s, channels=ch, speed_mps=kmh / 3.6, name=f"{kmh:.0f}kmh"))
    return logs


@pytest.fixture(scope="module")
def roll_inertia_case():
    """Logs of a vehicle whose roll inertia is 20 % above the declared value."""
    p = get_preset("ttw_ct29").params
    truth = _model(p.with_overrides({"Jx_kgm2": 1.2 * p.Jx_kgm2}))
    logs = _logs(truth)
    base = fit_logs(_model(), logs)
    return logs, base, 1.2 * p.Jx_kgm2


def test_a_prior_pulls_the_estimate_by_its_weight(roll_inertia_case):
    """MAP estimate: a broad prior lets the data speak; a tight one holds the value near its mean;
    the fitted z-score and the prior rows' weight are reported, and RSS stays the data part."""
    logs, base, truth = roll_inertia_case
    model = _model()
    x0 = model.params.Jx_kgm2
    broad = fit_logs(model, logs, free=[resolve(model, "Jx_kgm2", prior_sd=100.0)], start=base)
    tight = fit_logs(model, logs, free=[resolve(model, "Jx_kgm2", prior_sd=0.01, lower=x0 - 40, upper=x0 + 40)],
                     start=base)
    assert broad.values["Jx_kgm2"] == pytest.approx(truth, rel=0.02)
    assert abs(tight.values["Jx_kgm2"] - x0) < 0.5 * abs(broad.values["Jx_kgm2"] - x0)
    assert broad.prior_weight == pytest.approx(math.sqrt(base.rss / base.n_eff))
    assert broad.prior_z["Jx_kgm2"] == pytest.approx((broad.values["Jx_kgm2"] - x0) / 100.0)
    assert broad.rss == pytest.approx(sum(float(np.sum(r ** 2)) for r in broad.residuals), rel=1e-9)
    # the posterior standard error cannot exceed the prior's
    assert tight.se["Jx_kgm2"] <= 0.01 * 1.05


def test_criterion_counts_a_prior_by_its_occam_factor():
    from ttw_core.validation.parameters import FreeParameter
    flat = FreeParameter("h_m", "parameter", 0.6, 0.4, 0.8, False, "m")
    prior = FreeParameter("h_m", "parameter", 0.6, 0.4, 0.8, False, "m", 0.587, 0.02)
    c0 = criterion(50.0, 1000, 200.0)
    assert criterion(50.0, 1000, 200.0, [flat]) - c0 == pytest.approx(math.log(200.0))
    # data no better than the prior: no cost beyond the prior misfit z^2
    assert criterion(50.0, 1000, 200.0, [prior], {"h_m": 1.5}, {"h_m": 0.02}) - c0 == pytest.approx(2.25)
    # pinned down by the data to sd/10: 2 ln 10 + z^2
    assert criterion(50.0, 1000, 200.0, [prior], {"h_m": 0.0}, {"h_m": 0.002}) - c0 == pytest.approx(2 * math.log(10))
