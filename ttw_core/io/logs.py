"""The track-test log: :class:`TrackLog`, its validation, :class:`LogFormatError`.

The track tests of Amati et al. (2011), Sect. 4: the rider releases the
handlebar at constant speed and hits it; steer angle delta and tilt-lever angle
phi_l are sampled at 1 kHz (12 bit). A log is a quiet pre-trigger, the hit, the
free decay that Eq. 9 describes (Fig. 15), drift and noise. The tests did not
measure the steer torque; a log may carry it when a rig does.

Everything is in SI, converted once on read: angles [rad], torque [N m],
speed [m/s], castor trail [m]. Readers and writer: :mod:`.csvlog` (CSV),
:mod:`.matlog` (MATLAB ``.mat``), :mod:`.formats` (:func:`~.formats.read_log`,
choosing between them); what the files hold: :mod:`.source`. The hit and the
free decay: :mod:`ttw_core.fitting.window`.

Validation (:class:`LogFormatError`, a ``ValueError`` naming the field, the
sample row and the column): non-finite, non-increasing or non-uniform time (each
step within ``TIME_STEP_TOLERANCE`` = 1 % of the median step); fewer than
``MIN_SAMPLES`` = 200 samples; unknown channels or units; missing or non-finite
speed. NaN/inf in a signal is allowed; inside the analysed window the fit masks
it and says so (:func:`ttw_core.fitting.window.window_rows`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..units import KMH_PER_MPS

__all__ = [
    "ANGLE_SIGNALS", "SIGNALS", "TIME_COLUMN", "MIN_SAMPLES", "TIME_STEP_TOLERANCE", "LogFormatError", "TrackLog",
    "check_time", "log_from_file_units", "row_text",
]

#: Signal names -> (SI unit, accepted file suffixes with their factor to SI).
SIGNALS: dict[str, tuple[str, dict[str, float]]] = {
    "steer_angle": ("rad", {"rad": 1.0, "deg": math.pi / 180.0}),
    "tilt_lever_angle": ("rad", {"rad": 1.0, "deg": math.pi / 180.0}),
    "roll_angle": ("rad", {"rad": 1.0, "deg": math.pi / 180.0}),
    "steer_torque": ("N m", {"Nm": 1.0}),
}
ANGLE_SIGNALS = ("steer_angle", "tilt_lever_angle", "roll_angle")
TIME_COLUMN = "time_s"
MIN_SAMPLES = 200
TIME_STEP_TOLERANCE = 0.01


class LogFormatError(ValueError):
    """A log that cannot be used, with where the problem is.

    Attributes
    ----------
    field : what is wrong: ``"file"``, ``"time_s"``, ``"units"``, ``"column"``,
        ``"value"``, ``"speed_kmh"``, ``"castor_trail_mm"``, ``"window"``, ...
    row : 0-based sample index (data row) of the problem, or None.
    column : the column (CSV header name, .mat variable or channel), or None.
    line : 1-based line of a CSV file (header and comments counted), or None.
    """

    def __init__(self, message: str, *, field: str | None = None, row: int | None = None,
                 column: str | None = None, line: int | None = None):
        super().__init__(message)
        self.field = field
        self.row = row
        self.column = column
        self.line = line

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly description for an HTTP error body."""
        return {"message": str(self), "field": self.field, "row": self.row,
                "column": self.column, "line": self.line}

def row_text(row: int | None, lines: np.ndarray | None) -> str:
    """Where a sample is, for messages: ``"sample 12 (line 15)"``; "" for no row."""
    if row is None:
        return ""
    if lines is not None:
        return f"sample {row} (line {int(lines[row])})"
    return f"sample {row}"

