"""Steering-torque inputs of the track test and the sample grid they are read on.

The track test of Amati et al. (2011, Sect. 4, Figs 10-12): straight running at
constant speed, the rider lets go of the handlebar and hits it; steer angle and
tilting-lever angle are recorded at 1 kHz. The hit is modelled as a torque pulse
about the steering axis (half-sine or rectangular) or as any sampled series.

Time axis (every result of :func:`ttw_core.simulation.simulate`): ``t = 0`` is
the trigger; the record runs from ``-pre_trigger_s`` to ``duration_s``, so the
pulse start times ``start_s`` are on the same axis (``start_s = 0``: the hit
starts at the trigger).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

#: Largest record :func:`time_grid` builds (samples).
MAX_SAMPLES = 10_000_000

#: Pulse edges are snapped to sample instants within this tolerance [s], so a
#: pulse from 0 to 0.05 s covers exactly the samples 0 ... 49 at 1 kHz.
EDGE_TOLERANCE_S = 1e-9


@runtime_checkable
class TorqueInput(Protocol):
    """Anything with ``torque(t_s) -> steering torque [N m]`` of the shape of ``t_s``."""

    def torque(self, t_s: Any) -> np.ndarray: ...


def _finite(cls: str, field: str, value: Any) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{cls}.{field}: expected a number, got {value!r}") from None
    if not math.isfinite(x):
        raise ValueError(f"{cls}.{field} must be finite, got {x}")
    return x


def _pulse_fields(self, cls: str) -> None:
    object.__setattr__(self, "peak_Nm", _finite(cls, "peak_Nm", self.peak_Nm))
    object.__setattr__(self, "duration_s", _finite(cls, "duration_s", self.duration_s))
    object.__setattr__(self, "start_s", _finite(cls, "start_s", self.start_s))
    if self.duration_s <= 0:
        raise ValueError(f"{cls}.duration_s must be > 0, got {self.duration_s}")


@dataclass(frozen=True)
class HalfSinePulse:
    """Half-sine torque pulse ``T(t) = peak sin(pi (t - start) / duration)`` on
    ``start <= t <= start + duration``, zero elsewhere.

    Parameters
    ----------
    peak_Nm : peak steering torque [N m] (sign: positive steers left).
    duration_s : pulse length [s], > 0.
    start_s : start time on the simulation's time axis [s] (0 = trigger).

    Examples
    --------
    >>> HalfSinePulse(20.0, 0.05).torque([0.0, 0.025, 0.05, 0.06]).round(12).tolist()
    [0.0, 20.0, 0.0, 0.0]
    """

    peak_Nm: float
    duration_s: float
    start_s: float = 0.0

    def __post_init__(self) -> None:
        _pulse_fields(self, "HalfSinePulse")

    @property
    def end_s(self) -> float:
        return self.start_s + self.duration_s

    def torque(self, t_s: Any) -> np.ndarray:
        """Torque [N m] at times ``t_s`` [s] (any shape)."""
        tau = np.asarray(t_s, dtype=float) - self.start_s
        # open interval: exactly zero at both ends (sin(pi) would leave 1e-16 * peak)
        inside = (tau > EDGE_TOLERANCE_S) & (tau < self.duration_s - EDGE_TOLERANCE_S)
        return np.where(inside, self.peak_Nm * np.sin(np.pi * np.clip(tau / self.duration_s, 0.0, 1.0)), 0.0)


@dataclass(frozen=True)
class RectangularPulse:
    """Rectangular torque pulse: ``peak`` on ``start <= t < start + duration``, zero elsewhere.

    The interval is half-open, so a pulse whose edges are sample instants covers
    exactly ``round(duration * sample_rate)`` samples and the zero-order hold
    reproduces it exactly.

    Parameters
    ----------
    peak_Nm : torque during the pulse [N m].
    duration_s : pulse length [s], > 0.
    start_s : start time on the simulation's time axis [s].

    Examples
    --------
    >>> RectangularPulse(5.0, 0.002).torque([-0.001, 0.0, 0.001, 0.002]).tolist()
    [0.0, 5.0, 5.0, 0.0]
    """

    peak_Nm: float
    duration_s: float
    start_s: float = 0.0

    def __post_init__(self) -> None:
        _pulse_fields(self, "RectangularPulse")

    @property
    def end_s(self) -> float:
        return self.start_s + self.duration_s

    def torque(self, t_s: Any) -> np.ndarray:
        """Torque [N m] at times ``t_s`` [s] (any shape)."""
        t = np.asarray(t_s, dtype=float)
        inside = (t >= self.start_s - EDGE_TOLERANCE_S) & (t < self.end_s - EDGE_TOLERANCE_S)
        return np.where(inside, self.peak_Nm, 0.0)


@dataclass(frozen=True, eq=False)
class SampledTorque:
    """An arbitrary torque series, linearly interpolated between its samples and
    zero outside ``[time_s[0], time_s[-1]]``.

    Parameters
    ----------
    time_s : (k,) strictly increasing sample times on the simulation's time axis [s], k >= 2.
    torque_Nm : (k,) torque at those times [N m].

    The arrays are copied and made read-only. A series sampled on the simulation
    grid itself may also be passed to ``simulate`` as a plain array.

    Examples
    --------
    >>> SampledTorque([0.0, 0.1], [0.0, 2.0]).torque([0.05, 0.2]).tolist()
    [1.0, 0.0]
    """

    time_s: np.ndarray
    torque_Nm: np.ndarray

    def __post_init__(self) -> None:
        t = _series("time_s", self.time_s)
        u = _series("torque_Nm", self.torque_Nm)
        if t.size < 2:
            raise ValueError(f"SampledTorque.time_s: need at least 2 samples, got {t.size}")
        if u.size != t.size:
            raise ValueError(f"SampledTorque.torque_Nm: expected {t.size} values (one per time_s sample), got {u.size}")
        steps = np.diff(t)
        if np.any(steps <= 0):
            i = int(np.flatnonzero(steps <= 0)[0])
            raise ValueError(f"SampledTorque.time_s must be strictly increasing: time_s[{i + 1}] = {t[i + 1]:.9g} "
                             f"<= time_s[{i}] = {t[i]:.9g}")
        t.flags.writeable = False
        u.flags.writeable = False
        object.__setattr__(self, "time_s", t)
        object.__setattr__(self, "torque_Nm", u)

    def torque(self, t_s: Any) -> np.ndarray:
        """Torque [N m] at times ``t_s`` [s] (any shape)."""
        return np.interp(np.asarray(t_s, dtype=float), self.time_s, self.torque_Nm, left=0.0, right=0.0)


def _series(name: str, values: Any) -> np.ndarray:
    try:
        a = np.array(values, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"SampledTorque.{name}: expected a 1-D sequence of numbers") from None
    if a.ndim != 1:
        raise ValueError(f"SampledTorque.{name}: expected a 1-D sequence, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        i = int(np.flatnonzero(~np.isfinite(a))[0])
        raise ValueError(f"SampledTorque.{name}[{i}] is not finite ({a[i]})")
    return a


# -- the sample grid -------------------------------------------------------------------

def _positive(name: str, value: Any, *, allow_zero: bool = False) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a number, got {value!r}") from None
    if not math.isfinite(x):
        raise ValueError(f"{name} must be finite, got {x}")
    if x < 0 or (x == 0 and not allow_zero):
        raise ValueError(f"{name} must be {'>= 0' if allow_zero else '> 0'}, got {x}")
    return x


def time_grid(duration_s: Any, sample_rate_hz: Any, pre_trigger_s: Any = 0.0) -> np.ndarray:
    """Sample instants ``t_k = k / sample_rate_hz``, ``k = -n_pre ... n_post`` [s].

    ``n_pre = round(pre_trigger_s * sample_rate_hz)`` (the pre-trigger is a
    whole number of samples, so ``t = 0`` is always a sample) and
    ``n_post = floor(duration_s * sample_rate_hz)`` (the last sample is at or
    just before ``duration_s``). 10 s at 1 kHz gives 10 001 samples.

    Raises
    ------
    ValueError naming ``duration_s``, ``sample_rate_hz`` or ``pre_trigger_s``
    (non-finite, non-positive, shorter than one sample, more than
    :data:`MAX_SAMPLES` samples).
    """
    duration = _positive("duration_s", duration_s)
    rate = _positive("sample_rate_hz", sample_rate_hz)
    pre = _positive("pre_trigger_s", pre_trigger_s, allow_zero=True)
    n_post_f = math.floor(duration * rate * (1.0 + 1e-12) + 1e-9)
    n_pre_f = round(pre * rate)
    total = n_pre_f + n_post_f + 1
    if total > MAX_SAMPLES:
        raise ValueError(f"duration_s/sample_rate_hz: ({pre:g} s pre-trigger + {duration:g} s) at {rate:g} Hz is "
                         f"{total:.4g} samples, more than the limit of {MAX_SAMPLES:,}")
    if n_post_f < 1:
        raise ValueError(f"duration_s = {duration:g} s is shorter than one sample period (1/sample_rate_hz = {1.0 / rate:g} s)")
    return np.arange(-int(n_pre_f), int(n_post_f) + 1, dtype=float) / rate


def sample_torque(torque: Any, time_s: np.ndarray) -> np.ndarray:
    """Torque samples [N m] on the grid ``time_s``: (N,), finite.

    ``torque`` is a :class:`TorqueInput` (anything with ``.torque(t)``), ``None``
    (no torque: free response from the initial state) or a sequence of N samples
    on the grid itself.

    Raises
    ------
    ValueError naming ``torque``.
    """
    n = time_s.size
    if torque is None:
        return np.zeros(n)
    if isinstance(torque, TorqueInput):
        u = np.asarray(torque.torque(time_s), dtype=float)
        if u.shape != time_s.shape:
            raise ValueError(f"torque: {type(torque).__name__}.torque(t) returned shape {u.shape} for {n} sample times")
        what = f"{type(torque).__name__}.torque(t)"
    elif isinstance(torque, (str, bytes, dict)) or np.ndim(torque) != 1:
        raise ValueError("torque: expected HalfSinePulse, RectangularPulse, SampledTorque, None or a 1-D series of "
                         f"{n} samples on the simulation grid, got {type(torque).__name__}")
    else:
        try:
            u = np.array(torque, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"torque: a torque series must hold numbers, got {type(torque).__name__}") from None
        if u.size != n:
            raise ValueError(f"torque: series has {u.size} samples, the simulation grid has {n} "
                             f"(pre-trigger + duration at sample_rate_hz, both ends included)")
        what = "torque series"
    if not np.all(np.isfinite(u)):
        i = int(np.flatnonzero(~np.isfinite(u))[0])
        raise ValueError(f"torque: {what} is not finite at sample {i} (t = {time_s[i]:.6g} s): {u[i]}")
    return u
