"""Mode curves of many parameter sets: the tracked sweep of :mod:`ttw_core.stability`
per set, or one batched eigenvalue call for all of them with labels carried over from a
reference sweep.

For every parameter set (a *point*), every selected mode label and every speed, a study
needs the mode's **largest real part** ``sigma`` [1/s] (the larger of its two roots: the
members of a complex pair share it, and after a split into two real roots the larger
one decides stability), the damping ratio ``zeta = -sigma/|lambda|`` and the frequency
``|Im lambda| / 2 pi`` of that root, and the zero crossings of ``sigma`` (critical
speeds, Amati 2011 Sect. 5, Fig. 16's decay-rate axis).

Two paths give them:

* :func:`tracked_curves` - :func:`ttw_core.stability.eigen_sweep` for each point:
  eigenvector tracking, the model's own labels, critical speeds solved to 1e-11 m/s.
  About 10 ms per point for the equivalent model on 100 speeds.
* :func:`batched_curves` - all points' state matrices stacked into one
  ``(points * speeds, n, n)`` array and their eigenvalues found by one ``numpy.linalg.eigvals``
  call; each root of a selected mode is matched to a branch of a *reference* tracked sweep
  (the nominal vehicle) at the same speed, so it inherits that branch's label: by eigenvalue
  distance where the nearest root is nearer than half the next one (structural zero roots
  left out), otherwise by the tracker's own score (eigenvector similarity minus eigenvalue
  distance scaled by the largest root, a linear sum assignment where the greedy match is not a
  permutation) from ``numpy.linalg.eig`` of those matrices only. Critical speeds are the sign
  changes of ``sigma`` on the grid, refined by regula-falsi (Illinois) steps on the root
  nearest the interpolated one. Valid while the points stay near the reference (an
  uncertainty study); ``tests/core/studies/test_modal.py`` checks it against the
  tracked path on sampled sets: the same weave and wobble at every speed from 25 km/h.
  Where a sample's weave pair has split into two real roots next to the capsize root (below
  about 30 km/h for ttw_ct29), the per-speed match and a tracked sweep of that sample may give
  the real roots different labels: measured on 300 samples of the declared uncertainties with
  exact lag states, 10-120 km/h, 1.1 % (weave), 0.2 % (wobble) and 3.6 % (capsize) of the
  (sample, speed) entries, all below 30 km/h.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
import scipy.optimize

from ..models.base import Model
from ..stability import ZERO_EIGENVALUE_RTOL, EigenSweep, eigen_sweep

#: Most regula-falsi (Illinois) steps refining a batched critical speed inside its grid bracket,
#: and the change of the estimate between two steps [m/s] at which they stop.
REFINE_STEPS = 8
REFINE_TOL_MPS = 1e-7


@dataclass(frozen=True)
class Crossing:
    """A zero crossing of a mode's largest real part: label, speed [m/s], direction."""

    label: str
    speed_mps: float
    direction: str  # 'destabilising' (sigma - -> +) or 'stabilising'


@dataclass(frozen=True)
class ModeCurves:
    """Per point, label and speed: largest real part, its damping ratio and frequency.

    Attributes
    ----------
    labels : (L,) mode labels asked for.
    speeds_mps : (s,) speed grid [m/s].
    real_part_per_s : (N, L, s) largest real part of the mode's roots [1/s]; NaN where the
        point has no mode of that label (or its parameter set was invalid).
    damping_ratio : (N, L, s) ``-sigma/|lambda|`` of that root [1].
    frequency_hz : (N, L, s) ``|Im lambda| / 2 pi`` of that root [Hz].
    crossings : per point, the zero crossings of the selected modes, by speed.
    """

    labels: tuple[str, ...]
    speeds_mps: np.ndarray
    real_part_per_s: np.ndarray
    damping_ratio: np.ndarray
    frequency_hz: np.ndarray
    crossings: tuple[tuple[Crossing, ...], ...]

    @property
    def n_points(self) -> int:
        return int(self.real_part_per_s.shape[0])


