"""Compare a vehicle model with track-test logs (the validation loop, step 1).

For every log the same test is simulated at the log's speed; the unmeasured
torque pulse (and optionally named calibration parameters, jointly over all
logs) is estimated by least squares (:mod:`.jointfit`). Reported:

* time-history error per channel: ``NRMSE = RMS(residual) / RMS(measured)`` over
  the free decay (from the first extremum after the hit,
  :func:`ttw_core.fitting.window.free_decay_window`: the same samples for every
  model), both about their mean;
* per mode: the automatic Eq. 9 fit of the log (:func:`ttw_core.fitting.fit_log`:
  its own free-decay window, real terms, delta and phi_l jointly; kept per log for the
  next comparison, :mod:`.logfits`) against the
  model's eigenvalue at the log's speed, their difference and its z-score
  (significant when |z| > 3). The z-scores use the fit's standard errors, which
  come from an AR noise model fitted with the poles (:mod:`ttw_core.fitting.noise`),
  so that coloured sensor noise does not turn into "significant" differences;
  a mode the fit does not resolve is not compared;
* where it fails: the error per log, channel and time window (0.5 s windows of
  the free decay, RMS residual in noise sigmas), the residual's dominant spectral
  peaks and its whiteness (Ljung-Box).

``total_error`` is the mean NRMSE over logs and channels: the one number an
error history tracks from version to version.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from ..fitting.window import free_decay_window
from ..io.logs import TrackLog
from ..models.base import Model
from ..stability import eigen_sweep
from .jointfit import DEFAULT_CHANNELS, JointFitResult, PulseEstimate, fit_logs
from .logfits import automatic_fit
from .parameters import resolve
from .residuals import SpectrumPeak, ljung_box, spectrum_peaks

#: |z| above this marks a pole difference as significant.
Z_SIGNIFICANT = 3.0
#: A measured mode is compared with the nearest model mode only within this relative frequency distance.
MATCH_FRACTION = 0.5
#: Length of the windows the free-decay error is split into [s].
WINDOW_S = 0.5


@dataclass(frozen=True)
class ChannelError:
    channel: str
    nrmse: float
    rms_residual: float          # SI
    rms_measured: float          # SI
    noise_rms: float             # SI (robust estimate from the log)
    noise_floor_nrmse: float     # the NRMSE a perfect model would show (noise / measured)


@dataclass(frozen=True)
class ModeComparison:
    label: str
    measured_frequency_hz: float
    measured_frequency_hz_se: float
    measured_real_part_per_s: float
    measured_real_part_per_s_se: float
    model_frequency_hz: float
    model_real_part_per_s: float
    z_frequency: float
    z_real_part: float
    significant: bool

    @property
    def frequency_difference_hz(self) -> float:
        return self.model_frequency_hz - self.measured_frequency_hz

    @property
    def real_part_difference_per_s(self) -> float:
        return self.model_real_part_per_s - self.measured_real_part_per_s


@dataclass(frozen=True)
class WindowError:
    channel: str
    start_s: float
    stop_s: float
    rms_residual_sigmas: float   # RMS residual / noise level


@dataclass(frozen=True)
class LogComparison:
    name: str
    speed_mps: float
    pulse: PulseEstimate
    channels: tuple[ChannelError, ...]
    modes: tuple[ModeComparison, ...]
    windows: tuple[WindowError, ...]
    spectrum_peaks: dict[str, tuple[SpectrumPeak, ...]]
    ljung_box_pvalue: dict[str, float]
    free_decay_start_s: float
    time_s: np.ndarray = field(repr=False)
    measured: dict[str, np.ndarray] = field(repr=False)
    simulated: dict[str, np.ndarray] = field(repr=False)

    @property
    def nrmse(self) -> float:
        return float(np.mean([c.nrmse for c in self.channels]))


@dataclass(frozen=True)
class Comparison:
    """Result of :func:`compare` (frozen; ``to_dict()`` for JSON)."""

    model_name: str
    effects: tuple[str, ...]
    calibrated: dict[str, tuple[float, float]]      # name -> (value, standard error)
    logs: tuple[LogComparison, ...]
    total_error: float
    noise_floor: float
    failures: tuple[str, ...]
    fit: JointFitResult = field(repr=False)

    def to_dict(self, *, include_series: bool = False) -> dict[str, Any]:
        def f(x):
            return None if x is None or (isinstance(x, float) and not math.isfinite(x)) else float(x)
        out = {
            "model": self.model_name, "effects": list(self.effects),
            "calibrated": {k: {"value": f(v), "se": f(s)} for k, (v, s) in self.calibrated.items()},
            "total_error": f(self.total_error), "noise_floor": f(self.noise_floor),
            "failures": list(self.failures),
            "n_samples": self.fit.n_samples, "n_effective_samples": f(self.fit.n_eff),
            "logs": [],
        }
        for lc in self.logs:
            d = {
                "name": lc.name, "speed_kmh": lc.speed_mps * 3.6, "pulse": lc.pulse.to_dict(), "nrmse": f(lc.nrmse),
                "free_decay_start_s": lc.free_decay_start_s,
                "channels": [{k: (f(v) if not isinstance(v, str) else v) for k, v in c.__dict__.items()}
                             for c in lc.channels],
                "modes": [{**{k: (f(v) if not isinstance(v, (str, bool)) else v) for k, v in m.__dict__.items()},
                           "frequency_difference_hz": f(m.frequency_difference_hz),
                           "real_part_difference_per_s": f(m.real_part_difference_per_s)} for m in lc.modes],
                "windows": [{k: (f(v) if not isinstance(v, str) else v) for k, v in w.__dict__.items()}
                            for w in lc.windows],
                "spectrum_peaks": {c: [{"frequency_hz": p.frequency_hz, "power_fraction": p.power_fraction}
                                       for p in peaks] for c, peaks in lc.spectrum_peaks.items()},
                "ljung_box_pvalue": {c: f(p) for c, p in lc.ljung_box_pvalue.items()},
            }
            if include_series:
                d["time_s"] = lc.time_s.tolist()
                d["measured"] = {c: v.tolist() for c, v in lc.measured.items()}
                d["simulated"] = {c: v.tolist() for c, v in lc.simulated.items()}
            out["logs"].append(d)
        return out


def compare(model: Model, logs: Sequence[TrackLog], *, calibrate: Sequence[str] = (),
            channels: Sequence[str] = DEFAULT_CHANNELS, fit_modes: bool = True) -> Comparison:
    """Compare ``model`` with ``logs``; see the module docstring.

    Parameters
    ----------
    model : vehicle model with its effects.
    logs : track-test logs (no torque channel needed).
    calibrate : parameter names fitted jointly over all logs (parameter-set
        fields, ``relaxation_length_m``, or ``effect.parameter``).
    channels : channels compared.
    fit_modes : also fit Eq. 9 to each log and compare poles (slower).
    """
    free = [resolve(model, name) for name in calibrate]
    fit = fit_logs(model, logs, free=free, channels=channels)
    return comparison_from_fit(fit, logs, channels, fit_modes=fit_modes)


def comparison_from_fit(fit: JointFitResult, logs: Sequence[TrackLog], channels: Sequence[str],
                        *, fit_modes: bool = True) -> Comparison:
    model = fit.model
    log_cmps = []
    for i, log in enumerate(logs):
        i0, i1 = fit.windows[i]
        t = log.time_s[i0:i1]
        names = [c for c in channels if c in log.channels]
        pulse = fit.pulses[i]
        # The free decay is located on the data (the first extremum after the hit), not on a
        # model's fitted pulse, so that every version is scored over the same samples.
        try:
            t_free = float(free_decay_window(log)[0])
        except ValueError:
            t_free = pulse.start_s + pulse.duration_s + 0.02
        free = t >= t_free
        chans, windows, peaks, lb = [], [], {}, {}
        measured, simulated = {}, {}
        for c, name in enumerate(names):
            y = log.channels[name][i0:i1]
            s = fit.simulated[i][c]
            r = y - s
            measured[name], simulated[name] = y, s
            yf, rf = y[free], r[free]
            rms_m = float(np.sqrt(np.mean((yf - yf.mean()) ** 2))) if yf.size else math.nan
            rms_r = float(np.sqrt(np.mean((rf - rf.mean()) ** 2))) if rf.size else math.nan
            noise = float(fit.sigma[i][c])
            chans.append(ChannelError(name, rms_r / rms_m if rms_m > 0 else math.inf, rms_r, rms_m, noise,
                                      noise / rms_m if rms_m > 0 else math.inf))
            tf = t[free]
            edges = np.arange(tf[0], tf[-1] + 1e-9, WINDOW_S) if tf.size else np.array([])
            for a in edges:
                sel = (tf >= a) & (tf < a + WINDOW_S)
                if sel.sum() >= 20:
                    windows.append(WindowError(name, float(a), float(min(a + WINDOW_S, tf[-1])),
                                               float(np.sqrt(np.mean(rf[sel] ** 2)) / noise)))
            peaks[name] = spectrum_peaks(rf, log.sample_rate_hz)
            lb[name] = ljung_box(rf / noise)[1] if rf.size > 50 else math.nan
        modes = mode_comparisons(model, log) if fit_modes else ()
        log_cmps.append(LogComparison(log.name, log.speed_mps, pulse, tuple(chans), tuple(modes), tuple(windows),
                                      peaks, lb, float(t_free), t, measured, simulated))
    total = float(np.mean([c.nrmse for lc in log_cmps for c in lc.channels]))
    floor = float(np.mean([c.noise_floor_nrmse for lc in log_cmps for c in lc.channels]))
    calibrated = {n: (fit.values[n], fit.se[n]) for n in fit.names}
    return Comparison(model.name, tuple(e.name for e in model.effects), calibrated, tuple(log_cmps), total,
                      floor, _failures(log_cmps), fit)


def mode_comparisons(model: Model, log: TrackLog) -> list[ModeComparison]:
    """Each resolved mode of the log's automatic Eq. 9 fit against the model's nearest oscillatory eigenvalue
    at the log's speed: the differences in frequency [Hz] and real part [1/s] over the fit's standard errors
    (z-scores; significant when either |z| > ``Z_SIGNIFICANT``). Empty when the log does not fit."""
    fit = automatic_fit(log)   # kept per log: it does not depend on the model
    if fit is None or not fit.converged:   # a log too short or too noisy for Eq. 9: no pole comparison
        return []
    try:
        sweep = eigen_sweep(model, [log.speed_mps], critical_speeds=False)
    except ValueError:
        return []
    out = []
    model_modes = [m for m in sweep.modes if m.oscillatory[0]]
    used: set[str] = set()
    for est in fit.modes:
        if not getattr(est, "resolved", True):
            continue
        f_meas = float(est.frequency_hz)
        cand = [m for m in model_modes if m.label not in used]
        if not cand:
            break
        best = min(cand, key=lambda m: abs(m.frequency_hz[0] - f_meas) / max(f_meas, 1e-6))
        if abs(best.frequency_hz[0] - f_meas) > MATCH_FRACTION * f_meas:
            continue          # no model mode near it (e.g. a mode a missing effect adds): not compared
        used.add(best.label)
        f_se = float(getattr(est, "frequency_hz_se", math.nan))
        re_meas = float(getattr(est, "real_part_per_s", -est.decay_rate_per_s))
        re_se = float(getattr(est, "decay_rate_per_s_se", math.nan))
        fz = (best.frequency_hz[0] - f_meas) / f_se if f_se > 0 else math.nan
        rz = (best.real_part_per_s[0] - re_meas) / re_se if re_se > 0 else math.nan
        sig = bool((abs(fz) > Z_SIGNIFICANT) or (abs(rz) > Z_SIGNIFICANT))
        out.append(ModeComparison(best.label, f_meas, f_se, re_meas, re_se, float(best.frequency_hz[0]),
                                  float(best.real_part_per_s[0]), float(fz), float(rz), sig))
    return out


def _failures(log_cmps: Sequence[LogComparison]) -> tuple[str, ...]:
    """Plain-language list of where the model fails, worst first."""
    items = []
    for lc in log_cmps:
        for c in lc.channels:
            excess = c.nrmse / max(c.noise_floor_nrmse, 1e-12)
            if excess > 1.5:
                items.append((excess, f"{lc.name} ({lc.speed_mps * 3.6:.0f} km/h) {c.channel}: NRMSE "
                                      f"{c.nrmse:.3f}, {excess:.1f}x the noise floor {c.noise_floor_nrmse:.3f}"))
        for m in lc.modes:
            if m.significant:
                items.append((max(abs(m.z_frequency), abs(m.z_real_part)) / 3.0,
                              f"{lc.name}: {m.label} pole off by {m.frequency_difference_hz:+.2f} Hz and "
                              f"{m.real_part_difference_per_s:+.2f} 1/s (z = {m.z_frequency:.1f}, {m.z_real_part:.1f})"))
        bad_w = [w for w in lc.windows if w.rms_residual_sigmas > 2.0]
        if bad_w:
            w = max(bad_w, key=lambda w: w.rms_residual_sigmas)
            items.append((w.rms_residual_sigmas / 2.0, f"{lc.name} {w.channel}: worst window "
                                                        f"{w.start_s:.2f}-{w.stop_s:.2f} s at {w.rms_residual_sigmas:.1f} noise sigmas"))
        for ch, peaks in lc.spectrum_peaks.items():
            if peaks and peaks[0].power_fraction > 0.3 and lc.ljung_box_pvalue.get(ch, 1.0) < 1e-3:
                items.append((peaks[0].power_fraction * 2, f"{lc.name} {ch}: residual dominated by "
                                                           f"{peaks[0].frequency_hz:.1f} Hz ({peaks[0].power_fraction:.0%} of its power)"))
    items.sort(key=lambda x: -x[0])
    return tuple(s for _, s in items)
