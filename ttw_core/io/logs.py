"""Track-test logs: read, validate, write (the hit and the free decay: :mod:`ttw_core.fitting.window`).

The track tests of Amati et al. (2011), Sect. 4: the rider releases the
handlebar at constant speed and hits it; steer angle delta and tilt-lever angle
phi_l are sampled at 1 kHz (12 bit). A log is a quiet pre-trigger, the hit, the
free decay that Eq. 9 describes (Fig. 15), drift and noise. The tests did not
measure the steer torque; a log may carry it when a rig does.

File formats
------------
CSV (UTF-8, optional BOM; comma or semicolon separated; a semicolon file may use
decimal commas). Lines starting with ``#`` are comments anywhere in the file;
``# key: value`` comments with key ``speed_kmh``, ``castor_trail_mm``, ``name``
or ``notes`` supply metadata the caller did not pass. The first other line is
the header: ``time_s`` and one or more of ``steer_angle``, ``tilt_lever_angle``,
``roll_angle`` (suffix ``_rad`` or ``_deg``) and ``steer_torque`` (suffix
``_Nm``), e.g. ``steer_angle_deg``. Empty cells read as NaN.

MATLAB ``.mat`` (v4 to v7, via :func:`scipy.io.loadmat`; v7.3/HDF5 is refused with
a message) holding vectors with the same names, and optionally the scalars
``speed_kmh``, ``castor_trail_mm`` and the string ``notes``.

Everything is converted to SI once, on read: angles [rad], torque [N m],
speed [m/s], castor trail [m].

Validation (:class:`LogFormatError`, a ``ValueError`` naming the field, the
sample row and the column): no ``time_s`` column; non-finite, non-increasing or
non-uniform time (each step within ``TIME_STEP_TOLERANCE`` = 1 % of the median
step); fewer than ``MIN_SAMPLES`` = 200 samples; a missing or unknown unit
suffix; an unknown column (unless ``extra_columns="ignore"``); a file over
``max_bytes`` (50 MiB by default); missing or non-finite ``speed_kmh``. NaN/inf in
a signal is allowed in the file; inside the analysed window the fit masks it and
says so (:func:`ttw_core.fitting.window.window_rows`).
"""

from __future__ import annotations

import io
import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO, Literal, Union

import numpy as np

from ..units import KMH_PER_MPS