def _root_summary(roots: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """From (..., k) candidate roots of one mode: sigma, zeta, f of the root with the largest real part."""
    idx = np.nanargmax(np.where(np.isnan(roots.real), -np.inf, roots.real), axis=-1)
    lam = np.take_along_axis(roots, idx[..., None], axis=-1)[..., 0]
    mag = np.abs(lam)
    with np.errstate(invalid="ignore", divide="ignore"):
        zeta = np.where(mag > 0, -lam.real / mag, np.nan)
    return lam.real, zeta, np.abs(lam.imag) / (2 * np.pi)


def sweep_curves(sweep: EigenSweep, labels: Sequence[str]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(L, s) sigma, zeta, f of each label's largest-real-part root in a tracked sweep (NaN if absent)."""
    s = sweep.speeds_mps.size
    out = np.full((3, len(labels), s), np.nan)
    for i, lab in enumerate(labels):
        try:
            mode = sweep.mode(lab)
        except KeyError:
            continue
        roots = mode.eigenvalues[:, None] if mode.partner is None else np.stack([mode.eigenvalues, mode.partner], 1)
        out[0, i], out[1, i], out[2, i] = _root_summary(roots)
    return out[0], out[1], out[2]


def tracked_curves(models: Sequence[Model | None], speeds_mps: np.ndarray, labels: Sequence[str]) -> ModeCurves:
    """Mode curves by one tracked :func:`eigen_sweep` per model (``None``: an invalid point, all NaN).

    Critical speeds are the sweep's own (every root crossing of a selected label).
    """
    v = np.asarray(speeds_mps, float)
    labels = tuple(labels)
    n = len(models)
    arr = np.full((3, n, len(labels), v.size), np.nan)
    crossings: list[tuple[Crossing, ...]] = []
    for k, model in enumerate(models):
        if model is None:
            crossings.append(())
            continue
        sweep = eigen_sweep(model, v)
        arr[0, k], arr[1, k], arr[2, k] = sweep_curves(sweep, labels)
        seen = set()
        cs = []
        for c in sweep.critical_speeds:
            key = (c.label, round(c.speed_mps, 9), c.direction)
            if c.label in labels and key not in seen:
                seen.add(key)
                cs.append(Crossing(c.label, float(c.speed_mps), c.direction))
        crossings.append(tuple(cs))
    return ModeCurves(labels, v, arr[0], arr[1], arr[2], tuple(crossings))


#: A root is matched by its eigenvalue alone when it is nearer the reference branch than every other
#: root by this factor; otherwise (close roots, a pair splitting, a root near the structural zeros)
#: eigenvectors decide.
VALUE_MATCH_RATIO = 0.5


def match_to_reference(lam: np.ndarray, vecs: np.ndarray, ref_lam: np.ndarray, ref_vecs: np.ndarray) -> np.ndarray:
    """Reorder roots so that column j continues reference branch j, by eigenvectors and eigenvalues.

    Parameters
    ----------
    lam : (K, n) roots; vecs : (K, n, n) unit eigenvectors (columns).
    ref_lam : (K, n) reference branches at the same speeds; ref_vecs : (K, n, n) their unit eigenvectors.

    Returns
    -------
    (K, n) roots, column j matched to reference branch j by the tracker's score
    ``|u_ref^H w| - |lambda_ref - lambda| / max|lambda_ref|`` (maximised jointly).
    """
    ref_h = np.conj(np.swapaxes(ref_vecs, 1, 2))                             # (K, n, n): u_ref^H rows
    sim = np.abs(np.matmul(ref_h, vecs))
    scale = np.maximum(np.max(np.abs(ref_lam), axis=1), 1e-12)[:, None, None]
    score = sim - np.abs(ref_lam[:, :, None] - lam[:, None, :]) / scale
    greedy = np.argmax(score, axis=2)                                        # (K, n): ref j -> root
    n = lam.shape[-1]
    ok = np.all(np.sort(greedy, axis=1) == np.arange(n), axis=1)
    for a in np.flatnonzero(~ok):
        rows, cols = scipy.optimize.linear_sum_assignment(-score[a])
        greedy[a, rows] = cols
    return np.take_along_axis(lam, greedy, axis=1)


def match_by_value(lam: np.ndarray, ref_lam: np.ndarray, columns: Sequence[int]) -> tuple[np.ndarray, np.ndarray]:
    """Match the reference branches ``columns`` to roots by eigenvalue distance alone.

    ``lam`` (N, s, n), ``ref_lam`` (s, n). Returns the matched roots (N, s, len(columns)) and a
    mask (N, s) of the (point, speed) pairs where that is ambiguous: a root not nearer than
    :data:`VALUE_MATCH_RATIO` times the next one, or two branches taking the same root.
    """
    cols = list(columns)
    d = np.abs(ref_lam[None, :, cols, None] - lam[:, :, None, :])             # (N, s, c, n)
    # the structural zero roots (free lateral position and heading) are no selected mode's root
    mag = np.abs(lam)
    zero = mag <= ZERO_EIGENVALUE_RTOL * np.maximum(np.max(mag, axis=2, keepdims=True), 1.0)
    d = np.where(zero[:, :, None, :], np.inf, d)
    order = np.argsort(d, axis=3)
    best, second = order[..., 0], order[..., 1]
    d1 = np.take_along_axis(d, best[..., None], axis=3)[..., 0]
    d2 = np.take_along_axis(d, second[..., None], axis=3)[..., 0]
    ambiguous = np.any(d1 > VALUE_MATCH_RATIO * d2, axis=2)
    srt = np.sort(best, axis=2)
    ambiguous |= np.any(srt[..., 1:] == srt[..., :-1], axis=2)
    return np.take_along_axis(lam, best, axis=2), ambiguous


def _state_stack(models: Sequence[Model], v: np.ndarray) -> np.ndarray:
    return np.stack([m.state_matrices(v)[0] for m in models])


def batched_curves(models: Sequence[Model | None], speeds_mps: np.ndarray, labels: Sequence[str],
                   reference: EigenSweep) -> ModeCurves:
    """Mode curves of many models by one batched eig, labels carried over from ``reference``.

    ``reference`` is a tracked sweep of a model of the same structure (same states) on
    the same speeds (``eigen_sweep(nominal, speeds_mps)``). ``None`` models are invalid
    points (all NaN).
    """
    v = np.asarray(speeds_mps, float)
    labels = tuple(labels)
    if reference.speeds_mps.shape != v.shape or not np.allclose(reference.speeds_mps, v, rtol=0, atol=1e-12):
        raise ValueError("reference: the reference sweep must be on the same speeds_mps")
    valid = [k for k, m in enumerate(models) if m is not None]
    N, L, s = len(models), len(labels), v.size
    sig = np.full((N, L, s), np.nan)
    zet, frq = np.full_like(sig, np.nan), np.full_like(sig, np.nan)
    crossings: list[tuple[Crossing, ...]] = [() for _ in range(N)]
    if not valid:
        return ModeCurves(labels, v, sig, zet, frq, tuple(crossings))
    vm = [models[k] for k in valid]
    n_states = len(reference.state_names)
    for k in valid:
        if len(models[k].state_names) != n_states:
            raise ValueError(f"models[{k}]: {len(models[k].state_names)} states, the reference has {n_states}")
    A = _state_stack(vm, v)                                                  # (M, s, n, n)
    lam = np.linalg.eigvals(A)
    branches = {m.label: m.branches for m in reference.modes}
    wanted = sorted({j for lab in labels if lab in branches for j in branches[lab]})
    matched = np.full(lam.shape, np.nan + 0j)
    if wanted:
        by_value, ambiguous = match_by_value(lam, reference.eigenvalues, wanted)
        matched[:, :, wanted] = by_value
        if ambiguous.any():
            # eigenvectors only where the eigenvalues cannot tell the roots apart
            rows, ks = np.nonzero(ambiguous)
            lam_a, vec_a = np.linalg.eig(A[rows, ks])      # unit-norm columns (LAPACK geev), as the tracker uses
            full = match_to_reference(lam_a, vec_a, reference.eigenvalues[ks], reference.eigenvectors[ks])
            matched[rows, ks] = full
    for i, lab in enumerate(labels):
        if lab not in branches:
            continue
        roots = matched[:, :, list(branches[lab])]                          # (M, s, k)
        a, b, c = _root_summary(roots)
        sig[valid, i], zet[valid, i], frq[valid, i] = a, b, c
    for row, k in enumerate(valid):
        crossings[k] = _batched_crossings(models[k], v, labels, sig[k], matched[row],
                                          [branches.get(lab, ()) for lab in labels])
    return ModeCurves(labels, v, sig, zet, frq, tuple(crossings))


def _batched_crossings(model: Model, v: np.ndarray, labels: Sequence[str], sig: np.ndarray,
                       roots: np.ndarray, branches: Sequence[Sequence[int]]) -> tuple[Crossing, ...]:
    """Sign changes of each label's sigma on the grid, refined inside the bracket (regula falsi, Illinois)."""
    found = []
    for i, lab in enumerate(labels):
        r = sig[i]
        if not branches[i] or not np.all(np.isfinite(r)):
            continue
        ks = np.flatnonzero(np.sign(r[:-1]) * np.sign(r[1:]) < 0)
        for k in ks:
            # the crossing root: the branch holding the max at the higher-real-part end
            cols = list(branches[i])
            la, lb = roots[k, cols], roots[k + 1, cols]
            j = int(np.argmax(np.maximum(la.real, lb.real)))
            found.append((lab, k, la[j], lb[j], r[k] < 0))
    if not found:
        return ()
    va = np.array([v[f[1]] for f in found]); vb = np.array([v[f[1] + 1] for f in found])
    ra = np.array([f[2].real for f in found]); rb = np.array([f[3].real for f in found])
    za, zb = np.array([f[2] for f in found]), np.array([f[3] for f in found])
    side = np.zeros(len(found), int)
    prev = None
    for _ in range(REFINE_STEPS):
        vm = (va * rb - vb * ra) / (rb - ra)
        vm = np.clip(vm, np.minimum(va, vb), np.maximum(va, vb))
        lam = np.linalg.eigvals(model.state_matrices(vm)[0])                 # (c, n)
        t = (vm - va) / np.where(vb != va, vb - va, 1.0)
        guess = za + t * (zb - za)
        dist = np.minimum(np.abs(lam - guess[:, None]), np.abs(lam - np.conj(guess)[:, None]))
        # structural zero roots (free lateral position, heading) sit at 0: never the crossing root
        dist[np.abs(lam) <= 1e-12 * np.maximum(np.max(np.abs(lam), axis=1, keepdims=True), 1.0)] = np.inf
        z = lam[np.arange(len(found)), np.argmin(dist, axis=1)]
        rm = z.real
        left = np.sign(rm) == np.sign(ra)
        # Illinois: halve the retained end's value when the same end is kept twice
        va, ra, za = np.where(left, vm, va), np.where(left, rm, ra), np.where(left, z, za)
        vb, rb, zb = np.where(left, vb, vm), np.where(left, rb, rm), np.where(left, zb, z)
        ra = np.where(~left & (side == -1), ra / 2, ra)
        rb = np.where(left & (side == 1), rb / 2, rb)
        side = np.where(left, 1, -1)
        if prev is not None and np.all(np.abs(vm - prev) <= REFINE_TOL_MPS):
            break
        prev = vm
    vc = (va * rb - vb * ra) / (rb - ra)
    out = [Crossing(f[0], float(c), "destabilising" if f[4] else "stabilising") for f, c in zip(found, vc)]
    return tuple(sorted(out, key=lambda c: c.speed_mps))


def stable_bands(speeds_mps: np.ndarray, sigma: np.ndarray, crossings: Sequence[Crossing],
                 labels: Sequence[str]) -> tuple[tuple[float, float], ...]:
    """Speed intervals [m/s] where every selected mode's largest real part is negative.

    ``sigma`` is (L, s) for ``labels``. The band edges inside the grid are the crossings
    of the selected labels (the nearest one inside the bracket where the combined sign
    changes), otherwise linear interpolation; a band touching the grid's ends ends there.
    A label with NaN (absent mode) counts as unstable.
    """
    v = np.asarray(speeds_mps, float)
    worst = np.max(np.where(np.isfinite(sigma), sigma, np.inf), axis=0)
    stable = worst < 0
    bands = []
    k = 0
    crossing_speeds = np.array([c.speed_mps for c in crossings if c.label in labels])

    def edge(i: int) -> float:                                                # between v[i] and v[i+1]
        lo, hi = v[i], v[i + 1]
        a, b = worst[i], worst[i + 1]
        guess = lo + (hi - lo) * a / (a - b) if np.isfinite(a) and np.isfinite(b) and a != b else 0.5 * (lo + hi)
        inside = crossing_speeds[(crossing_speeds >= lo) & (crossing_speeds <= hi)] if crossing_speeds.size else ()
        if len(inside):
            return float(inside[int(np.argmin(np.abs(np.asarray(inside) - guess)))])
        return float(guess)

    while k < v.size:
        if not stable[k]:
            k += 1
            continue
        start = v[k] if k == 0 else edge(k - 1)
        j = k
        while j + 1 < v.size and stable[j + 1]:
            j += 1
        end = v[j] if j == v.size - 1 else edge(j)
        bands.append((float(start), float(end)))
        k = j + 1
    return tuple(bands)
