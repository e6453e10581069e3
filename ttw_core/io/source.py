"""What a log file holds, for every reader: the bytes (with the size limit), the column names and units.

A file's signals are named like the channels of :data:`~.logs.SIGNALS` with a
unit suffix (``steer_angle_deg``, ``steer_torque_Nm``) next to ``time_s``;
metadata keys (:data:`METADATA_KEYS`) may accompany them. Used by
:mod:`.csvlog` and :mod:`.matlog`.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import BinaryIO, Union

from .logs import SIGNALS, TIME_COLUMN, LogFormatError

__all__ = [
    "PathOrBytes", "METADATA_KEYS", "DEFAULT_MAX_BYTES", "DEFAULT_MAX_COLUMNS", "DEFAULT_MAX_SAMPLES",
    "read_source", "parse_signal_name", "classify_columns",
]

METADATA_KEYS = ("speed_kmh", "castor_trail_mm", "name", "notes")
DEFAULT_MAX_BYTES = 50 * 2 ** 20
#: Most columns a CSV header may have, and most samples a log may have (readers' defaults).
DEFAULT_MAX_COLUMNS = 64
DEFAULT_MAX_SAMPLES = 5_000_000

PathOrBytes = Union[str, os.PathLike, bytes, bytearray, memoryview, BinaryIO]


def read_source(path_or_bytes: PathOrBytes, max_bytes: int, name: str | None) -> tuple[bytes, str, str]:
    """(data, name, suffix) with the size limit [bytes] enforced before a file is read.

    ``name`` is the source's name for messages (default: the file's name, ``"<bytes>"``).
    """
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

def parse_signal_name(col: str) -> tuple[str, str] | None:
    """``steer_angle_deg`` -> (``steer_angle``, ``deg``); None if no signal name matches."""
    for base in sorted(SIGNALS, key=len, reverse=True):
        if col == base:
            return base, ""
        if col.startswith(base + "_"):
            return base, col[len(base) + 1:]
    return None

def classify_columns(header: list[str], extra_columns: str) -> tuple[int, dict[str, tuple[int, str]]]:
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
        parsed = parse_signal_name(col)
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