def check_time(time_s: np.ndarray, *, lines: np.ndarray | None = None,
               min_samples: int = MIN_SAMPLES, tolerance: float = TIME_STEP_TOLERANCE) -> float:
    """Validate a time vector; return the sample interval [s] (mean step, ``(t[-1] - t[0]) / (n - 1)``).

    Raises :class:`LogFormatError` (field ``"time_s"``) for fewer than
    ``min_samples`` samples, non-finite values, a step <= 0 (non-monotonic) or a
    step differing from the median step by more than ``tolerance`` (relative).

    Parameters
    ----------
    time_s : (n,) sample times [s].
    lines : (n,) file line of each sample, only to word the messages.
    """
    t = np.asarray(time_s, dtype=float)
    if t.ndim != 1:
        raise LogFormatError(f"time_s must be one-dimensional, got shape {t.shape}", field="time_s",
                             column=TIME_COLUMN)
    n = t.size
    if n < min_samples:
        raise LogFormatError(f"only {n} samples; at least {min_samples} are needed", field="time_s",
                             column=TIME_COLUMN)
    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        i = int(bad[0])
        raise LogFormatError(f"time_s is not finite at {row_text(i, lines)}", field="time_s", row=i,
                             column=TIME_COLUMN, line=None if lines is None else int(lines[i]))
    d = np.diff(t)
    bad = np.flatnonzero(d <= 0)
    if bad.size:
        i = int(bad[0]) + 1
        raise LogFormatError(
            f"time_s is not increasing at {row_text(i, lines)}: {float(t[i])!r} s after {float(t[i - 1])!r} s",
            field="time_s", row=i, column=TIME_COLUMN, line=None if lines is None else int(lines[i]))
    dt = float(np.median(d))
    bad = np.flatnonzero(np.abs(d - dt) > tolerance * dt)
    if bad.size:
        i = int(bad[0]) + 1
        raise LogFormatError(
            f"time_s is not uniformly sampled at {row_text(i, lines)}: step {d[i - 1]:.6g} s differs from the "
            f"nominal {dt:.6g} s by more than {tolerance:.0%} (resample the log to a uniform rate)",
            field="time_s", row=i, column=TIME_COLUMN, line=None if lines is None else int(lines[i]))
    return float((t[-1] - t[0]) / (n - 1))

def _check_speed(speed_kmh: Any) -> float:
    try:
        v = float(speed_kmh)
    except (TypeError, ValueError):
        raise LogFormatError(f"speed_kmh must be a number, got {speed_kmh!r}", field="speed_kmh") from None
    if not math.isfinite(v) or v <= 0.0:
        raise LogFormatError(f"speed_kmh must be finite and > 0, got {speed_kmh!r}", field="speed_kmh")
    return v


def _check_trail(castor_trail_mm: Any) -> float | None:
    if castor_trail_mm is None:
        return None
    try:
        v = float(castor_trail_mm)
    except (TypeError, ValueError):
        raise LogFormatError(f"castor_trail_mm must be a number, got {castor_trail_mm!r}",
                             field="castor_trail_mm") from None
    if not math.isfinite(v):
        raise LogFormatError(f"castor_trail_mm must be finite, got {castor_trail_mm!r}", field="castor_trail_mm")
    return v

