"""MATLAB ``.mat`` track logs: :func:`read_mat`.

v4 to v7 (:mod:`.matfile` inspects the file and inflates only the variables the
log uses; v7.3/HDF5 is refused with a message), holding vectors named like the
CSV columns (:mod:`.csvlog`) and optionally the scalars ``speed_kmh``,
``castor_trail_mm`` and the strings ``name`` and ``notes``.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from .logs import TIME_COLUMN, LogFormatError, TrackLog, check_time, log_from_file_units
from .matfile import MatFileError, inspect_mat, load_mat_variables
from .source import (
    DEFAULT_MAX_BYTES,
    DEFAULT_MAX_COLUMNS,
    DEFAULT_MAX_SAMPLES,
    METADATA_KEYS,
    PathOrBytes,
    classify_columns,
    read_source,
)

__all__ = ["read_mat", "DEFAULT_INFLATE_FACTOR"]

#: Most bytes a .mat file may inflate to, as a multiple of ``max_bytes`` (read_mat's default).
DEFAULT_INFLATE_FACTOR = 4


def read_mat(path_or_bytes: PathOrBytes, *, speed_kmh: float | None = None, castor_trail_mm: float | None = None,
             notes: str = "", name: str | None = None, filename: str | None = None,
             max_bytes: int = DEFAULT_MAX_BYTES,
             extra_columns: Literal["raise", "ignore"] = "raise", max_columns: int = DEFAULT_MAX_COLUMNS,
             max_samples: int = DEFAULT_MAX_SAMPLES, max_inflated_bytes: int | None = None) -> TrackLog:
    """Read a MATLAB .mat track log: vectors named like the CSV columns.

    Scalars ``speed_kmh`` / ``castor_trail_mm`` and a string ``notes`` in the file
    are used when the arguments are not given. Parameters and errors as
    :func:`read_csv` (``name``, ``filename``; ``row`` is the sample index; ``line`` is None), plus
    ``max_inflated_bytes`` (default ``DEFAULT_INFLATE_FACTOR * max_bytes``): the file is
    inspected first (:mod:`ttw_core.io.matfile`) and refused when its variables would inflate
    past it; only the variables the log uses are inflated.
    """
    data, src_name, _ = read_source(path_or_bytes, max_bytes, filename or name)
    limit = DEFAULT_INFLATE_FACTOR * max_bytes if max_inflated_bytes is None else int(max_inflated_bytes)
    try:
        info = inspect_mat(data)
        header = [v for v in info.names() if not v.startswith("__") and v not in METADATA_KEYS]
        if len(header) > max_columns:
            raise LogFormatError(f"{src_name} has {len(header)} variables; the limit is {max_columns}",
                                 field="column")
        _, signals = classify_columns(header, extra_columns)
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
    return log_from_file_units(t, vectors, {b: u for b, (_, u) in signals.items()},
                      speed_kmh=speed_kmh if speed_kmh is not None else _scalar("speed_kmh"),
                      castor_trail_mm=castor_trail_mm if castor_trail_mm is not None else _scalar("castor_trail_mm"),
                      notes=notes or (str(file_notes) if file_notes is not None else ""),
                      name=name or (str(file_name) if file_name is not None else src_name))
