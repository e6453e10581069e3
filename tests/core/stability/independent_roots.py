"""Checks of ``ttw_core.stability`` that share none of its tracking or root finding.

* :func:`crossings_by_count`: critical speeds as the speeds where the number of roots
  with a positive real part changes (no eigenvectors, no tracking), located on a dense
  scan (5 mm/s) and refined by plain bisection on ``scipy.linalg.eigvals`` of each speed's
  ``model.linearize(v).A``.
* :func:`reachable`: whether a root at one speed continues into a given root at the next
  speed, by following every root through a fine sub-grid with minimum-distance matches
  (no eigenvectors). The tolerance is the local motion of the roots: two roots closer than
  twice their step ``|dlambda/dV| dV`` are interchangeable, all others must be followed.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg
import scipy.optimize


def _eigvals(model, v: float) -> np.ndarray:
    return scipy.linalg.eigvals(model.linearize(v).A)


def unstable_count(model, v: float) -> int:
    """Roots with Re > 0 at ``v`` [m/s], structural zero roots (|lambda| tiny) left out."""
    ev = _eigvals(model, v)
    ev = ev[np.abs(ev) > 1e-9 * max(float(np.abs(ev).max()), 1.0)]
    return int(np.sum(ev.real > 0))


def crossings_by_count(model, lo_mps: float, hi_mps: float, scan_step_mps: float = 0.005,
                       xtol_mps: float = 1e-9) -> list[tuple[float, str]]:
    """(speed [m/s], 'destabilising' | 'stabilising') of every change of the unstable count."""
    v = np.arange(lo_mps, hi_mps, scan_step_mps)
    A, _ = model.state_matrices(v)                       # the scan: eigenvalues only, batched
    ev = np.linalg.eigvals(A)
    big = np.abs(ev) > 1e-9 * np.maximum(np.abs(ev).max(axis=1, keepdims=True), 1.0)
    counts = np.sum((ev.real > 0) & big, axis=1)
    out = []
    for k in range(v.size - 1):
        if counts[k] == counts[k + 1]:
            continue
        a, b = float(v[k]), float(v[k + 1])
        while b - a > xtol_mps:
            m = 0.5 * (a + b)
            if unstable_count(model, m) == counts[k]:
                a = m
            else:
                b = m
        out.append((0.5 * (a + b), "destabilising" if counts[k + 1] > counts[k] else "stabilising"))
    return out


def reachable(model, v0: np.ndarray, v1: np.ndarray, z0: np.ndarray, z1: np.ndarray,
              n_sub: int = 48) -> np.ndarray:
    """(k, q) bool: root z0[i, r] at speed v0[i] continues into z1[i, r] at v1[i].

    ``z0`` and ``z1`` are (k,) or (k, q) (q roots followed through the same intervals).
    Every interval is cut into ``n_sub`` steps. At each step the roots are matched to the
    next step's by nearest distance (a minimum-distance assignment where that is not a
    one-to-one match; no eigenvectors), and the set of roots reachable from z0 is carried
    along the matches. Where two roots are closer to each other than twice the larger of
    their steps (``|dlambda/dV| dV``, the local motion), the match cannot tell them apart
    and both count as reachable.
    """
    z0, z1 = np.asarray(z0, complex), np.asarray(z1, complex)
    single = z0.ndim == 1
    if single:
        z0, z1 = z0[:, None], z1[:, None]
    t = np.linspace(0.0, 1.0, n_sub + 1)
    speeds = v0[:, None] + t[None, :] * (v1 - v0)[:, None]            # (k, n_sub + 1)
    A, _ = model.state_matrices(speeds.ravel())
    R = np.linalg.eigvals(A).reshape(speeds.shape + (A.shape[-1],))   # (k, n_sub + 1, n)
    k_int, _, n = R.shape
    eps = 1e-9 * max(float(np.abs(R).max()), 1.0)
    d0 = np.abs(R[:, 0, None, :] - z0[:, :, None])                     # (k, q, n)
    mask = d0 <= np.maximum(d0.min(axis=2, keepdims=True), 1e-6 * np.maximum(np.abs(z0), 1.0)[..., None])
    rows = np.arange(k_int)[:, None, None]
    qs = np.arange(z0.shape[1])[None, :, None]

    def close_over_clusters(mask, r, disp):                           # mask (k, q, n)
        gap = np.abs(r[:, :, None] - r[:, None, :])
        near = gap <= 2 * np.maximum(disp[:, :, None], disp[:, None, :]) + eps   # (k, n, n)
        return np.einsum("kij,kqj->kqi", near.astype(np.int8), mask.astype(np.int8)) > 0

    for s in range(n_sub):
        D = np.abs(R[:, s, :, None] - R[:, s + 1, None, :])           # (k, n_from, n_to)
        perm = np.argmin(D, axis=2)                                   # nearest root ...
        for k in np.flatnonzero(np.any(np.sort(perm, axis=1) != np.arange(n), axis=1)):
            r, c = scipy.optimize.linear_sum_assignment(D[k])         # ... or the best assignment
            perm[k, r] = c
        disp = np.take_along_axis(D, perm[:, :, None], axis=2)[:, :, 0]
        mask = close_over_clusters(mask, R[:, s, :], disp)
        nxt = np.zeros_like(mask)
        nxt[rows, qs, perm[:, None, :]] = mask
        mask = nxt
    inv = np.argsort(perm, axis=1)
    mask = close_over_clusters(mask, R[:, -1, :], np.take_along_axis(disp, inv, axis=1))
    d1 = np.abs(R[:, -1, None, :] - z1[:, :, None])
    out = np.any(mask & (d1 <= 1e-6 * np.maximum(np.abs(z1), 1.0)[..., None]), axis=2)
    return out[:, 0] if single else out