@dataclass(frozen=True, eq=False)
class TrackLog:
    """One track-test record in SI units.

    Attributes
    ----------
    time_s : (n,) uniformly spaced sample times [s].
    channels : name -> (n,) signal in SI (angles [rad], ``steer_torque`` [N m]);
        names from ``SIGNALS``. NaN marks a missing sample.
    speed_mps : vehicle speed [m/s].
    castor_trail_m : castor trail e1 [m] (Table 1: 15, 29 or 46 mm), or None.
    notes : free text.
    name : source name (file name, or what the caller passed).
    source_units : name -> unit suffix in the file (``"deg"``, ``"rad"``, ``"Nm"``).
    units : name -> SI unit (derived).
    sample_rate_hz : 1 / median step [Hz] (derived).

    Constructing one validates it like a file: the same time checks, known
    channel names, equal lengths, finite positive speed.
    """

    time_s: np.ndarray
    channels: dict[str, np.ndarray]
    speed_mps: float
    castor_trail_m: float | None = None
    notes: str = ""
    name: str = ""
    source_units: dict[str, str] | None = None
    units: dict[str, str] = field(init=False)
    sample_rate_hz: float = field(init=False)

    def __post_init__(self):
        t = np.array(self.time_s, dtype=float)
        dt = check_time(t)
        if not self.channels:
            raise LogFormatError("a log needs at least one signal channel", field="column")
        chans = {}
        for name, values in self.channels.items():
            if name not in SIGNALS:
                raise LogFormatError(f"unknown channel {name!r}; known: {sorted(SIGNALS)}", field="column",
                                     column=name)
            v = np.array(values, dtype=float)
            if v.shape != t.shape:
                raise LogFormatError(f"channel {name!r} has shape {v.shape}, time_s has {t.shape}",
                                     field="column", column=name)
            v.setflags(write=False)
            chans[name] = v
        t.setflags(write=False)
        speed = float(self.speed_mps)
        if not math.isfinite(speed) or speed <= 0:
            raise LogFormatError(f"speed_mps must be finite and > 0, got {self.speed_mps!r}", field="speed_kmh")
        trail = None if self.castor_trail_m is None else float(self.castor_trail_m)
        if trail is not None and not math.isfinite(trail):
            raise LogFormatError(f"castor_trail_m must be finite, got {self.castor_trail_m!r}",
                                 field="castor_trail_mm")
        src = dict(self.source_units or {})
        for name in chans:
            src.setdefault(name, "rad" if SIGNALS[name][0] == "rad" else "Nm")
            if src[name] not in SIGNALS[name][1]:
                raise LogFormatError(f"unknown unit {src[name]!r} for {name!r}", field="units", column=name)
        object.__setattr__(self, "time_s", t)
        object.__setattr__(self, "channels", chans)
        object.__setattr__(self, "speed_mps", speed)
        object.__setattr__(self, "castor_trail_m", trail)
        object.__setattr__(self, "notes", str(self.notes))
        object.__setattr__(self, "name", str(self.name))
        object.__setattr__(self, "source_units", {k: src[k] for k in chans})
        object.__setattr__(self, "units", {k: SIGNALS[k][0] for k in chans})
        object.__setattr__(self, "sample_rate_hz", 1.0 / dt)

    @property
    def speed_kmh(self) -> float:
        """Speed [km/h] to 9 decimals: the m/s round trip's float noise left out (30 / 3.6 * 3.6 =
        30.000000000000004 is 30.0), so that headers, metadata and stored rows show the speed as given."""
        return round(self.speed_mps * KMH_PER_MPS, 9)

    @property
    def castor_trail_mm(self) -> float | None:
        """Castor trail [mm] to 9 decimals (as :attr:`speed_kmh`)."""
        return None if self.castor_trail_m is None else round(self.castor_trail_m * 1000.0, 9)

    @property
    def n_samples(self) -> int:
        return int(self.time_s.size)

    @property
    def dt_s(self) -> float:
        return 1.0 / self.sample_rate_hz

    @property
    def metadata(self) -> dict[str, Any]:
        """speed (both units), castor trail (both units), notes, name."""
        return {"speed_mps": self.speed_mps, "speed_kmh": self.speed_kmh,
                "castor_trail_m": self.castor_trail_m, "castor_trail_mm": self.castor_trail_mm,
                "notes": self.notes, "name": self.name}

    def window(self, start_s: float, stop_s: float) -> "TrackLog":
        """The samples with ``start_s <= t <= stop_s`` as a new log (same metadata)."""
        if not (math.isfinite(start_s) and math.isfinite(stop_s)) or stop_s <= start_s:
            raise LogFormatError(f"window must be (start_s, stop_s) with start < stop, got {(start_s, stop_s)!r}",
                                 field="window")
        eps = 1e-6 * self.dt_s                 # sample times written in decimal round-trip
        sel = np.flatnonzero((self.time_s >= start_s - eps) & (self.time_s <= stop_s + eps))
        if sel.size == 0:
            raise LogFormatError(f"window {(start_s, stop_s)!r} holds no sample of the record", field="window")
        i0, i1 = int(sel[0]), int(sel[-1]) + 1
        return TrackLog(self.time_s[i0:i1], {k: v[i0:i1] for k, v in self.channels.items()},
                        self.speed_mps, self.castor_trail_m, self.notes, self.name, self.source_units)


def log_from_file_units(t: np.ndarray, raw: dict[str, np.ndarray], suffixes: dict[str, str], *, speed_kmh,
                        castor_trail_mm, notes: str, name: str) -> TrackLog:
    """A TrackLog from a file's arrays in the file's units (``suffixes``: signal -> unit suffix), converted to SI;
    ``speed_kmh`` [km/h] required and ``castor_trail_mm`` [mm] optional, as read from the file or given."""
    if speed_kmh is None:
        raise LogFormatError("speed_kmh is required: pass speed_kmh=... (or write '# speed_kmh: 77' in a CSV, "
                             "or a speed_kmh variable in a .mat file)", field="speed_kmh")
    v = _check_speed(speed_kmh)
    trail = _check_trail(castor_trail_mm)
    chans = {b: raw[b] * SIGNALS[b][1][suffixes[b]] for b in raw}
    return TrackLog(t, chans, v / KMH_PER_MPS, None if trail is None else trail / 1000.0, notes, name, suffixes)
