"""Track-test logs (units converted to SI once, on read).

:mod:`.logs` the log type and its validation; :mod:`.source` the file's bytes and
column names; :mod:`.csvlog` CSV read/write; :mod:`.matlog` MATLAB ``.mat``;
:mod:`.formats` which reader a file needs. The hit and the free-decay window
(signal analysis, with the fit that uses them) are :mod:`ttw_core.fitting.window`,
re-exported here.
"""

from .csvlog import read_csv, write_csv
from .formats import log_format, read_log
from .logs import ANGLE_SIGNALS, MIN_SAMPLES, SIGNALS, TIME_STEP_TOLERANCE, LogFormatError, TrackLog
from .matlog import read_mat
from .source import DEFAULT_MAX_BYTES

# ttw_core.fitting imports ttw_core.io.logs directly (never this package), so there is no import cycle.
from ..fitting.window import (  # noqa: E402
    DecayWindow,
    ImpulseInfo,
    check_window,
    decay_window,
    detect_impulse,
    free_decay_window,
    window_indices,
    window_rows,
)

__all__ = [
    "ANGLE_SIGNALS", "DEFAULT_MAX_BYTES", "MIN_SAMPLES", "SIGNALS", "TIME_STEP_TOLERANCE",
    "ImpulseInfo", "DecayWindow", "LogFormatError", "TrackLog", "check_window", "decay_window", "detect_impulse",
    "free_decay_window", "window_indices", "window_rows",
    "log_format", "read_csv", "read_log", "read_mat", "write_csv", "example_log_path",
]


def example_log_path(name: str = "ct29_77kmh_synthetic.csv"):
    """Path of a shipped example log (synthetic; see the file's header comments)."""
    from pathlib import Path

    return Path(__file__).resolve().parent / "examples" / name
