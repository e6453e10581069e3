"""The automatic Eq. 9 fit of a track log, kept for the next comparison of the same log.

The per-mode part of a comparison (:func:`.compare.mode_comparisons`) fits Eq. 9 to every log with
:func:`ttw_core.fitting.fit_log` (window, order, real terms and noise model all automatic). That fit depends
on the log alone, not on the model it is compared with, and the validation loop asks for it again and again
on the same logs: the comparison a user runs first, the baseline of the diagnosis, the comparison of the
version an accepted candidate makes, every later comparison of another version. Each costs about 1.4 s per
log on the two-core machine of 2026-12-25 (five logs: 7 s).

The last :data:`CACHE_SIZE` fits, and at most :data:`CACHE_BYTES` of their arrays, are kept per process, keyed by
the log's content (:func:`log_digest`: time base, channels, speed, trail and name), so a log read again from a file
or a database finds its fit. A fit holds its window's samples, fitted signal and residual (about 30 bytes per sample
and channel), so a 50 MB upload's fit is tens of megabytes: one larger than the byte bound is not kept.
An explicit LRU rather than :func:`functools.lru_cache`: the key must be the content digest, and the cache
must not hold the logs themselves (a long log is megabytes); only the frozen :class:`FitResult` is kept.
"""

from __future__ import annotations

import hashlib
import threading
from collections import OrderedDict

import numpy as np

from ..fitting import FitResult, fit_log
from ..io.logs import TrackLog

__all__ = ["CACHE_BYTES", "CACHE_SIZE", "automatic_fit", "clear", "fit_bytes", "log_digest"]

#: Fits kept per process.
CACHE_SIZE = 64
#: Bytes of the kept fits' arrays per process.
CACHE_BYTES = 64 * 2 ** 20

_lock = threading.Lock()
_fits: "OrderedDict[str, tuple[FitResult | None, int]]" = OrderedDict()


def fit_bytes(fit: FitResult | None) -> int:
    """Bytes of the numpy arrays a fit holds (its samples, fitted signal, residual, ...)."""
    if fit is None:
        return 0
    return sum(v.nbytes for v in vars(fit).values() if isinstance(v, np.ndarray))


def log_digest(log: TrackLog) -> str:
    """A digest of everything :func:`~ttw_core.fitting.fit_log` reads from ``log`` (BLAKE2b, 32 hex digits)."""
    h = hashlib.blake2b(digest_size=16)
    h.update(np.ascontiguousarray(log.time_s, dtype=float).tobytes())
    for name in sorted(log.channels):
        h.update(name.encode() + b"\0")
        h.update(np.ascontiguousarray(log.channels[name], dtype=float).tobytes())
    h.update(repr((float(log.speed_mps), log.castor_trail_m, log.name)).encode())
    return h.hexdigest()


def automatic_fit(log: TrackLog) -> FitResult | None:
    """``fit_log(log)``, or None when the log cannot be fitted (too short, too noisy: ValueError or
    RuntimeError); from the cache when the same log was fitted before in this process."""
    key = log_digest(log)
    with _lock:
        if key in _fits:
            _fits.move_to_end(key)
            return _fits[key][0]
    try:
        fit: FitResult | None = fit_log(log)
    except (ValueError, RuntimeError):
        fit = None
    size = fit_bytes(fit)
    if size > CACHE_BYTES:
        return fit
    with _lock:
        _fits[key] = (fit, size)
        _fits.move_to_end(key)
        while len(_fits) > CACHE_SIZE or sum(b for _, b in _fits.values()) > CACHE_BYTES:
            _fits.popitem(last=False)
    return fit


def clear() -> None:
    """Forget every kept fit."""
    with _lock:
        _fits.clear()
