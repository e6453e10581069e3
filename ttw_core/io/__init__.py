"""Track-test log readers and writers (units converted to SI once, on read).

See :mod:`ttw_core.io.logs` for the formats and the validation rules.
"""

from .logs import (
    ANGLE_SIGNALS,
    DEFAULT_MAX_BYTES,
    MIN_SAMPLES,
    SIGNALS,
    TIME_STEP_TOLERANCE,
    ImpulseInfo,
    LogFormatError,
    TrackLog,
    check_window,
    detect_impulse,
    free_decay_window,
    read_csv,
    read_log,
    read_mat,
    write_csv,
)

__all__ = [
    "ANGLE_SIGNALS", "DEFAULT_MAX_BYTES", "MIN_SAMPLES", "SIGNALS", "TIME_STEP_TOLERANCE",
    "ImpulseInfo", "LogFormatError", "TrackLog", "check_window", "detect_impulse", "free_decay_window",
    "read_csv", "read_log", "read_mat", "write_csv", "example_log_path",
]


def example_log_path(name: str = "ct29_77kmh_synthetic.csv"):
    """Path of a shipped example log (synthetic; see the file's header comments)."""
    from pathlib import Path

    return Path(__file__).resolve().parent / "examples" / name
