"""How the automatic Eq. 9 fit chooses its real terms, and what it answers when no order converges.

The real terms of a track log are the vehicle's real roots (the capsize root and a
fast one: ``ttw_ct29`` at 70 km/h has -31.1 and +0.10 1/s, eigenvalues of the
sharp71 state matrix). ``real_terms="bic"`` (the default) keeps those the BIC pays
for; ``"all_valid"`` keeps every real term whose fit is valid, as nuisance terms.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from realistic_logs import make_log
from ttw_core.fitting import fit_decay, fit_log
from ttw_core.fitting.order import Candidate, representatives, with_real_terms


def _cand(K, R, bic, reason=""):
    from ttw_core.fitting.basis import ModelSpec
    return Candidate(ModelSpec(K, R, "offset"), None, reason, bic)


def test_representatives_pick_the_lowest_bic_or_the_most_valid_real_terms():
    done = {(1, 0): _cand(1, 0, 10.0), (1, 1): _cand(1, 1, 12.0), (1, 2): _cand(1, 2, 9.0, "did not converge"),
            (2, 0): _cand(2, 0, 5.0), (2, 1): _cand(2, 1, 6.0), (2, 2): _cand(2, 2, 7.0),
            (3, 0): _cand(3, 0, 1.0, "a mode collapsed")}
    assert representatives(done) == {1: (1, 0), 2: (2, 0)}
    # The K is the caller's; only R changes; an invalid fit is never taken.
    assert with_real_terms(done, (2, 0), "all_valid") == (2, 2)
    assert with_real_terms(done, (1, 0), "all_valid") == (1, 1)
    assert with_real_terms(done, (2, 0), "bic") == (2, 0)
    with pytest.raises(ValueError, match="real_terms"):
        with_real_terms(done, (2, 0), "most")


def test_unknown_real_terms_rule_is_refused_by_name():
    t = np.arange(1000) * 1e-3
    with pytest.raises(ValueError, match="real_terms must be 'bic' or 'all_valid'"):
        fit_decay(np.cos(10 * t), time_s=t, real_terms="many")


def test_no_valid_order_answers_not_converged_with_the_reasons():
    """A log where every order with the caller's two real terms fails: before, the fit raised RuntimeError
    ("the best attempt cannot be evaluated", found on this seed); now it answers ``converged: false`` with
    every order's reason in the notes, and no mode is called resolved."""
    log, _ = make_log(10_018, "ttw_ct29", 70.0, noise="white")
    fit = fit_log(log, n_real=2)
    assert not fit.converged
    note = next(n for n in fit.notes if n.startswith("no order gave a valid fit"))
    assert "K=1, R=2" in note and "K=2, R=2" in note
    assert not any(m.resolved for m in fit.modes)


@pytest.mark.slow
def test_keeping_every_valid_real_term_removes_the_omitted_root_bias():
    """AR(1) noise (rho = 0.9) hides the fast real root from the BIC, and leaving it out biases the modes it
    overlaps. Measured on 40 logs of ttw_ct29 at 70 km/h (seeds 10000-10039, 12-bit): mean z-scores
    (weave frequency, weave decay, wobble frequency, wobble decay) -0.70 / +0.81 / -0.23 / -1.43 with
    ``"bic"`` (R = 0 on 39 of 40 logs), -0.01 / +0.09 / -0.20 / -0.70 with ``"all_valid"``; the same logs
    without quantisation gave the same BIC bias (-0.70 / +0.63 / -0.34 / -1.28), so it is not the ADC."""
    z = {}
    for rule in ("bic", "all_valid"):
        rows = []
        for seed in range(40):
            log, truth = make_log(10_000 + seed, "ttw_ct29", 70.0, noise="ar1")
            fit = fit_log(log, real_terms=rule)
            row = []
            for pole in (truth.weave, truth.wobble):
                f, s = pole.imag / (2 * math.pi), -pole.real
                near = [m for m in fit.modes if abs(m.frequency_hz - f) < 0.3 * f]
                if not near:
                    row += [np.nan, np.nan]
                    continue
                m = min(near, key=lambda m: abs(m.frequency_hz - f))
                row += [(m.frequency_hz - f) / m.frequency_hz_se, (m.decay_rate_per_s - s) / m.decay_rate_per_s_se]
            rows.append(row)
        z[rule] = np.nanmean(np.array(rows), axis=0)
    assert abs(z["bic"][3]) > 1.0 and abs(z["bic"][0]) > 0.4, z          # the bias is there with the BIC's R
    assert np.all(np.abs(z["all_valid"]) < 0.5 * np.maximum(np.abs(z["bic"]), 1.0)), z
    assert abs(z["all_valid"][3]) < 0.8 * abs(z["bic"][3]) - 0.3, z
