"""The automatic Eq. 9 fit kept per log (ttw_core.validation.logfits): found again for the same content, never
for other content, bounded, and a comparison with it equals one without it."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from ttw_core.io import TrackLog, read_log
from ttw_core.validation import logfits
from ttw_core.validation.compare import mode_comparisons
from ttw_core.validation import studies as S

EXAMPLE = Path(__file__).resolve().parents[3] / "ttw_core" / "io" / "examples" / "ct29_77kmh_synthetic.csv"


@pytest.fixture(autouse=True)
def empty_cache():
    logfits.clear()
    yield
    logfits.clear()


@pytest.fixture
def counted(monkeypatch):
    """fit_log replaced by a counter that returns a token per call (no fitting), holding an array of 8 bytes per
    sample of the log."""
    calls = []

    def fake(log):
        calls.append(log)
        if log.n_samples < 300:
            raise ValueError("too short")
        return SimpleNamespace(call=len(calls), residual=np.zeros(log.n_samples))

    monkeypatch.setattr(logfits, "fit_log", fake)
    return calls


def _log(seed=0, n=500, name="a", speed_mps=20.0):
    t = np.arange(n) * 1e-3
    y = np.random.default_rng(seed).normal(size=n)
    return TrackLog(t, {"steer_angle": y}, speed_mps=speed_mps, castor_trail_m=0.029, name=name)


def test_the_same_content_read_again_finds_its_fit(counted):
    a, b = _log(), _log()
    assert a is not b
    first = logfits.automatic_fit(a)
    assert logfits.automatic_fit(b) is first
    assert len(counted) == 1


@pytest.mark.parametrize("change", ["sample", "speed", "name", "channel"])
def test_other_content_is_fitted_anew(counted, change):
    base = _log()
    y = base.channels["steer_angle"].copy()
    if change == "sample":
        y[250] = np.nextafter(y[250], np.inf)      # one sample, one ulp
        other = TrackLog(base.time_s, {"steer_angle": y}, speed_mps=20.0, castor_trail_m=0.029, name="a")
    elif change == "speed":
        other = _log(speed_mps=20.000001)
    elif change == "name":
        other = _log(name="b")
    else:
        other = TrackLog(base.time_s, {"tilt_lever_angle": y}, speed_mps=20.0, castor_trail_m=0.029, name="a")
    assert logfits.log_digest(other) != logfits.log_digest(base)
    assert logfits.automatic_fit(base).call != logfits.automatic_fit(other).call
    assert len(counted) == 2


def test_a_log_that_cannot_be_fitted_is_none_and_not_fitted_again(counted):
    short = _log(n=250)
    assert logfits.automatic_fit(short) is None
    assert logfits.automatic_fit(_log(n=250)) is None
    assert len(counted) == 1


def test_the_cache_keeps_the_most_recently_used(counted, monkeypatch):
    monkeypatch.setattr(logfits, "CACHE_SIZE", 2)
    a, b, c = _log(0), _log(1), _log(2)
    logfits.automatic_fit(a)
    logfits.automatic_fit(b)
    logfits.automatic_fit(a)          # a is now the most recent
    logfits.automatic_fit(c)          # evicts b
    assert len(counted) == 3
    logfits.automatic_fit(a)
    assert len(counted) == 3
    logfits.automatic_fit(b)
    assert len(counted) == 4


def test_a_comparison_with_the_kept_fit_equals_one_without_it():
    """The real fit: the per-mode table against a second model, with the fit kept from the comparison against a
    first one (the log read again), is the table an empty cache gives."""
    log = read_log(EXAMPLE.read_bytes(), format="csv")
    first = S.vehicle_model(S.STUDIES["control"])
    second = S.vehicle_model(S.STUDIES["steer_damping_mismatch"])
    assert mode_comparisons(first, log), "the example log's modes are compared"
    kept = mode_comparisons(second, read_log(EXAMPLE.read_bytes(), format="csv"))
    logfits.clear()
    fresh = mode_comparisons(second, log)
    assert fresh and kept == fresh


def test_the_cache_is_bounded_in_bytes(counted, monkeypatch):
    """Fits of 500 samples hold 4000 bytes here: a bound of 10 000 bytes keeps two, and a fit above the bound is
    returned but not kept."""
    monkeypatch.setattr(logfits, "CACHE_BYTES", 10_000)
    a, b, c = _log(0), _log(1), _log(2)
    for log in (a, b, c):
        logfits.automatic_fit(log)
    assert len(counted) == 3
    logfits.automatic_fit(a)          # evicted by c
    assert len(counted) == 4
    logfits.automatic_fit(c)
    assert len(counted) == 4
    big = _log(3, n=2000)             # 16 000 bytes
    assert logfits.automatic_fit(big).residual.nbytes == 16_000
    logfits.automatic_fit(_log(3, n=2000))
    assert len(counted) == 6
    logfits.automatic_fit(c)          # still kept: the big fit displaced nothing
    assert len(counted) == 6


def test_a_real_fit_reports_its_bytes():
    log = read_log(EXAMPLE.read_bytes(), format="csv")
    fit = logfits.automatic_fit(log)
    n = int(np.count_nonzero((log.time_s >= fit.window[0] - 1e-9) & (log.time_s <= fit.window[1] + 1e-9)))
    assert logfits.fit_bytes(fit) >= 8 * n * 3    # at least the window's time, observed and residual
    assert logfits.fit_bytes(None) == 0
