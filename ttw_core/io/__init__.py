"""Track-test log readers and writers (units converted to SI once, on read).

See :mod:`ttw_core.io.logs` for the formats and the validation rules.
"""

from .logs import (
    ANGLE_SIGNALS,
    DEFAULT_MAX_BYTES,
    MIN_SAMPLES,
    SIGNALS,
    TIME_STEP_TOLERANCE,
    LogFormatError,
    TrackLog,
    read_csv,
    read_log,
    read_mat,
    write_csv,
)

# The hit and the free-decay window live with the fit that uses them; ttw_core.fitting imports
# ttw_core.io.logs directly (never this package), so there is no import cycle.
from ..fitting.window import (  # noqa: E402
    DecayWindow,
    ImpulseInfo,
    check_window,
    decay_window,
    detect_impulse,
    free_decay_window,
    window_rows,
)

__all__ = [
    "ANGLE_SIGNALS", "DEFAULT_MAX_BYTES", "MIN_SAMPLES", "SIGNALS", "TIME_STEP_TOLERANCE",
    "ImpulseInfo", "DecayWindow", "LogFormatError", "TrackLog", "check_window", "decay_window", "detect_impulse",
    "free_decay_window", "window_rows",
    "read_csv", "read_log", "read_mat", "write_csv", "example_log_path",
]


def example_log_path(name: str = "ct29_77kmh_synthetic.csv"):
    """Path of a shipped example log (synthetic; see the file's header comments)."""
    from pathlib import Path

    return Path(__file__).resolve().parent / "examples" / name
