"""CSV track logs: :func:`read_csv` and :func:`write_csv`.

UTF-8 (optional BOM); comma or semicolon separated (a semicolon file may use
decimal commas). Lines starting with ``#`` are comments anywhere in the file;
``# key: value`` comments with key ``speed_kmh``, ``castor_trail_mm``, ``name``
or ``notes`` supply metadata the caller did not pass. The first other line is
the header: ``time_s`` and one or more of ``steer_angle``, ``tilt_lever_angle``,
``roll_angle`` (suffix ``_rad`` or ``_deg``) and ``steer_torque`` (suffix
``_Nm``), e.g. ``steer_angle_deg``. Empty cells read as NaN. Errors name the
field, the sample row, the column and the file line (:class:`~.logs.LogFormatError`):
no ``time_s`` column, a missing or unknown unit suffix, an unknown column (unless
``extra_columns="ignore"``), a file over ``max_bytes`` (50 MiB by default), and the
checks of :class:`~.logs.TrackLog`.
"""

from __future__ import annotations

import io
import os
import re
from pathlib import Path
from typing import Literal

import numpy as np

from .logs import MIN_SAMPLES, SIGNALS, TIME_COLUMN, LogFormatError, TrackLog, check_time, log_from_file_units, row_text
from .source import (
    DEFAULT_MAX_BYTES,
    DEFAULT_MAX_COLUMNS,
    DEFAULT_MAX_SAMPLES,
    METADATA_KEYS,
    PathOrBytes,
    classify_columns,
    read_source,
)

__all__ = ["read_csv", "write_csv", "CSV_CHUNK_ROWS"]

#: Rows converted to floats at a time by :func:`read_csv`.
CSV_CHUNK_ROWS = 16_384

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
                raise LogFormatError(f"column {header_name!r}, {row_text(i, lines)}: {c!r} is not a number",
                                     field="value", row=i, column=header_name, line=int(lines[i])) from None
        raise  # pragma: no cover

def read_csv(path_or_bytes: PathOrBytes, *, speed_kmh: float | None = None, castor_trail_mm: float | None = None,
             notes: str = "", name: str | None = None, filename: str | None = None,
             max_bytes: int = DEFAULT_MAX_BYTES,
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
    name : the log's name; when not given, the ``# name:`` comment, else the file name.
    filename : the file's name for messages and the last fallback of ``name`` (default: the
        path's name; ``"<bytes>"`` for bytes). An upload passes its file name here, so that the
        file's own ``# name:`` line names the log.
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
    data, src_name, _ = read_source(path_or_bytes, max_bytes, filename or name)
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
            i_time, signals = classify_columns(header, extra_columns)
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
    return log_from_file_units(
        t, {b: values[b] for b in signals}, {b: u for b, (_, u) in signals.items()},
        speed_kmh=speed_kmh if speed_kmh is not None else meta_speed,
        castor_trail_mm=castor_trail_mm if castor_trail_mm is not None else meta_trail,
        notes=notes or "\n".join(meta.get("notes", [])),
        name=name or (meta.get("name", [None])[0]) or src_name)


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
