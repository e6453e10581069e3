"""What a fit is given: the record, its window, the options, and the record block-averaged for the order search.

Used by :func:`ttw_core.fitting.eq9.fit_decay`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from ..io.logs import SIGNALS, LogFormatError, TrackLog
from .order import REAL_TERM_RULES
from .window import decay_window

__all__ = ["fit_inputs", "resolve_window", "dropout_note", "check_options", "Coarse", "block_average",
           "decimation_factor", "SEARCH_RATE_HZ"]

#: The order search runs on the record block-averaged down to at least this rate [Hz] (see :func:`block_average`).
SEARCH_RATE_HZ = 200.0


def check_options(n_modes, n_real, baseline, max_modes, max_real, noise_model, lags, alpha,
                  real_terms: str = "bic") -> None:
    """ValueError naming the first bad option of :func:`~ttw_core.fitting.eq9.fit_decay`."""
    if baseline not in ("none", "offset", "drift"):
        raise ValueError(f"baseline must be 'none', 'offset' or 'drift', got {baseline!r}")
    if n_modes is not None and (int(n_modes) != n_modes or n_modes < 0):
        raise ValueError(f"n_modes must be None or an integer >= 0, got {n_modes!r}")
    if n_real is not None and (int(n_real) != n_real or n_real < 0):
        raise ValueError(f"n_real must be None or an integer >= 0, got {n_real!r}")
    if int(max_modes) != max_modes or max_modes < 1:
        raise ValueError(f"max_modes must be an integer >= 1, got {max_modes!r}")
    if int(max_real) != max_real or max_real < 0:
        raise ValueError(f"max_real must be an integer >= 0, got {max_real!r}")
    if noise_model not in ("ar", "white"):
        raise ValueError(f"noise_model must be 'ar' or 'white', got {noise_model!r}")
    if real_terms not in REAL_TERM_RULES:
        raise ValueError(f"real_terms must be 'bic' or 'all_valid', got {real_terms!r}")
    if not 0.0 < alpha < 1.0:
        raise ValueError(f"alpha must be in (0, 1), got {alpha!r}")
    if int(lags) != lags or lags < 1:
        raise ValueError(f"lags must be an integer >= 1, got {lags!r}")


def fit_inputs(signal_or_log, time_s, channels, window):
    """(t, {name: y}, units, window spec, every channel {name: y} for detection, meta) of a fit's input.

    A :class:`~ttw_core.io.TrackLog` brings its own time, units and metadata and
    defaults to the automatic window; arrays need ``time_s`` [s] and default to
    the whole record.
    """
    meta: dict[str, Any] = {"source": None, "speed_mps": None, "castor_trail_m": None}
    if isinstance(signal_or_log, TrackLog):
        log = signal_or_log
        if time_s is not None:
            raise ValueError("time_s must not be given with a TrackLog (the log has its own time)")
        names = list(channels) if channels is not None else [c for c in log.channels if c != "steer_torque"]
        if not names:
            raise ValueError("the log has no response channel; pass channels=[...]")
        for c in names:
            if c not in log.channels:
                raise ValueError(f"channels: {c!r} is not in the log (has {sorted(log.channels)})")
        data = {c: log.channels[c] for c in names}
        units = {c: log.units[c] for c in names}
        meta.update(source=log.name or None, speed_mps=log.speed_mps, castor_trail_m=log.castor_trail_m)
        win = "auto" if window is None else window
        return log.time_s, data, units, win, dict(log.channels), meta
    if time_s is None:
        raise ValueError("time_s is required when fitting arrays (pass the (n,) sample times [s])")
    t = np.asarray(time_s, dtype=float)
    if isinstance(signal_or_log, Mapping):
        names = list(channels) if channels is not None else list(signal_or_log)
        for c in names:
            if c not in signal_or_log:
                raise ValueError(f"channels: {c!r} is not among the signals {list(signal_or_log)}")
        data = {c: np.asarray(signal_or_log[c], dtype=float) for c in names}
    else:
        y = np.asarray(signal_or_log, dtype=float)
        if y.ndim == 1:
            y = y[:, None]
        if y.ndim != 2:
            raise ValueError(f"signal must be (n,) or (n, C), got shape {y.shape}")
        if y.shape[0] != t.size and y.shape[1] == t.size:
            raise ValueError(f"signal has shape {y.shape}: samples must run along axis 0 (n, C)")
        if channels is None:
            names = ["signal"] if y.shape[1] == 1 else [f"channel_{i}" for i in range(y.shape[1])]
        else:
            names = [str(c) for c in channels]
            if len(names) != y.shape[1]:
                raise ValueError(f"channels has {len(names)} names for {y.shape[1]} signal columns")
        if len(set(names)) != len(names):
            raise ValueError(f"channels must be unique, got {names}")
        data = {c: y[:, i] for i, c in enumerate(names)}
    for c, y in data.items():
        if y.shape != t.shape:
            raise ValueError(f"signal {c!r} has shape {y.shape}, time_s has {t.shape}")
    units = {c: SIGNALS[c][0] if c in SIGNALS else "" for c in data}
    win = "full" if window is None else window
    return t, data, units, win, dict(data), meta


def resolve_window(t, all_channels, win):
    """(window ``(start_s, stop_s)`` or None, method ``"full"``/``"auto"``/``"user"``, note on the automatic choice)."""
    if isinstance(win, str):
        if win == "full":
            return None, "full", ""
        if win == "auto":
            try:
                dw = decay_window(t, all_channels)
            except ValueError as exc:
                raise LogFormatError(f"automatic window failed: {exc}", field="window") from None
            return dw.bounds, "auto", dw.describe()
        raise ValueError(f"window must be None, 'auto' or (start_s, stop_s), got {win!r}")
    try:
        start, stop = (float(w) for w in win)
    except (TypeError, ValueError):
        raise ValueError(f"window must be None, 'auto' or (start_s, stop_s), got {win!r}") from None
    return (start, stop), "user", ""


def dropout_note(bad_rows, t_all, Y, names) -> str:
    """The note listing the masked rows (NaN/inf inside the window) and their channels."""
    rows = bad_rows.tolist()
    shown = ", ".join(f"{r} (t = {t_all[r]:.4g} s)" for r in rows[:5]) + (", ..." if len(rows) > 5 else "")
    cols = [names[c] for c in range(Y.shape[1]) if np.any(~np.isfinite(Y[:, c]))]
    return (f"{len(rows)} sample row(s) with NaN/inf in {', '.join(cols)} inside the window were masked "
            f"(left out of the fit): rows {shown}")


def decimation_factor(dt: float, n: int, min_rate_hz: float = SEARCH_RATE_HZ, min_samples: int = 200) -> int:
    """Samples per block for the order search: the largest q with ``1 / (q dt) >= min_rate_hz`` and at least
    ``min_samples`` blocks; 1 when the record is already slow or short."""
    q = int(math.floor(1.0 / (dt * min_rate_hz) + 1e-9))
    q = min(q, n // min_samples) if n >= min_samples else 1
    return max(q, 1)


@dataclass(frozen=True)
class Coarse:
    """A record block-averaged over ``q`` samples.

    Attributes
    ----------
    Y : (m, C) block means (0 at invalid blocks).
    mask : (m,) 1.0 where every sample of the block was valid, else 0.0.
    dt : q dt [s].
    q : samples per block.
    """

    Y: np.ndarray
    mask: np.ndarray
    dt: float
    q: int


def block_average(Y: np.ndarray, valid: np.ndarray, dt: float, q: int) -> Coarse:
    """Means of ``q`` consecutive samples (the tail shorter than a block is dropped).

    The block mean is a linear time-invariant filter followed by sampling at
    ``q dt``, so it maps the Eq. 9 model onto itself with the *same* poles: the
    mean of ``e^{p tau}`` over a block starting at ``tau_i = i q dt`` is
    ``e^{p tau_i} (1/q) sum_j e^{p j dt}``, an offset stays an offset and a drift a
    drift. For the weave and the wobble (< 15 Hz, far below ``1 / (2 q dt)``)
    the block means keep nearly all the information of the record, with q times
    fewer samples to fit (Amati et al. 2011, Eq. 9).

    >>> c = block_average(np.arange(10.0)[:, None], np.ones(10, bool), 1e-3, 4)
    >>> c.Y[:, 0].tolist(), c.dt, c.mask.tolist()
    ([1.5, 5.5], 0.004, [1.0, 1.0])
    """
    n, C = Y.shape
    m = n // q
    Yb = np.where(valid[:, None], Y, 0.0)[:m * q].reshape(m, q, C).mean(axis=1)
    ok = valid[:m * q].reshape(m, q).all(axis=1)
    Yb[~ok] = 0.0
    return Coarse(Yb, ok.astype(float), q * dt, q)