__all__ = [
    "ANGLE_SIGNALS", "SIGNALS", "MIN_SAMPLES", "TIME_STEP_TOLERANCE", "DEFAULT_MAX_BYTES",
    "LogFormatError", "TrackLog",
    "read_csv", "read_mat", "read_log", "write_csv", "check_time", "window_indices",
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
METADATA_KEYS = ("speed_kmh", "castor_trail_mm", "name", "notes")
MIN_SAMPLES = 200
TIME_STEP_TOLERANCE = 0.01
DEFAULT_MAX_BYTES = 50 * 2 ** 20
#: Most columns a CSV header may have, and most samples a log may have (readers' defaults).
DEFAULT_MAX_COLUMNS = 64
DEFAULT_MAX_SAMPLES = 5_000_000
#: Most bytes a .mat file may inflate to, as a multiple of ``max_bytes`` (read_mat's default).
DEFAULT_INFLATE_FACTOR = 4
#: Rows converted to floats at a time by :func:`read_csv`.
CSV_CHUNK_ROWS = 16_384

PathOrBytes = Union[str, os.PathLike, bytes, bytearray, memoryview, BinaryIO]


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


def _where(row: int | None, lines: np.ndarray | None) -> str:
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
        raise LogFormatError(f"time_s is not finite at {_where(i, lines)}", field="time_s", row=i,
                             column=TIME_COLUMN, line=None if lines is None else int(lines[i]))
    d = np.diff(t)
    bad = np.flatnonzero(d <= 0)
    if bad.size:
        i = int(bad[0]) + 1
        raise LogFormatError(
            f"time_s is not increasing at {_where(i, lines)}: {float(t[i])!r} s after {float(t[i - 1])!r} s",
            field="time_s", row=i, column=TIME_COLUMN, line=None if lines is None else int(lines[i]))
    dt = float(np.median(d))
    bad = np.flatnonzero(np.abs(d - dt) > tolerance * dt)
    if bad.size:
        i = int(bad[0]) + 1
        raise LogFormatError(
            f"time_s is not uniformly sampled at {_where(i, lines)}: step {d[i - 1]:.6g} s differs from the "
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
        return self.speed_mps * KMH_PER_MPS

    @property
    def castor_trail_mm(self) -> float | None:
        return None if self.castor_trail_m is None else self.castor_trail_m * 1000.0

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
        i0, i1 = window_indices(self.time_s, (start_s, stop_s))
        return TrackLog(self.time_s[i0:i1], {k: v[i0:i1] for k, v in self.channels.items()},
                        self.speed_mps, self.castor_trail_m, self.notes, self.name, self.source_units)


# ---------------------------------------------------------------------------------------------
# Reading
# ---------------------------------------------------------------------------------------------

def _read_source(path_or_bytes: PathOrBytes, max_bytes: int, name: str | None) -> tuple[bytes, str, str]:
    """(data, name, suffix) with the size limit enforced before reading a file."""
    if isinstance(path_or_bytes, (bytes, bytearray, memoryview)):
        data = bytes(path_or_bytes)
        src_name, suffix = name or "<bytes>", ""
    elif isinstance(path_or_bytes, (str, os.PathLike)):
        p = Path(path_or_bytes)
        try:
            size = p.stat().st_size
        except OSError as exc:
            raise LogFormatError(f"cannot open {str(p)!r}: {exc.strerror}", field="file") from None
        if size > max_bytes:
            raise LogFormatError(f"{p.name} is {size / 2 ** 20:.1f} MiB; the limit is {max_bytes / 2 ** 20:.1f} MiB",
                                 field="file")
        data = p.read_bytes()
        src_name, suffix = name or p.name, p.suffix.lower()
    elif hasattr(path_or_bytes, "read"):
        data = path_or_bytes.read(max_bytes + 1)
        if isinstance(data, str):
            data = data.encode("utf-8")
        src_name = name or str(getattr(path_or_bytes, "name", "<stream>"))
        suffix = Path(src_name).suffix.lower()
    else:
        raise TypeError(f"path_or_bytes must be a path, bytes or a binary file, got {type(path_or_bytes).__name__}")
    if len(data) > max_bytes:
        raise LogFormatError(f"{src_name} is over the {max_bytes / 2 ** 20:.1f} MiB limit", field="file")
    return data, src_name, suffix


def _parse_signal_name(col: str) -> tuple[str, str] | None:
    """``steer_angle_deg`` -> (``steer_angle``, ``deg``); None if no signal name matches."""
    for base in sorted(SIGNALS, key=len, reverse=True):
        if col == base:
            return base, ""
        if col.startswith(base + "_"):
            return base, col[len(base) + 1:]
    return None


def _classify_columns(header: list[str], extra_columns: str) -> tuple[int, dict[str, tuple[int, str]]]:
    """(index of time_s, {signal: (index, unit suffix)})."""
    if extra_columns not in ("raise", "ignore"):
        raise ValueError(f"extra_columns must be 'raise' or 'ignore', got {extra_columns!r}")
    if TIME_COLUMN not in header:
        hint = ""
        for col in header:
            if col.lower().startswith("time") or col.lower() in ("t", "t_s"):
                hint = f" (found {col!r}: name the time column 'time_s', in seconds)"
                break
        raise LogFormatError(f"no time column {TIME_COLUMN!r}{hint}; columns are {header}", field="time_s",
                             column=TIME_COLUMN)
    if header.count(TIME_COLUMN) > 1:
        raise LogFormatError("the time column 'time_s' appears twice", field="column", column=TIME_COLUMN)
    signals: dict[str, tuple[int, str]] = {}
    for j, col in enumerate(header):
        if col == TIME_COLUMN:
            continue
        parsed = _parse_signal_name(col)
        if parsed is None:
            if extra_columns == "ignore":
                continue
            raise LogFormatError(
                f"unknown column {col!r}; signal columns are {sorted(SIGNALS)} with a unit suffix "
                f"(e.g. 'steer_angle_deg'), or pass extra_columns='ignore'", field="column", column=col)
        base, unit = parsed
        allowed = SIGNALS[base][1]
        if unit not in allowed:
            what = "has no unit suffix" if unit == "" else f"has unknown unit {unit!r}"
            raise LogFormatError(
                f"column {col!r} {what}; {base} takes {' or '.join('_' + u for u in allowed)}",
                field="units", column=col)
        if base in signals:
            raise LogFormatError(f"signal {base!r} appears twice (column {col!r})", field="column", column=col)
        signals[base] = (j, unit)
    if not signals:
        raise LogFormatError(f"no signal column; expected one of {sorted(SIGNALS)} with a unit suffix",
                             field="column")
    return header.index(TIME_COLUMN), signals


_META_RE = re.compile(r"^#\s*([A-Za-z_]+)\s*[:=]\s*(.*?)\s*$")


def _lines(text: str):
    """The lines of ``text`` one at a time (no list of every line, no StringIO copy of the text)."""
    pos, end = 0, len(text)
    while pos < end:
        j = text.find("\n", pos)
        if j < 0:
            j = end
        yield text[pos:j]
        pos = j + 1


def _float_chunk(cells: list[str], header_name: str, first_row: int, lines: np.ndarray) -> np.ndarray:
    """Floats of one column's cells (empty -> NaN); LogFormatError naming the first bad cell."""
    try:
        return np.array(cells, dtype=float)
    except ValueError:
        pass
    clean = [c.strip().strip('"') or "nan" for c in cells]
    try:
        return np.array(clean, dtype=float)
    except ValueError:
        for k, c in enumerate(clean):
            try:
                float(c)
            except ValueError:
                i = first_row + k
                raise LogFormatError(f"column {header_name!r}, {_where(i, lines)}: {c!r} is not a number",
                                     field="value", row=i, column=header_name, line=int(lines[i])) from None
        raise  # pragma: no cover


def read_csv(path_or_bytes: PathOrBytes, *, speed_kmh: float | None = None, castor_trail_mm: float | None = None,
             notes: str = "", name: str | None = None, max_bytes: int = DEFAULT_MAX_BYTES,
             extra_columns: Literal["raise", "ignore"] = "raise", max_columns: int = DEFAULT_MAX_COLUMNS,
             max_samples: int = DEFAULT_MAX_SAMPLES) -> TrackLog:
    """Read a CSV track log (see the module docstring for the format).

    Memory is bounded: lines are read one at a time, only the used columns are kept, and
    they are converted to floats in chunks of ``CSV_CHUNK_ROWS`` rows into arrays of at most
    ``max_samples`` samples.

    Parameters
    ----------
    path_or_bytes : file path, raw bytes, or a binary file object.
    speed_kmh : vehicle speed [km/h], required (from here or a ``# speed_kmh: ...``
        comment; the argument wins).
    castor_trail_mm : castor trail [mm], optional (argument, else comment).
    notes : free text (argument, else ``# notes: ...`` comment lines joined).
    name : source name (default: argument, ``# name:`` comment, file name).
    max_bytes : size limit [bytes], checked before the file is read.
    extra_columns : ``"raise"`` (default) or ``"ignore"`` unknown columns.
    max_columns : most columns the header may have (``LogFormatError`` field ``"column"`` above).
    max_samples : most data rows (``LogFormatError`` field ``"time_s"`` above).

    Returns
    -------
    TrackLog in SI units.

    Raises
    ------
    LogFormatError
        with ``field``, ``row`` (0-based sample), ``column`` and ``line`` (1-based).
    """
    data, src_name, _ = _read_source(path_or_bytes, max_bytes, name)
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data[:exc.start].count(b"\n") + 1
        raise LogFormatError(f"{src_name} is not UTF-8 text (byte {exc.start}, line {line})", field="file",
                             line=line) from None
    del data
    meta: dict[str, list[str]] = {}
    header: list[str] | None = None
    header_line = 0
    delim = ","
    decimal_comma = False
    used: dict[str, int] = {}
    signals: dict[str, tuple[int, str]] = {}
    # Rows are at most the number of line breaks + 1: preallocate (bounded by max_samples).
    capacity = min(text.count("\n") + 1, max_samples + 1)
    values: dict[str, np.ndarray] = {}
    lines = np.empty(capacity, dtype=np.int64)
    pending: dict[str, list[str]] = {}
    n = 0          # rows converted
    n_pending = 0  # rows waiting in `pending`
    n_cols = 0

    def flush() -> None:
        nonlocal n, n_pending
        if not n_pending:
            return
        for key, j in used.items():
            values[key][n:n + n_pending] = _float_chunk(pending[key], header[j], n, lines)
            pending[key].clear()
        n += n_pending
        n_pending = 0

    if "\n" not in text and "\r" in text:
        text = text.replace("\r", "\n")  # old Mac line ends
    for lineno, raw in enumerate(_lines(text), start=1):
        s = raw.strip()
        if not s:
            continue
        if s.startswith("#"):
            m = _META_RE.match(s)
            if m and m.group(1).lower() in METADATA_KEYS:
                meta.setdefault(m.group(1).lower(), []).append(m.group(2))
            continue
        if header is None:
            delim = ";" if s.count(";") > s.count(",") else ","
            n_cols = s.count(delim) + 1
            if n_cols > max_columns:
                raise LogFormatError(f"{src_name} has {n_cols} columns; the limit is {max_columns}",
                                     field="column", line=lineno)
            header = [h.strip().strip('"').strip("'").strip() for h in s.split(delim)]
            header_line = lineno
            i_time, signals = _classify_columns(header, extra_columns)
            used = {TIME_COLUMN: i_time} | {base: j for base, (j, _) in signals.items()}
            values = {key: np.empty(capacity) for key in used}
            pending = {key: [] for key in used}
            decimal_comma = delim == ";"
            continue
        row = n + n_pending
        if row >= max_samples:
            raise LogFormatError(f"{src_name} has more than {max_samples} data rows (the limit)", field="time_s",
                                 column=TIME_COLUMN, line=lineno)
        if decimal_comma and "," in s:
            s = s.replace(",", ".")
        parts = s.split(delim)
        if len(parts) != n_cols:
            raise LogFormatError(
                f"line {lineno} has {len(parts)} fields, the header (line {header_line}) has {n_cols}",
                field="value", row=row, line=lineno)
        lines[row] = lineno
        for key, j in used.items():
            pending[key].append(parts[j])
        n_pending += 1
        if n_pending >= CSV_CHUNK_ROWS:
            flush()
    del text
    if header is None:
        raise LogFormatError(f"{src_name} has no header row", field="file")
    flush()
    if n < MIN_SAMPLES:
        raise LogFormatError(f"{src_name} has {n} data rows; at least {MIN_SAMPLES} are needed", field="time_s",
                             column=TIME_COLUMN)
    values = {k: v[:n] for k, v in values.items()}
    lines = lines[:n]
    t = values.pop(TIME_COLUMN)
    check_time(t, lines=lines)
    meta_speed = meta.get("speed_kmh", [None])[0]
    meta_trail = meta.get("castor_trail_mm", [None])[0]
    return _build_log(
        t, {b: values[b] for b in signals}, {b: u for b, (_, u) in signals.items()},
        speed_kmh=speed_kmh if speed_kmh is not None else meta_speed,
        castor_trail_mm=castor_trail_mm if castor_trail_mm is not None else meta_trail,
        notes=notes or "\n".join(meta.get("notes", [])),
        name=name or (meta.get("name", [None])[0]) or src_name)


def _build_log(t: np.ndarray, raw: dict[str, np.ndarray], suffixes: dict[str, str], *, speed_kmh, castor_trail_mm,
               notes: str, name: str) -> TrackLog:
    if speed_kmh is None:
        raise LogFormatError("speed_kmh is required: pass speed_kmh=... (or write '# speed_kmh: 77' in a CSV, "
                             "or a speed_kmh variable in a .mat file)", field="speed_kmh")
    v = _check_speed(speed_kmh)
    trail = _check_trail(castor_trail_mm)
    chans = {b: raw[b] * SIGNALS[b][1][suffixes[b]] for b in raw}
    return TrackLog(t, chans, v / KMH_PER_MPS, None if trail is None else trail / 1000.0, notes, name, suffixes)


def read_mat(path_or_bytes: PathOrBytes, *, speed_kmh: float | None = None, castor_trail_mm: float | None = None,
             notes: str = "", name: str | None = None, max_bytes: int = DEFAULT_MAX_BYTES,
             extra_columns: Literal["raise", "ignore"] = "raise", max_columns: int = DEFAULT_MAX_COLUMNS,
             max_samples: int = DEFAULT_MAX_SAMPLES, max_inflated_bytes: int | None = None) -> TrackLog:
    """Read a MATLAB .mat track log: vectors named like the CSV columns.

    Scalars ``speed_kmh`` / ``castor_trail_mm`` and a string ``notes`` in the file
    are used when the arguments are not given. Parameters and errors as
    :func:`read_csv` (``row`` is the sample index; ``line`` is None), plus
    ``max_inflated_bytes`` (default ``DEFAULT_INFLATE_FACTOR * max_bytes``): the file is
    inspected first (:mod:`ttw_core.io.matfile`) and refused when its variables would inflate
    past it; only the variables the log uses are inflated.
    """
    from .matfile import MatFileError, inspect_mat, load_mat_variables

    data, src_name, _ = _read_source(path_or_bytes, max_bytes, name)
    limit = DEFAULT_INFLATE_FACTOR * max_bytes if max_inflated_bytes is None else int(max_inflated_bytes)
    try:
        info = inspect_mat(data)
        header = [v for v in info.names() if not v.startswith("__") and v not in METADATA_KEYS]
        if len(header) > max_columns:
            raise LogFormatError(f"{src_name} has {len(header)} variables; the limit is {max_columns}",
                                 field="column")
        _, signals = _classify_columns(header, extra_columns)
        needed = [TIME_COLUMN, *(f"{k}_{u}" for k, (_, u) in signals.items()),
                  *(k for k in METADATA_KEYS if k in info.names())]
        for v in info.variables:
            if v.name in needed and v.shape is not None and max(v.shape, default=0) > max_samples:
                raise LogFormatError(f"variable {v.name!r} has {max(v.shape)} samples; the limit is {max_samples}",
                                     field="time_s", column=v.name)
        variables = load_mat_variables(data, needed, max_inflated_bytes=limit, info=info)
    except MatFileError as exc:
        raise LogFormatError(f"{src_name}: {exc}", field="file", column=exc.variable) from None
    del data
    meta = {k: variables.pop(k) for k in list(variables) if k in METADATA_KEYS}
    vectors: dict[str, np.ndarray] = {}
    for key in [TIME_COLUMN, *signals]:
        col = key if key == TIME_COLUMN else f"{key}_{signals[key][1]}"
        arr = np.asarray(variables[col])
        if arr.ndim > 2 or (arr.ndim == 2 and min(arr.shape) != 1) or arr.dtype.kind not in "iufb":
            raise LogFormatError(f"variable {col!r} must be a numeric vector, got shape {arr.shape} "
                                 f"dtype {arr.dtype}", field="column", column=col)
        vectors[key] = arr.astype(float).ravel()
    t = vectors.pop(TIME_COLUMN)
    for key, v in vectors.items():
        if v.size != t.size:
            col = f"{key}_{signals[key][1]}"
            raise LogFormatError(f"variable {col!r} has {v.size} samples, time_s has {t.size}",
                                 field="column", column=col)
    check_time(t)

    def _scalar(key):
        if key not in meta:
            return None
        arr = np.asarray(meta[key]).ravel()
        if arr.size != 1:
            raise LogFormatError(f"variable {key!r} must be a scalar", field=key, column=key)
        return arr[0].item() if hasattr(arr[0], "item") else arr[0]

    file_notes = _scalar("notes") if "notes" in meta else None
    file_name = _scalar("name") if "name" in meta else None
    return _build_log(t, vectors, {b: u for b, (_, u) in signals.items()},
                      speed_kmh=speed_kmh if speed_kmh is not None else _scalar("speed_kmh"),
                      castor_trail_mm=castor_trail_mm if castor_trail_mm is not None else _scalar("castor_trail_mm"),
                      notes=notes or (str(file_notes) if file_notes is not None else ""),
                      name=name or (str(file_name) if file_name is not None else src_name))


def read_log(path_or_bytes: PathOrBytes, *, format: Literal["csv", "mat"] | None = None, **kwargs) -> TrackLog:
    """Read a CSV or MAT log, choosing the reader from ``format``, the suffix, or the content.

    ``.mat`` -> :func:`read_mat`; ``.csv``/``.txt``/``.tsv`` -> :func:`read_csv`;
    bytes without a format are MAT when they start with a MATLAB 5 header, else
    CSV. Keyword arguments go to the reader.
    """
    if format is None:
        suffix = ""
        if isinstance(path_or_bytes, (str, os.PathLike)):
            suffix = Path(path_or_bytes).suffix.lower()
        elif kwargs.get("name"):
            suffix = Path(str(kwargs["name"])).suffix.lower()
        if suffix == ".mat":
            format = "mat"
        elif suffix in (".csv", ".txt", ".tsv"):
            format = "csv"
        elif isinstance(path_or_bytes, (bytes, bytearray, memoryview)):
            format = "mat" if bytes(path_or_bytes[:10]).startswith(b"MATLAB") else "csv"
        else:
            raise LogFormatError(f"cannot tell the format of {path_or_bytes!r}; pass format='csv' or 'mat'",
                                 field="file")
    if format == "csv":
        return read_csv(path_or_bytes, **kwargs)
    if format == "mat":
        return read_mat(path_or_bytes, **kwargs)
    raise ValueError(f"format must be 'csv' or 'mat', got {format!r}")


# ---------------------------------------------------------------------------------------------
# Writing
# ---------------------------------------------------------------------------------------------

def write_csv(log: TrackLog, path: str | os.PathLike | None = None, *, angle_unit: Literal["rad", "deg"] = "rad",
              float_format: str = "%.17g") -> str:
    """Write a log as CSV (comma separated, metadata in ``#`` comments).

    ``%.17g`` round-trips every double exactly. Returns the text; writes it to
    ``path`` when given.
    """
    if angle_unit not in ("rad", "deg"):
        raise ValueError(f"angle_unit must be 'rad' or 'deg', got {angle_unit!r}")
    names = [n for n in SIGNALS if n in log.channels]
    cols = [log.time_s]
    header = [TIME_COLUMN]
    for n in names:
        unit = angle_unit if SIGNALS[n][0] == "rad" else "Nm"
        header.append(f"{n}_{unit}")
        cols.append(log.channels[n] / SIGNALS[n][1][unit])
    out = io.StringIO()
    out.write("# ttw track log\n")
    if log.name:
        out.write(f"# name: {log.name}\n")
    out.write(f"# speed_kmh: {log.speed_kmh!r}\n")
    if log.castor_trail_m is not None:
        out.write(f"# castor_trail_mm: {log.castor_trail_mm!r}\n")
    for line in log.notes.splitlines():
        out.write(f"# notes: {line}\n")
    out.write(",".join(header) + "\n")
    np.savetxt(out, np.column_stack(cols), delimiter=",", fmt=float_format)
    text = out.getvalue()
    if path is not None:
        Path(path).write_text(text, encoding="utf-8")
    return text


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
