"""Which reader a log needs: :func:`log_format` and :func:`read_log`."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Literal

from .csvlog import read_csv
from .logs import LogFormatError, TrackLog
from .matlog import read_mat
from .source import PathOrBytes

__all__ = ["log_format", "read_log"]


def log_format(filename: str | os.PathLike | None, head: bytes | None = None) -> Literal["csv", "mat"] | None:
    """``"mat"`` or ``"csv"`` from a file name's suffix, else from the first bytes; None when neither tells.

    ``.mat`` -> MAT; ``.csv``/``.txt``/``.tsv`` -> CSV; otherwise bytes starting
    with a MATLAB 5 header (``b"MATLAB"``) are MAT and other bytes CSV.

    >>> log_format("run_77kmh.MAT"), log_format(None, b"time_s,steer_angle_rad"), log_format("run.bin")
    ('mat', 'csv', None)
    """
    suffix = Path(str(filename)).suffix.lower() if filename else ""
    if suffix == ".mat":
        return "mat"
    if suffix in (".csv", ".txt", ".tsv"):
        return "csv"
    if head is not None:
        return "mat" if bytes(head[:6]) == b"MATLAB" else "csv"
    return None


def read_log(path_or_bytes: PathOrBytes, *, format: Literal["csv", "mat"] | None = None, **kwargs) -> TrackLog:
    """Read a CSV or MAT log, choosing the reader from ``format``, else :func:`log_format`.

    The file name is the path, or the ``filename`` (or ``name``) keyword for bytes
    and streams; bytes are sniffed when the name does not tell. Keyword arguments
    go to the reader.
    """
    if format is None:
        if isinstance(path_or_bytes, (str, os.PathLike)):
            label = path_or_bytes
        else:
            label = kwargs.get("filename") or kwargs.get("name") or getattr(path_or_bytes, "name", None)
        head = bytes(path_or_bytes[:10]) if isinstance(path_or_bytes, (bytes, bytearray, memoryview)) else None
        format = log_format(label, head)
        if format is None:
            raise LogFormatError(f"cannot tell the format of {path_or_bytes!r}; pass format='csv' or 'mat'",
                                 field="file")
    if format == "csv":
        return read_csv(path_or_bytes, **kwargs)
    if format == "mat":
        return read_mat(path_or_bytes, **kwargs)
    raise ValueError(f"format must be 'csv' or 'mat', got {format!r}")
