"""Where the free decay of a steering-impulse log is: the hit, the window, the window checks.

The track tests of Amati et al. (2011), Sect. 4 (Figs. 10-12): a quiet
pre-trigger, a hand hit on the handlebar at an unknown time (the torque is
usually not recorded), then the free decay that Eq. 9 describes (Fig. 15),
with sensor offset, drift, quantisation and the slow capsize root drifting the
roll.

* :func:`detect_impulse` finds the hit. With a ``steer_torque`` channel: the
  torque peak and the end of the pulse. Without it: from the steer *rate*
  (a Savitzky-Golay derivative over 11 ms), which a hand hit makes far larger
  than any drift or capsize motion can, so a drifting baseline or a growing
  roll is never taken for the response. The hit is the first lobe of the rate
  above half its largest value (the rebound after the hit can be faster); its onset
  the last sample before it where the rate is below ``max(1 %`` of the peak,
  ``4`` rate-noise sigmas``)``; the forced part ends at the first extremum of
  the angle after the peak rate (the first zero of the rate). A hand impulse is
  about as long as the rise to the first extremum, so the free decay starts
  ``START_GUARD_S`` after it (on the realistic test logs, 30-80 ms half-sine
  hits, 5 ms before to 32 ms after the pulse's end; a later start loses the
  heavily damped wobble).
* :func:`decay_window` chooses the free-decay window and says why:
  start as above; stop where the oscillatory part of every angle channel
  (high-passed at ``HIGHPASS_HZ``, so offset, drift and the capsize creep do
  not count) is last above ``STOP_SIGMAS`` noise sigmas, plus
  ``STOP_MARGIN_S``, capped at the record's end. After that point the record
  holds only drift, creep and quantised noise.
  :func:`free_decay_window` returns its ``(start_s, stop_s)``.
* :func:`window_indices` gives the slice of the samples in ``(start_s, stop_s)``;
  :func:`check_window` refuses NaN/inf inside an analysed window, naming the
  column and row; :func:`window_rows` instead lists the non-finite rows so that
  a fit can mask them (the Eq. 9 fit does, and says so in its notes).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping

import numpy as np

from ..io.logs import MIN_SAMPLES, LogFormatError, TrackLog
from .quantisation import detect_step

__all__ = [
    "ImpulseInfo", "DecayWindow", "detect_impulse", "decay_window", "free_decay_window", "check_window",
    "window_rows", "window_indices", "noise_sigma",
]

#: Savitzky-Golay window of the rate used to find the hit [s].
RATE_WINDOW_S = 0.011
#: The free decay starts this long after the first extremum [s] (no torque channel).
START_GUARD_S = 0.005
#: Oscillations slower than this do not hold the window open [Hz].
HIGHPASS_HZ = 0.4
#: The window ends STOP_MARGIN_S after the oscillation was last above STOP_SIGMAS noise sigmas.
STOP_SIGMAS = 5.0
STOP_MARGIN_S = 0.5
#: Smoothing lengths of the rate tried in turn, in units of RATE_WINDOW_S.
RATE_WINDOW_SCALES = (1, 4, 16)
#: On a smoothed rate, the hit's rate must stay above half its peak for less than this in all [s].
HIT_LOBE_MAX_S = 0.3
#: The hit must exceed this many rate-noise sigmas.
DETECT_SIGMAS = 8.0


@dataclass(frozen=True)
class ImpulseInfo:
    """Where the hit on the handlebar is.

    Attributes
    ----------
    time_s : the impulse: the torque peak (``method="torque_peak"``) or the
        onset of the response (``method="signal_onset"``) [s].
    index : sample index of ``time_s``.
    source_channel : channel the detection used.
    method : ``"torque_peak"`` or ``"signal_onset"``.
    end_time_s : where the forced part ends and the free decay begins [s]: the
        end of the torque pulse, or the first extremum of the response.
    end_index : sample index of ``end_time_s``.
    """

    time_s: float
    index: int
    source_channel: str
    method: str
    end_time_s: float
    end_index: int


@dataclass(frozen=True)
class DecayWindow:
    """The free-decay window of a log and how it was chosen.

    Attributes
    ----------
    start_s, stop_s : the window [s] (record time base), both samples included.
    start_index, stop_index : their sample indices.
    impulse : the detected hit.
    stop_reason : why the window ends where it does (a sentence).
    """

    start_s: float
    stop_s: float
    start_index: int
    stop_index: int
    impulse: ImpulseInfo
    stop_reason: str

    @property
    def bounds(self) -> tuple[float, float]:
        return self.start_s, self.stop_s

    def describe(self) -> str:
        src = ("the end of the torque pulse" if self.impulse.method == "torque_peak"
               else f"the first extremum of {self.impulse.source_channel} after the hit")
        return (f"free decay {self.start_s:.3f}-{self.stop_s:.3f} s: hit at {self.impulse.time_s:.3f} s "
                f"({self.impulse.method} on {self.impulse.source_channel}); start at {src}; {self.stop_reason}")


def _as_arrays(log_or_time, channels) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    if isinstance(log_or_time, TrackLog):
        return log_or_time.time_s, dict(log_or_time.channels)
    if channels is None:
        raise ValueError("channels (name -> array) is required when a time vector is passed instead of a TrackLog")
    t = np.asarray(log_or_time, dtype=float)
    chans = {k: np.asarray(v, dtype=float) for k, v in channels.items()}
    for k, v in chans.items():
        if v.shape != t.shape:
            raise ValueError(f"channel {k!r} has shape {v.shape}, time_s has {t.shape}")
    return t, chans


def noise_sigma(y: np.ndarray, step: float | None = None) -> float:
    """Robust white-noise level from second differences: MAD / 0.6745 / sqrt(6) [unit of y].

    On readings of an ADC (values on a uniform grid of ``step``, found by
    :func:`~ttw_core.fitting.quantisation.detect_step` when ``step`` is None; pass
    ``step=0`` to skip that) the second differences are whole multiples of the step,
    so their plain MAD is a whole number of steps: this estimate could only take the
    values 0, 0.61, 1.21, ... steps. With the realistic generator's 12-bit ADC and a
    noise of 0.25-0.8 steps it was 0.61 steps on nearly every log and 0 on some
    (tests/core/fitting/test_eq9_coverage.py): the window then ended where a true
    noise of 0.3-0.4 steps was taken for 0.61 (5-sigma stop rule) or ran to the
    record's end, and a channel with a zero level got a weight 1000 times too large
    (:func:`~ttw_core.fitting.eq9.fit_decay`). There the MAD is instead the median of
    grouped data: ``|d2 - median|`` counted per whole step, the median interpolated
    linearly inside the step that holds it (the first bin is ``[0, step/2)``, the
    others ``[k - 1/2, k + 1/2)`` steps). Simulated (slow decaying signal, Gaussian
    noise s, 3000 samples, 50 records), against the sd of the reading error
    ``q - mu``: s = 0.4, 0.6, 1.0, 2.0 steps gave 0.48, 0.69, 1.05, 2.02 steps
    against 0.49, 0.66, 1.04, 2.02 (the plain MAD: 0.61, 0.61, 1.21, 1.82); below
    about 0.3 steps the rounding error follows the signal, is no longer white, and
    both read low (0.23 against 0.35 at s = 0.2; the plain MAD 0).
    """
    y = np.asarray(y, dtype=float)
    d2 = np.diff(y, 2)
    d2 = d2[np.isfinite(d2)]
    if d2.size == 0:
        return 0.0
    if step is None:
        qz = detect_step(y)
        step = qz.step if qz is not None else 0.0
    if not step > 0.0:
        return float(np.median(np.abs(d2 - np.median(d2))) / 0.6745 / math.sqrt(6.0))
    k = np.round(d2 / step)
    dev = np.abs(k - np.round(np.median(k))).astype(np.int64)
    frac = np.bincount(dev) / dev.size
    cum = np.cumsum(frac)
    j = int(np.searchsorted(cum, 0.5))
    below = float(cum[j - 1]) if j else 0.0
    lo, width = (0.0, 0.5) if j == 0 else (j - 0.5, 1.0)
    mad = lo + width * (0.5 - below) / float(frac[j])
    return float(mad * step / 0.6745 / math.sqrt(6.0))


def _filled(y: np.ndarray) -> np.ndarray:
    """Non-finite samples replaced by linear interpolation (for detection only, never for fitting)."""
    y = np.asarray(y, dtype=float)
    good = np.isfinite(y)
    if good.all():
        return y
    if not good.any():
        return np.zeros_like(y)
    idx = np.arange(y.size)
    return np.interp(idx, idx[good], y[good])


def _response_channel(chans: Mapping[str, np.ndarray]) -> str:
    for name in ("steer_angle", "tilt_lever_angle", "roll_angle"):
        if name in chans:
            return name
    names = [k for k in chans if k != "steer_torque"]
    if not names:
        raise ValueError("no response channel (an angle) to detect the impulse from")
    return names[0]


def _rate(y: np.ndarray, dt: float, window_s: float = RATE_WINDOW_S) -> tuple[np.ndarray, float]:
    """Savitzky-Golay rate [unit/s] and the sd it has for the record's noise alone.

    The noise of y is the larger of the second-difference estimate and the
    quantisation floor ``q / sqrt(12)`` (q the smallest common step of the record,
    which a flat quantised pre-trigger otherwise hides).
    """
    from scipy.signal import savgol_coeffs, savgol_filter

    w = max(5, int(round(window_s / dt)) | 1)
    steps = np.abs(np.diff(y))
    steps = steps[steps > 1e-12 * max(float(np.max(np.abs(y))), 1e-300)]
    q = float(np.percentile(steps, 5)) if steps.size else 0.0
    sig_y = max(noise_sigma(y), q / math.sqrt(12.0))
    if w >= y.size:
        return np.gradient(y, dt), sig_y * math.sqrt(2.0) / dt
    h = savgol_coeffs(w, 2, deriv=1, delta=dt)
    r = savgol_filter(y, w, 2, deriv=1, delta=dt)
    # The first and last half-windows are one-sided polynomial extrapolations, several times noisier than
    # the interior (on a quantised quiet start they exceeded half a small hit's rate): no hit is sought there.
    r[:w // 2] = 0.0
    r[r.size - w // 2:] = 0.0
    return r, sig_y * float(np.sqrt(np.sum(h ** 2)))


def _burst_s(r: np.ndarray, rmax: float, dt: float) -> float:
    """Total time [s] the rate spends above half of ``rmax`` (seconds for a drift, a few lobes for a hit)."""
    return float(np.count_nonzero(np.abs(r) > 0.5 * rmax)) * dt


def detect_impulse(log_or_time: TrackLog | np.ndarray, channels: Mapping[str, np.ndarray] | None = None
                   ) -> ImpulseInfo:
    """Find the hit on the handlebar (see the module docstring for the rule).

    Parameters
    ----------
    log_or_time : a TrackLog, or the (n,) time vector [s] with ``channels``.
    channels : name -> (n,) signals [rad, N m], when a time vector is passed.

    Returns
    -------
    ImpulseInfo

    Raises
    ------
    ValueError
        when the record holds no excursion above the noise.
    """
    t, chans = _as_arrays(log_or_time, channels)
    n = t.size
    if "steer_torque" in chans:
        tau = _filled(chans["steer_torque"])
        e = np.abs(tau - np.median(tau))
        pk = int(np.argmax(e))
        thr = max(0.05 * e[pk], 5.0 * noise_sigma(tau))
        if e[pk] <= thr:
            raise ValueError("steer_torque shows no impulse above its noise")
        after = np.flatnonzero(e[pk:] < thr)
        end = pk + int(after[0]) if after.size else n - 1
        return ImpulseInfo(float(t[pk]), pk, "steer_torque", "torque_peak", float(t[end]), end)
    name = _response_channel(chans)
    y = _filled(chans[name])
    dt = float(np.median(np.diff(t)))
    # A small, slow hit (low speed, heavy damping) can hide in the 11 ms rate's noise: the rate is then
    # smoothed over 4 and 16 times longer (its noise falls as the window^-1.5) before giving up.
    # On a smoothed rate a drift or the capsize creep would stand out too, so there the response must also
    # be brief: above half its peak rate for less than HIT_LOBE_MAX_S in all.
    for scale in RATE_WINDOW_SCALES:
        r, r_sig = _rate(y, dt, RATE_WINDOW_S * scale)
        rmax = float(np.max(np.abs(r)))
        if rmax > DETECT_SIGMAS * max(r_sig, 1e-300) and (scale == 1 or _burst_s(r, rmax, dt) < HIT_LOBE_MAX_S):
            break
    else:
        r, r_sig = _rate(y, dt)
        raise ValueError(f"{name} shows no response above its noise (peak rate {float(np.max(np.abs(r))):.3g}, "
                         f"rate noise {r_sig:.3g} per s, nor a brief burst on a smoother rate); "
                         "pass window=(start_s, stop_s)")
    # The hit is the first rate lobe above half the largest rate (the rebound after it can be larger).
    first = int(np.flatnonzero(np.abs(r) > 0.5 * rmax)[0]) if rmax > 0 else 0
    sgn0 = math.copysign(1.0, r[first])
    lobe_end = first + (int(np.flatnonzero(sgn0 * r[first:] <= 0.0)[0]) if np.any(sgn0 * r[first:] <= 0.0)
                        else r.size - first)
    pk = first + int(np.argmax(np.abs(r[first:lobe_end])))
    if not rmax > DETECT_SIGMAS * max(r_sig, 1e-300):
        raise ValueError(f"{name} shows no response above its noise (peak rate {rmax:.3g}, rate noise "
                         f"{r_sig:.3g} per s); pass window=(start_s, stop_s)")
    thr = max(0.01 * rmax, 4.0 * r_sig)
    below = np.flatnonzero(np.abs(r[:pk]) < thr)
    onset = int(below[-1]) + 1 if below.size else 0
    sgn = math.copysign(1.0, r[pk])
    turn = np.flatnonzero(sgn * r[pk:] <= 0.0)
    end = min(n - 1, pk + (int(turn[0]) if turn.size else n - 1) + int(round(START_GUARD_S / dt)))
    return ImpulseInfo(float(t[onset]), onset, name, "signal_onset", float(t[end]), end)


def decay_window(log_or_time: TrackLog | np.ndarray, channels: Mapping[str, np.ndarray] | None = None, *,
                 impulse: ImpulseInfo | None = None, min_samples: int = MIN_SAMPLES) -> DecayWindow:
    """The free decay after the impulse, with the reason for its end (module docstring).

    Raises
    ------
    ValueError
        when fewer than ``min_samples`` samples follow the impulse.
    """
    from scipy.signal import butter, sosfiltfilt

    t, chans = _as_arrays(log_or_time, channels)
    n = t.size
    imp = impulse if impulse is not None else detect_impulse(t, chans)
    i0 = imp.end_index
    dt = float(np.median(np.diff(t)))
    if n - i0 < min_samples:
        raise ValueError(f"only {n - i0} samples follow the impulse ({imp.method} at t = {imp.time_s:.6g} s); "
                         f"at least {min_samples} are needed: the record must hold the free decay")
    last = i0
    sos = butter(2, HIGHPASS_HZ, btype="highpass", fs=1.0 / dt, output="sos")
    for name, y in chans.items():
        if name == "steer_torque":
            continue
        seg = _filled(y)[i0:]
        if seg.size < 30:
            continue
        tau = np.arange(seg.size) * dt
        sig = noise_sigma(seg)               # on the readings (an ADC's grid is found there)
        seg = seg - np.polyval(np.polyfit(tau, seg, 1), tau)
        hp = sosfiltfilt(sos, seg)
        above = np.flatnonzero(np.abs(hp) > STOP_SIGMAS * sig)
        if above.size:
            last = max(last, i0 + int(above[-1]))
    i1 = min(n - 1, last + int(round(STOP_MARGIN_S / dt)))
    if i1 == n - 1:
        reason = "stop at the end of the record (the oscillation lasts until then)"
    else:
        reason = (f"stop {STOP_MARGIN_S:g} s after the oscillation was last above {STOP_SIGMAS:g} noise sigmas "
                  f"(only drift and noise follow)")
    if i1 - i0 + 1 < min_samples:
        i1 = min(n - 1, i0 + min_samples - 1)
        reason = f"stop extended to {min_samples} samples"
    return DecayWindow(float(t[i0]), float(t[i1]), i0, i1, imp, reason)


def free_decay_window(log_or_time: TrackLog | np.ndarray, channels: Mapping[str, np.ndarray] | None = None, *,
                      impulse: ImpulseInfo | None = None, min_samples: int = MIN_SAMPLES) -> tuple[float, float]:
    """``(start_s, stop_s)`` [s] of :func:`decay_window`."""
    return decay_window(log_or_time, channels, impulse=impulse, min_samples=min_samples).bounds


def window_rows(time_s: np.ndarray, channels: Mapping[str, np.ndarray], window: tuple[float, float] | None,
                *, min_samples: int = MIN_SAMPLES) -> tuple[int, int, np.ndarray]:
    """Slice bounds of the analysed window and the (sorted) rows in it where any channel is not finite.

    Raises :class:`LogFormatError` (field ``"window"``) when the window holds
    fewer than ``min_samples`` finite rows.
    """
    t = np.asarray(time_s, dtype=float)
    i0, i1 = (0, t.size) if window is None else window_indices(t, window)
    bad = np.zeros(i1 - i0, dtype=bool)
    for y in channels.values():
        bad |= ~np.isfinite(np.asarray(y, dtype=float)[i0:i1])
    good = int((~bad).sum())
    if good < min_samples:
        raise LogFormatError(f"the window holds {good} finite samples; at least {min_samples} are needed",
                             field="window")
    return i0, i1, i0 + np.flatnonzero(bad)


def check_window(time_s: np.ndarray, channels: Mapping[str, np.ndarray], window: tuple[float, float] | None,
                 *, min_samples: int = MIN_SAMPLES) -> tuple[int, int]:
    """Slice bounds of the analysed window, refusing NaN/inf or too few samples in it.

    Raises :class:`LogFormatError` (field ``"window"``) naming the column and
    the first bad sample.
    """
    t = np.asarray(time_s, dtype=float)
    i0, i1 = (0, t.size) if window is None else window_indices(t, window)
    if i1 - i0 < min_samples:
        raise LogFormatError(f"the window holds {i1 - i0} samples; at least {min_samples} are needed",
                             field="window")
    for name, y in channels.items():
        seg = np.asarray(y, dtype=float)[i0:i1]
        bad = np.flatnonzero(~np.isfinite(seg))
        if bad.size:
            i = i0 + int(bad[0])
            raise LogFormatError(f"{name} is {float(seg[bad[0]])!r} at sample {i} (t = {t[i]:.6g} s), inside the "
                                 f"analysed window; {bad.size} non-finite samples in the window",
                                 field="window", row=i, column=name)
    return i0, i1


def window_indices(time_s: np.ndarray, window: tuple[float, float]) -> tuple[int, int]:
    """Slice bounds ``[i0, i1)`` of the samples with ``start <= t <= stop``."""
    start, stop = (float(w) for w in window)
    if not (math.isfinite(start) and math.isfinite(stop)) or stop <= start:
        raise LogFormatError(f"window must be (start_s, stop_s) with start < stop, got {window!r}", field="window")
    t = np.asarray(time_s)
    dt = float(np.median(np.diff(t))) if t.size > 1 else 0.0
    eps = 1e-6 * dt
    i0 = int(np.searchsorted(t, start - eps, side="left"))
    i1 = int(np.searchsorted(t, stop + eps, side="right"))
    if i0 >= t.size or i1 <= 0:
        raise LogFormatError(f"window {window!r} lies outside the record [{t[0]:.6g}, {t[-1]:.6g}] s",
                             field="window")
    return i0, i1
