"""Eigen-analysis over forward speed: root loci, tracked and labelled modes,
critical speeds, decay-rate curves and mode shapes (Amati 2011 Sect. 5,
Figs 13, 14, 16).

Convention: an eigenvalue ``lambda = sigma + j omega`` of the first-order
state matrix; ``real_part_per_s = sigma`` (positive = unstable, the paper's
Fig. 16 'decay rate' axis), ``frequency_hz = |omega| / 2 pi``, damping ratio
``zeta = -sigma / |lambda|``.

Algorithm
---------
1. Internal grid: the user's speeds, the model's label reference speeds and, where the
   user's grid is coarser than ``TRACKING_MAX_STEP_MPS`` (1 m/s), multiples of that
   step. All state matrices are built at once and decomposed by one batched LAPACK call
   (``numpy.linalg.eig`` on an (s, n, n) stack).
2. Tracking: eigenvectors (unit 2-norm) of neighbouring speeds are matched by
   maximising ``|u_i^H w_j| - |lambda_i - lambda_j| / scale`` (a linear sum
   assignment; vectorised, with the Hungarian solve only where the greedy match
   is not a permutation). A step is bisected (up to ``TRACKING_MAX_REFINE`` levels,
   locally) where the match is doubtful: low eigenvector similarity, a root matched
   far beyond its nearest neighbour, a match that breaks the conjugate structure
   in a way no split does (a pair member turning real while its conjugate stays
   complex), or roots changing kind (a pair splitting into two real roots, two real
   roots merging), so that a pair is not continued across a split on another pair. A
   clean split (the only doubt, the match consistent) is refined
   ``TRACKING_CLEAN_SPLIT_REFINE`` levels; a step holding a split and a merge at once
   goes on to ``TRACKING_MAX_SPLIT_REFINE`` levels, until they are apart. Degenerate clusters (e.g. the two zero eigenvalues of the free lateral
   position and heading) are rotated onto the previous speed's vectors first.
   Tracking follows eigenvector continuity, not frequency order, so modes that cross
   in frequency keep their identity.
3. Splits: where a conjugate pair becomes two real roots (or the reverse) neither
   similarity nor distance can tell the members apart, so the choice is fixed by the
   roots alone: the member with Im > 0 continues into the larger real root.
4. Modes: branches are paired into conjugate pairs (a *mode*), the partner of a
   branch being the one it is conjugate with at the most label reference speeds (so
   the pairing does not depend on the user's grid); a branch never complex there is a
   mode by itself. Each root belongs to exactly one mode at every speed. The
   representative per speed is the member with Im > 0 of the mode's own pair, the
   larger of two real roots, and otherwise (one member paired with a root of another
   mode, e.g. the TTW's capsize and weave at low speed) the member that continues the
   neighbouring speeds' representative: two labels then hold the two members of one
   pair, and one of them is shown in the lower half plane.
5. Labels (rule, applied to shape features averaged over a fixed reference
   grid of the model, ``LABEL_REFERENCE_SPEEDS_MPS``, tracked together with
   the user's grid so that labels do not depend on the grid asked for: over
   the reference speeds where the mode is oscillatory, or all of them for real modes; the "share" of a
   state is |x_i| / sum |x_k| over the coordinates q of the eigenvector,
   lengths in metres counted like angles in radians):

   * ``neutral_<state>``: |lambda| ~ 0 at every speed (free lateral position
     and heading of the tyre models);
   * ``wobble``: when there are at least two oscillatory modes, the one with
     the largest steer share, if steer dominates roll in it (a model with a
     single oscillatory mode, like the Whipple bicycle, has a weave only);
   * ``weave``: of the remaining oscillatory modes, the one with the largest
     roll + yaw share;
   * ``capsize``: of the modes real at the highest speed, the slowest one
     (smallest |lambda| there) whose roll share exceeds its steer share;
   * ``castor``: of the remaining real modes, the one with the largest steer share;
   * anything else: named after its dominant coordinate or added state,
     e.g. ``front_slip_lagged``, with ``_2`` ... suffixes to keep names unique.

6. Critical speeds: every sign change of the real part of any tracked root (not only
   of the representatives: where a pair splits, the root that crosses is often the
   smaller real root) in [first, last user speed], refined by batched multisection and
   regula falsi on the real part of the followed root (1e-11 m/s); where that fails,
   bisection on the number of unstable roots. A crossing of a pair held by two modes
   is reported once for each.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np
import scipy.optimize

from .models.base import Model, ModeFeatures

#: Relative size below which an eigenvalue counts as zero (scaled by the largest |lambda|).
ZERO_EIGENVALUE_RTOL = 1e-9
#: |Im| below this fraction of |lambda| (or absolute 1e-9 1/s) counts as a real root.
REAL_ROOT_RTOL = 1e-7


@dataclass(frozen=True)
class Mode:
    """One tracked mode over the speed grid.

    Attributes
    ----------
    label : mode name (see module docstring).
    eigenvalues : (s,) complex, representative root per speed [1/s]: the member with
        Im > 0 of the mode's own pair, else the larger of its two real roots; where one
        member is paired with another mode's root, the member that continues the
        trajectory (then possibly Im < 0; its conjugate is held by the other mode).
        Continuous in speed; no two modes hold the same root.
    partner : (s,) the mode's other root (the conjugate, or the second real root where
        the pair has split), or None for a one-root mode.
    shapes : (s, n) complex eigenvector of the representative root, normalised
        (steer component = 1 where it is not negligible, else the largest component = 1).
    """

    label: str
    eigenvalues: np.ndarray
    partner: np.ndarray | None
    shapes: np.ndarray
    #: Columns of :attr:`EigenSweep.eigenvalues` that make up this mode.
    branches: tuple[int, ...] = ()

    @property
    def real_part_per_s(self) -> np.ndarray:
        return self.eigenvalues.real

    @property
    def frequency_hz(self) -> np.ndarray:
        return np.abs(self.eigenvalues.imag) / (2 * np.pi)

    @property
    def damping_ratio(self) -> np.ndarray:
        mag = np.abs(self.eigenvalues)
        with np.errstate(invalid="ignore", divide="ignore"):
            z = np.where(mag > 0, -self.eigenvalues.real / mag, np.nan)
        return z

    @property
    def oscillatory(self) -> np.ndarray:
        """(s,) bool: complex pair at that speed."""
        return np.abs(self.eigenvalues.imag) > _real_tol(self.eigenvalues)


@dataclass(frozen=True)
class CriticalSpeed:
    """A zero crossing of the real part of a root held by the mode ``label``.

    ``speed_mps`` [m/s]; ``frequency_hz`` = |Im lambda| / 2 pi at the crossing (0 for a
    real root); ``direction`` is 'destabilising' when the real part goes from negative
    to positive with increasing speed, else 'stabilising'.
    """

    label: str
    speed_mps: float
    frequency_hz: float
    direction: str


@dataclass(frozen=True)
class ModeShape:
    """Eigenvalue and normalised shape (state name -> complex) of one mode at one speed."""

    label: str
    eigenvalue: complex
    frequency_hz: float
    damping_ratio: float
    shape: dict[str, complex]


@dataclass(frozen=True)
class EigenSweep:
    """Result of :func:`eigen_sweep`.

    Attributes
    ----------
    model_name : registry name of the model.
    speeds_mps : (s,) forward speeds [m/s].
    state_names : names of the n states.
    eigenvalues : (s, n) tracked branches [1/s] (column j is one branch).
    eigenvectors : (s, n, n) unit eigenvectors, ``eigenvectors[k, :, j]`` for branch j.
    modes : the labelled modes (conjugate pairs merged).
    critical_speeds : zero crossings of the real part of every root (either member of a
        pair, a real root, or a root just after a split), by speed.
    quasi_static_trusted : (s,) bool, False where the model's quasi-static
        tyre-lag expansion is outside its validity (lag parameter > 0.5).
    lag_parameter : (s,) max over modes of ``|lambda| sigma / V`` (NaN if the model has none).
    """

    model_name: str
    speeds_mps: np.ndarray
    state_names: tuple[str, ...]
    eigenvalues: np.ndarray
    eigenvectors: np.ndarray
    modes: tuple[Mode, ...]
    critical_speeds: tuple[CriticalSpeed, ...]
    quasi_static_trusted: np.ndarray
    lag_parameter: np.ndarray

    @property
    def labels(self) -> tuple[str, ...]:
        return tuple(m.label for m in self.modes)

    def mode(self, label: str) -> Mode:
        for m in self.modes:
            if m.label == label:
                return m
        raise KeyError(f"no mode labelled {label!r}; modes are {self.labels}")

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly summary (complex numbers as {re, im})."""
        def cplx(z):
            return [{"re": float(v.real), "im": float(v.imag)} for v in np.atleast_1d(z)]
        return {
            "model": self.model_name,
            "speeds_mps": self.speeds_mps.tolist(),
            "modes": [{"label": m.label, "eigenvalues": cplx(m.eigenvalues),
                       "partner": None if m.partner is None else cplx(m.partner),
                       "frequency_hz": m.frequency_hz.tolist(),
                       "damping_ratio": [None if not np.isfinite(z) else float(z) for z in m.damping_ratio],
                       "real_part_per_s": m.real_part_per_s.tolist()} for m in self.modes],
            "critical_speeds": [{"label": c.label, "speed_mps": c.speed_mps, "frequency_hz": c.frequency_hz,
                                 "direction": c.direction} for c in self.critical_speeds],
            "quasi_static_trusted": self.quasi_static_trusted.tolist(),
        }


def _real_tol(lam: np.ndarray) -> np.ndarray:
    return np.maximum(REAL_ROOT_RTOL * np.abs(lam), 1e-9)


# -- tracking ---------------------------------------------------------------------

def _similarity(u: np.ndarray) -> np.ndarray:
    """|u_i(k)^H u_j(k+1)| for unit eigenvectors u of shape (s, n, n): (s-1, n, n)."""
    return np.abs(np.matmul(np.conj(np.swapaxes(u[:-1], 1, 2)), u[1:]))


def _normalise_columns(vecs: np.ndarray) -> np.ndarray:
    norms = np.linalg.norm(vecs, axis=-2, keepdims=True)
    return vecs / np.where(norms > 0, norms, 1.0)


def _align_degenerate(prev_vecs: np.ndarray, lam: np.ndarray, vecs: np.ndarray, scale: float) -> np.ndarray:
    """Rotate eigenvectors of numerically repeated eigenvalues onto the previous ones."""
    n = lam.size
    tol = 1e-8 * max(scale, 1.0)
    used = np.zeros(n, bool)
    out = vecs
    for i in range(n):
        if used[i]:
            continue
        cluster = np.flatnonzero(np.abs(lam - lam[i]) < tol)
        used[cluster] = True
        if cluster.size < 2:
            continue
        W = vecs[:, cluster]                  # basis of the invariant subspace
        # Project previous vectors onto span(W), pick the best-matching combinations.
        coeffs = np.linalg.lstsq(W, prev_vecs, rcond=None)[0]   # (c, n)
        strength = np.linalg.norm(W @ coeffs, axis=0)
        best = np.argsort(-strength)[: cluster.size]
        Q, _ = np.linalg.qr(W @ coeffs[:, best])
        out = out.copy() if out is vecs else out
        out[:, cluster] = Q
    return out


def _track(lam: np.ndarray, vecs: np.ndarray, sim: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Reorder eigenpairs (s, n), (s, n, n) so that column j is a continuous branch.

    ``vecs`` must have unit columns; ``sim`` is :func:`_similarity` of them if known.
    """
    s, n = lam.shape
    scale = float(np.max(np.abs(lam))) if lam.size else 1.0
    scale = scale if scale > 0 else 1.0
    # Degenerate clusters: only worth the cost where they exist.
    order = np.empty((s, n), dtype=int)
    order[0] = np.arange(n)
    diffs = np.abs(lam[:, :, None] - lam[:, None, :])
    np.einsum("kii->ki", diffs)[...] = np.inf
    in_cluster = np.any(diffs < 1e-8 * max(scale, 1.0), axis=2)                # (s, n)
    if sim is None:
        sim = _similarity(vecs)                                                # (s-1, n, n)
    if in_cluster[1:].any():
        # Only where the basis eig chose for a cluster differs from the previous one.
        q = sim.max(axis=1)                                                    # (s-1, n) per new root
        fix = np.flatnonzero(np.any(in_cluster[1:] & (q < 0.99), axis=1)) + 1
        for k in fix:
            vecs[k] = _align_degenerate(vecs[k - 1], lam[k], vecs[k], scale)
        if fix.size:
            steps = np.union1d(fix - 1, fix[fix < s - 1])                        # steps next to a fixed speed
            sim = sim.copy()
            sim[steps] = np.abs(np.matmul(np.conj(np.swapaxes(vecs[steps], 1, 2)), vecs[steps + 1]))
    step = np.abs(lam[:-1, :, None] - lam[1:, None, :])
    local_scale = np.maximum(np.max(np.abs(lam[1:]), axis=1), 1e-12)[:, None, None]
    score = sim - step / local_scale
    greedy = np.argmax(score, axis=2)                                          # raw k-1 -> raw k
    ok = np.all(np.sort(greedy, axis=1) == np.arange(n), axis=1)
    perm = greedy
    for k in np.flatnonzero(~ok):
        rows, cols = scipy.optimize.linear_sum_assignment(-score[k])
        perm[k, rows] = cols
    for k in range(1, s):
        order[k] = perm[k - 1][order[k - 1]]
    idx = np.arange(s)[:, None]
    return lam[idx, order], np.take_along_axis(vecs, order[:, None, :], axis=2)


def _canonical_splits(lam: np.ndarray, vecs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Fix which root continues which member of a pair at a complex-to-real split.

    Where a conjugate pair becomes two real roots (or two real roots meet and become a
    pair) between two grid speeds, neither eigenvector similarity nor distance can tell
    the members apart: for a real vector u, ``|w^H u| = |conj(w)^H u|`` and for a real root
    r, ``|z - r| = |conj(z) - r|``, so the tracker's choice is arbitrary and may change with
    the grid. This rule depends on the roots only: the member with Im > 0 continues into the
    larger real root (both directions). The tails of the two branches are swapped from the
    speed after the split where the tracker chose the other way.
    """
    lam, vecs = lam.copy(), vecs.copy()
    real = np.abs(lam.imag) <= _real_tol(lam)
    s, n = lam.shape
    for k in np.flatnonzero(np.any(real[:-1] != real[1:], axis=1)):
        for side, other in ((k, k + 1), (k + 1, k)):        # exit split, entry split
            for j in np.flatnonzero(~real[side] & (lam[side].imag > 0) & real[other]):
                d = np.abs(lam[side] - np.conj(lam[side, j]))
                d[j] = np.inf
                i = int(np.argmin(d))
                if not (real[other, i] and d[i] <= 1e-6 * abs(lam[side, j]) + 1e-9):
                    continue
                if lam[other, j].real >= lam[other, i].real:
                    continue
                cols = [j, i]
                lam[k + 1:, cols] = lam[k + 1:, cols[::-1]]
                vecs[k + 1:, :, cols] = vecs[k + 1:, :, cols[::-1]]
                real[k + 1:, cols] = real[k + 1:, cols[::-1]]
    return lam, vecs


# -- pairing and labels -------------------------------------------------------------

def _pair_branches(lam: np.ndarray, rows: np.ndarray | None = None) -> list[tuple[int, int | None]]:
    """Pair branches that are complex conjugates of each other at the most speeds.

    Counted over ``rows`` (the model's fixed label reference speeds) so that the pairing
    does not depend on the grid asked for. A branch can be the conjugate of different
    branches in different speed ranges (a pair splits into two real roots which re-combine
    with other partners, e.g. capsize and weave of the TTW below 20 km/h); the partner is
    the branch it is conjugate with most often.
    """
    sel = lam if rows is None else lam[rows]
    s, n = sel.shape
    tol = np.maximum(1e-6 * np.abs(sel), 1e-9)
    cplx = np.abs(sel.imag) > _real_tol(sel)
    conj_match = (np.abs(sel[:, None, :] - sel[:, :, None].conj()) < tol[:, :, None]) & cplx[:, :, None]
    counts = conj_match.sum(axis=0).astype(float)          # counts[j, i]
    np.fill_diagonal(counts, 0)
    counts = np.minimum(counts, counts.T)
    pairs: list[tuple[int, int | None]] = []
    free = set(range(n))
    for flat in np.argsort(-counts, axis=None, kind="stable"):
        j, i = divmod(int(flat), n)
        if counts[j, i] <= 0:
            break
        if j in free and i in free:
            free -= {j, i}
            pairs.append((j, i))
    pairs.extend((j, None) for j in sorted(free))
    return sorted(pairs)


def _representative_member(lam_j: np.ndarray, lam_i: np.ndarray) -> np.ndarray:
    """(s,) bool, True where branch j (else i) represents a two-branch mode.

    * the two are a conjugate pair: the member with Im > 0;
    * both real: the larger (continuous where a pair splits: both equal there);
    * otherwise one of them is paired with a root of another mode, which holds the
      conjugate: the member is kept from the neighbouring speeds (the branch the
      representative continues on), so that two labels never hold one root and the
      representative never jumps; it may then lie in the lower half plane.
    """
    rj, ri = np.abs(lam_j.imag) <= _real_tol(lam_j), np.abs(lam_i.imag) <= _real_tol(lam_i)
    mutual = ~rj & ~ri & (np.abs(lam_j - lam_i.conj()) <= np.maximum(1e-6 * np.abs(lam_j), 1e-9))
    choice = np.full(lam_j.shape, -1)
    choice[mutual] = np.where(lam_j.imag[mutual] > 0, 0, 1)
    both = rj & ri
    choice[both] = np.where(lam_j.real[both] >= lam_i.real[both], 0, 1)
    und = choice < 0
    if und.all():
        return np.ones(lam_j.shape, bool)
    if und.any():
        s = lam_j.size
        edges = np.flatnonzero(np.diff(np.concatenate([[0], und.astype(int), [0]])))
        members = np.stack([lam_j, lam_i])
        for a, b in zip(edges[::2], edges[1::2]):             # run [a, b) undecided
            left = int(choice[a - 1]) if a > 0 else None
            right = int(choice[b]) if b < s else None
            if left is None or right is None or left == right:
                pick = right if left is None else left
            else:   # continuing either side jumps at the other end: take the smaller jump
                jump_l = abs(members[left, b - 1] - members[right, b])
                jump_r = abs(members[right, a] - members[left, a - 1])
                pick = left if jump_l <= jump_r else right
            choice[a:b] = pick
    return choice == 0


def _normalise_shapes(vecs: np.ndarray, steer_index: int) -> np.ndarray:
    """(s, n) eigenvectors scaled so that steer = 1 (or, where steer is
    negligible, the largest component = 1): phases are relative to steer."""
    mag = np.abs(vecs)
    big = np.argmax(mag, axis=1)
    use_steer = mag[:, steer_index] > 1e-6 * mag.max(axis=1)
    ref_idx = np.where(use_steer, steer_index, big)
    ref = vecs[np.arange(vecs.shape[0]), ref_idx]
    ref = np.where(ref == 0, 1.0, ref)
    return vecs / ref[:, None]


def _shares(vec: np.ndarray, nq: int, extra: Sequence[int]) -> np.ndarray:
    idx = list(range(nq)) + list(extra)
    mag = np.abs(vec[..., idx])
    tot = mag.sum(axis=-1, keepdims=True)
    return mag / np.where(tot > 0, tot, 1.0)


def _label_modes(model: Model, speeds: np.ndarray, raw_modes: list[dict]) -> list[str]:
    names = model.state_names
    qnames = model.all_dof_names
    nq = len(qnames)
    extra_idx = [names.index(x) for x in model.extra_state_names]
    coord_names = list(qnames) + list(model.extra_state_names)
    steer = coord_names.index(model.steer_dof)
    roll = coord_names.index(model.roll_dof)
    yaw = coord_names.index("psi") if "psi" in coord_names else None
    scale = max(max(float(np.max(np.abs(m["lam"]))) for m in raw_modes), 1e-12)
    feats = []
    for m in raw_modes:
        lam, vec = m["lam"], m["vec"]
        osc = np.abs(lam.imag) > _real_tol(lam)
        sel = osc if osc.any() else np.ones_like(osc)
        sh = _shares(vec[sel], nq, extra_idx).mean(axis=0)
        # A mode moving the coordinates is classified by them (first-order states such as
        # lagged tyre slips ride along); only a mode with hardly any motion is named after them.
        q_part = sh[:nq].sum()
        if extra_idx and q_part > 0.05:
            sh = np.concatenate([sh[:nq] / q_part, np.zeros(len(extra_idx))])
        feats.append({
            "zero": bool(np.all(np.abs(lam) < ZERO_EIGENVALUE_RTOL * scale + 1e-12)),
            "osc": bool(osc.mean() > 0.2),
            "osc_at_top": bool(osc[-1]),
            "steer": sh[steer], "roll": sh[roll] + 0.0, "yaw": 0.0 if yaw is None else sh[yaw],
            "dominant": coord_names[int(np.argmax(sh))],
            "abs_top": float(abs(lam[-1])),
            "shares": dict(zip(coord_names, (float(x) for x in sh))),
        })
    # The model's own labels first (Model.label_modes); the generic rule labels the rest.
    features = [ModeFeatures(eigenvalues=m["lam"].copy(), speeds_mps=np.asarray(speeds, dtype=float).copy(),
                             oscillatory=f["osc"], oscillatory_at_top=f["osc_at_top"], zero=f["zero"],
                             shares=f["shares"]) for m, f in zip(raw_modes, feats)]
    own = model.label_modes(features)
    labels: list[str | None] = list(own) if own is not None else [None] * len(raw_modes)
    if len(labels) != len(raw_modes):
        raise ValueError(f"{model.name}.label_modes returned {len(labels)} labels for {len(raw_modes)} modes")
    taken = {lab for lab in labels if lab is not None}
    for i, f in enumerate(feats):
        if f["zero"] and labels[i] is None:
            labels[i] = f"neutral_{f['dominant']}"
    osc = [i for i, f in enumerate(feats) if labels[i] is None and f["osc"]]
    base_dofs = set(model.dof_names)
    # Only modes dominated by the base coordinates compete for weave/wobble.
    osc_base = [i for i in osc if feats[i]["dominant"] in base_dofs]
    if len(osc_base) >= 2 and "wobble" not in taken:
        wob = max(osc_base, key=lambda i: feats[i]["steer"])
        if feats[wob]["steer"] > feats[wob]["roll"]:
            labels[wob] = "wobble"
    if osc_base and "weave" not in taken:
        rest = [i for i in osc_base if labels[i] is None]
        if rest:
            wea = max(rest, key=lambda i: feats[i]["roll"] + feats[i]["yaw"])
            labels[wea] = "weave"
    real_top = [i for i, f in enumerate(feats) if labels[i] is None and not f["osc_at_top"]
                and feats[i]["dominant"] in base_dofs]
    cands = [i for i in real_top if feats[i]["roll"] > feats[i]["steer"]]
    if cands and "capsize" not in taken:
        labels[min(cands, key=lambda i: feats[i]["abs_top"])] = "capsize"
    rest = [i for i in real_top if labels[i] is None and feats[i]["steer"] >= feats[i]["roll"]]
    if rest and "castor" not in taken:
        labels[max(rest, key=lambda i: feats[i]["steer"])] = "castor"
    used: dict[str, int] = {}
    out = []
    for i, lab in enumerate(labels):
        if lab is None:
            lab = feats[i]["dominant"] + ("_oscillation" if feats[i]["osc"] else "_mode")
        if lab in used:
            used[lab] += 1
            lab = f"{lab}_{used[lab]}"
        else:
            used[lab] = 1
        out.append(lab)
    return out


# -- critical speeds ------------------------------------------------------------------

def _non_structural(ev: np.ndarray) -> np.ndarray:
    """Mask of the roots that are not structurally zero (free lateral position, heading)."""
    return np.abs(ev) > ZERO_EIGENVALUE_RTOL * max(float(np.max(np.abs(ev), initial=0.0)), 1.0)


def _unstable_count(model: Model, v: float) -> int:
    """Number of roots with a positive real part at speed ``v`` (structural zeros left out)."""
    A, _ = model.state_matrices([v])
    ev = np.linalg.eigvals(A[0])
    return int(np.sum((ev.real > 0) & _non_structural(ev)))


#: Root finding of critical speeds: levels of multisection, points per level.
CROSSING_LEVELS, CROSSING_POINTS = 5, 8


def _bisect_count(model: Model, va: float, vb: float) -> tuple[float, complex] | None:
    """Speed in [va, vb] where the number of unstable roots changes (no tracking), or None."""
    na, nb = _unstable_count(model, va), _unstable_count(model, vb)
    if na == nb:
        return None
    lo, hi = va, vb
    while hi - lo > 1e-11:
        mid = 0.5 * (lo + hi)
        if _unstable_count(model, mid) == na:
            lo = mid
        else:
            hi = mid
    vc = 0.5 * (lo + hi)
    A, _ = model.state_matrices([vc])
    ev = np.linalg.eigvals(A[0])
    ev = ev[_non_structural(ev)]
    return float(vc), complex(ev[int(np.argmin(np.abs(ev.real)))])


def _refine_crossings(model: Model, va: np.ndarray, vb: np.ndarray, la: np.ndarray, lb: np.ndarray,
                      ua: np.ndarray, ub: np.ndarray) -> list[tuple[float, complex] | None]:
    """Speeds where tracked roots cross Re = 0, one per bracket [va[i], vb[i]].

    The root is followed inside each bracket by its predicted position (linear in V between
    the bracket's ends, compared modulo conjugation, so that a pair and the real roots it
    splits into are told apart) and by eigenvector similarity to the ends (which keeps the
    structural zero roots out). All brackets are solved together: ``CROSSING_LEVELS``
    levels of ``CROSSING_POINTS``-section (one batched eig per level) narrow each bracket by
    9**5, then regula falsi ends at ~1e-11 m/s. A bracket whose followed root loses its
    sign change, or ends away from Re = 0, falls back to bisection on the number of
    unstable roots. Entries are (speed [m/s], root at that speed) or None.
    """
    va, vb, la, lb = (np.array(x, dtype=t) for x, t in ((va, float), (vb, float), (la, complex), (lb, complex)))
    ua, ub = np.array(ua), np.array(ub)
    nb, n = ua.shape
    ok = np.ones(nb, bool)
    m = CROSSING_POINTS

    def select(speeds, la, lb, va, vb, ua, ub):            # speeds (nb, k)
        A, _ = model.state_matrices(speeds.ravel())
        ev, W = np.linalg.eig(A)
        k = speeds.shape[1]
        ev = ev.reshape(nb, k, n)
        W = _normalise_columns(W).reshape(nb, k, n, n)
        t = (speeds - va[:, None]) / (vb - va)[:, None]
        guess = la[:, None] + t * (lb - la)[:, None]
        span = np.abs(lb - la) + 1e-9 * np.maximum(np.maximum(np.abs(la), np.abs(lb)), 1.0)
        dist = (np.abs(ev.real - guess.real[..., None]) + np.abs(np.abs(ev.imag) - np.abs(guess.imag)[..., None]))
        dist = dist / span[:, None, None]
        u = np.where((t < 0.5)[..., None], ua[:, None, :], ub[:, None, :])           # (nb, k, n)
        sim = np.maximum(np.abs(np.einsum("bkij,bki->bkj", W.conj(), u)),
                         np.abs(np.einsum("bkij,bki->bkj", W, u)))
        pick = np.argmax(sim - dist, axis=2)
        z = np.take_along_axis(ev, pick[..., None], axis=2)[..., 0]
        w = np.take_along_axis(W, pick[:, :, None, None], axis=3)[..., 0]
        return z, w

    frac = np.arange(1, m + 1) / (m + 1)
    rows = np.arange(nb)
    for _ in range(CROSSING_LEVELS):
        pts = va[:, None] + (vb - va)[:, None] * frac[None, :]
        z, w = select(pts, la, lb, va, vb, ua, ub)
        nodes = np.concatenate([va[:, None], pts, vb[:, None]], axis=1)
        vals = np.concatenate([la[:, None], z, lb[:, None]], axis=1)
        vecs = np.concatenate([ua[:, None], w, ub[:, None]], axis=1)
        pos = vals.real > 0
        change = pos[:, :-1] != pos[:, 1:]
        ok &= change.any(axis=1)
        i = np.argmax(change, axis=1)
        va, vb = nodes[rows, i], nodes[rows, i + 1]
        la, lb = vals[rows, i], vals[rows, i + 1]
        ua, ub = vecs[rows, i], vecs[rows, i + 1]
    fa, fb = la.real, lb.real
    denom = np.where(fb != fa, fb - fa, 1.0)
    vc = np.clip(va - fa * (vb - va) / denom, va, vb)
    zc, _ = select(vc[:, None], la, lb, va, vb, ua, ub)
    zc = zc[:, 0]
    ok &= np.abs(zc.real) <= 1e-6 * (1.0 + np.abs(la) + np.abs(lb))
    out: list[tuple[float, complex] | None] = []
    for b in range(nb):
        out.append((float(vc[b]), complex(zc[b])) if ok[b] else None)
    return out


def _critical_speeds(model: Model, grid: np.ndarray, lam: np.ndarray, vecs: np.ndarray,
                     modes: Sequence[tuple[str, tuple[int, ...]]], lo: float, hi: float) -> list[CriticalSpeed]:
    """Every sign change of a root's real part in [lo, hi], refined to ~1e-11 m/s.

    Works on the tracked *branches* (single roots) of the internal grid, not on the modes'
    representatives: a crossing is found whether it is one branch of a pair, a real root, or a
    root that crosses just after a complex pair split into two real roots. Each mode holding a
    crossing root reports it once (a pair crossing is one critical speed; a pair whose two
    members belong to two modes gives one critical speed for each).
    """
    inside = np.flatnonzero((grid >= lo) & (grid <= hi))
    if inside.size < 2:
        return []
    g, L, U = grid[inside], lam[inside], vecs[inside]
    cands: list[tuple[str, int, int]] = []
    for label, branches in modes:
        if label.startswith("neutral_"):
            continue
        done: set[tuple[int, complex]] = set()
        for j in branches:
            pos = L[:, j].real > 0
            for k in np.flatnonzero(pos[:-1] != pos[1:]):
                # the conjugate branch of a pair crosses in the same bracket: solve once
                key = (int(k), complex(L[k, j].real, abs(L[k, j].imag)))
                if key not in done:
                    done.add(key)
                    cands.append((label, int(k), int(j)))
    if not cands:
        return []
    ks = np.array([c[1] for c in cands]); js = np.array([c[2] for c in cands])
    sols = _refine_crossings(model, g[ks], g[ks + 1], L[ks, js], L[ks + 1, js], U[ks, :, js], U[ks + 1, :, js])
    out: list[CriticalSpeed] = []
    for (label, k, j), sol in zip(cands, sols):
        if sol is None:
            sol = _bisect_count(model, float(g[k]), float(g[k + 1]))
            if sol is None:
                continue
        vc, lam_c = sol
        if any(c.label == label and abs(c.speed_mps - vc) < 1e-7 for c in out):
            continue
        out.append(CriticalSpeed(label, vc, float(abs(lam_c.imag) / (2 * np.pi)),
                                 "destabilising" if L[k + 1, j].real > 0 else "stabilising"))
    return sorted(out, key=lambda c: (c.speed_mps, c.label))


# -- adaptive grid for tracking ------------------------------------------------------

#: A neighbour match with eigenvector similarity below this triggers grid refinement.
TRACKING_MIN_SIMILARITY = 0.8
#: A root matched far beyond its nearest neighbour is trusted when its eigenvector overlap
#: is at least this and exceeds the nearest root's by ``TRACKING_CLEAR_MARGIN``.
TRACKING_CLEAR_SIMILARITY, TRACKING_CLEAR_MARGIN = 0.99, 0.5
#: Maximum number of bisection levels added between two user speeds.
TRACKING_MAX_REFINE = 5
#: Levels for a step whose only doubt is a clean split or merge (a pair turning into two real
#: roots, or back, with the match consistent): enough to leave one event per step.
TRACKING_CLEAN_SPLIT_REFINE = 2
#: Levels for a step holding a split and a merge together (kind (e) of :func:`_doubtful_pairs`):
#: bisected until the two events fall in different steps (at most 2**-24 of the step). The multibody
#: ``ttw16_ct46`` near 14.664 km/h has them 4.4e-6 m/s apart (the wobble pair splits, and one of its real
#: roots forms a new pair with the castor root), below the 2**-14 of a 1 km/h step that 14 levels reached;
#: there the outcome followed the rounding of the eigen-solver (tests/core/stability/test_mode_tracking.py).
#: The extra levels are spent only while the two are not apart.
TRACKING_MAX_SPLIT_REFINE = 24
#: Largest step [m/s] of the internal grid: coarser user grids are filled with multiples of
#: it. Finer steps are not filled: only doubtful steps are bisected (a blanket
#: 0.25 m/s grid cost 63 extra decompositions on the paper's 1 km/h sweep).
TRACKING_MAX_STEP_MPS = 1.0


def _fill_gaps(v: np.ndarray, step: float = TRACKING_MAX_STEP_MPS) -> np.ndarray:
    """Multiples of ``step`` inside the intervals of ``v`` longer than ``step`` (not within step/4 of a point)."""
    if v.size < 2:
        return v
    lat = np.arange(np.ceil(v[0] / step), np.floor(v[-1] / step) + 1) * step
    if lat.size == 0:
        return v
    idx = np.clip(np.searchsorted(v, lat), 1, v.size - 1)
    near = np.minimum(np.abs(lat - v[idx - 1]), np.abs(v[idx] - lat))
    return np.union1d(v, lat[near > 0.25 * step])


def _doubtful_pairs(l0: np.ndarray, l1: np.ndarray, sim: np.ndarray, with_splits: bool = False):
    """(m,) bool: steps (l0[k] -> l1[k], eigenvector similarity ``sim[k]``) whose match cannot be trusted.

    A step is doubtful when (a) some root has no neighbour with eigenvector similarity
    above ``TRACKING_MIN_SIMILARITY``; (b) a root is matched to a root more than three
    times farther than its nearest one at the next speed (roots passing close to each
    other), unless the eigenvectors settle it (overlap >= ``TRACKING_CLEAR_SIMILARITY`` with
    the match, ``TRACKING_CLEAR_MARGIN`` less with the nearest root); (c) the best match breaks the conjugate structure in a way no split does
    (a pair member turns real while its conjugate stays complex, or a pair forms from
    roots that were not both real); or (d) roots change kind inside the step (a split or a
    merge).

    With ``with_splits``, returns (doubtful, split, clean), (m,) bool each: ``split`` the
    steps of kind (e), kind changes that the change in the number of real roots does not
    explain (a split and a merge in one step), which :func:`_tracked_eig` refines up to
    ``TRACKING_MAX_SPLIT_REFINE`` levels; ``clean`` the steps doubtful by (d) only, with a
    consistent match (refined ``TRACKING_CLEAN_SPLIT_REFINE`` levels).
    """
    m, n = l0.shape
    bad = sim.max(axis=2).min(axis=1) < TRACKING_MIN_SIMILARITY
    if m == 0:
        return (bad, bad.copy(), bad.copy()) if with_splits else bad
    dist = np.abs(l0[:, :, None] - l1[:, None, :])                              # (m, n, n)
    scale = np.maximum(np.max(np.abs(l1), axis=1), 1.0)
    score = sim - dist / scale[:, None, None]
    perm = np.argmax(score, axis=2)                                             # (m, n) greedy match
    rows = np.arange(m)[:, None]
    step = dist[rows, np.arange(n)[None, :], perm]
    far = step > 3 * dist.min(axis=2) + 1e-7 * scale[:, None]
    if far.any():
        # ... unless the eigenvectors settle it: the matched root's vector overlaps by at
        # least TRACKING_CLEAR_SIMILARITY, the nearest root's by TRACKING_CLEAR_MARGIN less
        # (fast real roots of the multibody model's tyres pass each other this way)
        nearest = np.argmin(dist, axis=2)
        s_match = sim[rows, np.arange(n)[None, :], perm]
        s_near = sim[rows, np.arange(n)[None, :], nearest]
        far &= ~((s_match >= TRACKING_CLEAR_SIMILARITY) & (s_match - s_near >= TRACKING_CLEAR_MARGIN))
    bad |= np.any(far, axis=1)
    r0, r1all = np.abs(l0.imag) <= _real_tol(l0), np.abs(l1.imag) <= _real_tol(l1)
    # (d) roots change kind inside the step: the number of real roots changes (a pair splits
    # or two real roots merge) or a matched root changes kind
    count_change = np.abs(r0.sum(axis=1) - r1all.sum(axis=1))
    r1p = np.take_along_axis(r1all, perm, axis=1)
    kind_change = np.sum(r0 != r1p, axis=1)
    # (e) kind changes the count does not explain (a split and a merge in one step, which
    # cancel in the count, as the 15 mm TTW's wobble pair at 14 km/h): bracketed deeper
    split = kind_change != count_change
    other = bad.copy()                  # (a), (b); (c) is added below
    kind = np.flatnonzero(np.any(r0 != np.take_along_axis(r1all, perm, axis=1), axis=1))
    for k in kind:                      # (c), only where roots change kind (few steps)
        p, a, b = perm[k], l0[k], l1[k]
        if np.unique(p).size < n:       # as the tracker does: the assignment (the two members
            p = np.empty(n, int)        # of a pair near the axis often pick one root greedily)
            rr, cc = scipy.optimize.linear_sum_assignment(-score[k])
            p[rr] = cc
        inv = np.argsort(p)
        ra, rb = r0[k], r1all[k]

        def conj_index(z, real):
            d = np.abs(z[:, None] - z[None, :].conj())
            np.fill_diagonal(d, np.inf)
            return np.where(real, 0, np.argmin(d, axis=1))
        ca, cb = conj_index(a, ra), conj_index(b, rb)
        q = p[ca]
        # complex before: the conjugate follows, or both turn real
        ok_c = (~rb[p] & (cb[p] == q)) | (rb[p] & rb[q])
        # real before, complex after: a new pair only from two real roots
        ok_r = rb[p] | ra[inv[cb[p]]]
        if np.any(~ra & ~ok_c) or np.any(ra & ~ok_r):
            other[k] = True
    bad = other | (count_change > 0) | (kind_change > 0)
    if not with_splits:
        return bad
    # a clean split or merge: the only doubt is (d), and the match explains the count
    clean = bad & ~other & ~split
    return bad, split, clean


def _tracked_eig(model: Model, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Batched eig on the grid, refined by bisection where neighbours match poorly, tracked.

    Returns the internal grid (``v`` plus refinement points, sorted), the tracked
    eigenvalues (g, n) and unit eigenvectors (g, n, n) on it. Refinement points are
    only computed and checked locally, so their cost grows with the doubtful steps only.
    """
    A, _ = model.state_matrices(v)
    lam, vecs = np.linalg.eig(A)
    vecs = _normalise_columns(vecs)
    grid = v.copy()
    if grid.size < 2:
        return grid, lam, vecs
    sim = _similarity(vecs)
    bad = np.flatnonzero(_doubtful_pairs(lam[:-1], lam[1:], sim))
    va, vb = grid[bad], grid[bad + 1]
    la, lb, ua, ub = lam[bad], lam[bad + 1], vecs[bad], vecs[bad + 1]
    new_v, new_l, new_u = [], [], []
    for level in range(TRACKING_MAX_SPLIT_REFINE):
        if va.size == 0:
            break
        mids = 0.5 * (va + vb)
        Am, _ = model.state_matrices(mids)
        lm, um = np.linalg.eig(Am)
        um = _normalise_columns(um)
        new_v.append(mids); new_l.append(lm); new_u.append(um)
        l0, l1 = np.concatenate([la, lm]), np.concatenate([lm, lb])
        u0, u1 = np.concatenate([ua, um]), np.concatenate([um, ub])
        s01 = np.abs(np.matmul(np.conj(np.swapaxes(u0, 1, 2)), u1))
        doubt, split, clean = _doubtful_pairs(l0, l1, s01, with_splits=True)
        # a clean split is bracketed TRACKING_CLEAN_SPLIT_REFINE levels deep, other doubtful
        # steps TRACKING_MAX_REFINE, a split and a merge together TRACKING_MAX_SPLIT_REFINE
        if level + 1 >= TRACKING_CLEAN_SPLIT_REFINE:
            doubt = doubt & ~clean
        keep = np.flatnonzero(doubt if level + 1 < TRACKING_MAX_REFINE else split)
        v0, v1 = np.concatenate([va, mids]), np.concatenate([mids, vb])
        va, vb, la, lb, ua, ub = v0[keep], v1[keep], l0[keep], l1[keep], u0[keep], u1[keep]
    if new_v:
        n_old = grid.size
        grid = np.concatenate([grid] + new_v)
        lam = np.concatenate([lam] + new_l); vecs = np.concatenate([vecs] + new_u)
        o = np.argsort(grid, kind="stable")
        grid, lam, vecs = grid[o], lam[o], vecs[o]
        # similarity of the untouched neighbours is reused; only steps next to a new point are computed
        old = o < n_old
        keep = old[:-1] & old[1:]
        fresh = np.flatnonzero(~keep)
        sim_all = np.empty((grid.size - 1,) + sim.shape[1:])
        sim_all[keep] = sim[o[:-1][keep]]
        sim_all[fresh] = np.abs(np.matmul(np.conj(np.swapaxes(vecs[fresh], 1, 2)), vecs[fresh + 1]))
        sim = sim_all
    lam, vecs = _track(lam, vecs, sim)
    lam, vecs = _canonical_splits(lam, vecs)
    return grid, lam, vecs


# -- public API -------------------------------------------------------------------------

#: Speeds [m/s] on which each model's modes are labelled, whatever the user's grid: the
#: sweep is tracked on the union of both grids, so a mode keeps the label it has here.
LABEL_REFERENCE_SPEEDS_MPS: dict[str, np.ndarray] = {
    "sharp71_equivalent": np.linspace(6.0, 35.0, 16),
    "whipple_benchmark": np.linspace(0.5, 10.0, 20),
    # the paper's range 5-120 km/h every 5 km/h: on the usual km/h grids these speeds are user
    # speeds already (no extra eigen-decomposition), and the model's own label rule
    # (ttw16_labels) recomputes eigenvectors at 24 speeds, not at every user speed
    "ttw_multibody": np.arange(5.0, 120.0 + 1e-9, 5.0) / 3.6,
}


def _merge_speeds(grid: np.ndarray, extra: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Sorted union of two speed grids [m/s], points of ``extra`` within 1e-9 m/s (relative) of
    a ``grid`` point counted as that point; returns (union, index of each ``extra`` point in it)."""
    idx = np.clip(np.searchsorted(grid, extra), 1, max(grid.size - 1, 1)) if grid.size > 1 else np.zeros(extra.size, int)
    near = np.minimum(np.abs(extra - grid[idx - 1 if grid.size > 1 else idx]), np.abs(grid[idx] - extra))
    new = extra[near > 1e-9 * np.maximum(np.abs(extra), 1.0)]
    union = np.union1d(grid, new)
    pos = np.clip(np.searchsorted(union, extra), 1, max(union.size - 1, 1)) if union.size > 1 else np.zeros(extra.size, int)
    if union.size > 1:
        pos = np.where(np.abs(union[pos - 1] - extra) <= np.abs(union[pos] - extra), pos - 1, pos)
    return union, pos


def _reference_speeds(model: Model) -> np.ndarray | None:
    ref = getattr(model, "label_reference_speeds_mps", None)
    ref = ref() if callable(ref) else LABEL_REFERENCE_SPEEDS_MPS.get(model.name)
    if ref is None:
        return None
    vmin = model.min_speed_mps()
    ref = np.asarray(ref, float)
    ref = ref[ref > 1.05 * vmin] if vmin > 0 else ref[ref > 0]
    return ref if ref.size >= 4 else None


def eigen_sweep(model: Model, speeds_mps: Any, *, critical_speeds: bool = True) -> EigenSweep:
    """Eigenvalues, tracked and labelled modes and critical speeds over a speed grid.

    Parameters
    ----------
    model : any registered model (with its effects).
    speeds_mps : (s,) forward speeds [m/s], strictly increasing, at least 2 for
        tracking (a single speed is allowed: no critical speeds then).
    critical_speeds : find every zero crossing of a root's real part in
        [speeds_mps[0], speeds_mps[-1]] and refine it by root finding.

    Returns
    -------
    EigenSweep

    Notes
    -----
    The sweep is computed on an internal grid: the user's speeds, the model's label
    reference speeds and, where the user's grid is coarser than
    ``TRACKING_MAX_STEP_MPS``, multiples of that step (plus bisection points where
    neighbours match poorly). Results are returned on the user's grid. Critical
    speeds therefore do not depend on the grid (within the root finder's 1e-11 m/s),
    nor do labels.

    Examples
    --------
    >>> from ttw_core.models import build_model
    >>> from ttw_core.params.presets import get_preset
    >>> p = get_preset("meijaard2007_benchmark")
    >>> sweep = eigen_sweep(build_model(p.model, p.params), [4.0, 5.0, 6.0, 7.0])
    >>> [(c.label, round(c.speed_mps, 4)) for c in sweep.critical_speeds]
    [('weave', 4.2924), ('capsize', 6.0243)]
    """
    v = model.check_speeds(speeds_mps)
    if v.size > 1 and np.any(np.diff(v) <= 0):
        k = int(np.flatnonzero(np.diff(v) <= 0)[0]) + 1
        raise ValueError(f"speeds_mps must be strictly increasing (speeds_mps[{k}] = {v[k]} <= {v[k-1]})")
    ref = _reference_speeds(model)
    grid = _fill_gaps(v)
    if ref is not None:
        grid, _ = _merge_speeds(grid, ref)
    grid, lam, vecs = _tracked_eig(model, grid)
    user_idx = np.searchsorted(grid, v)
    ref_idx = _merge_speeds(grid, ref)[1] if ref is not None else None
    names = model.state_names
    steer_index = names.index(model.steer_dof)
    raw = []
    for j, jp in _pair_branches(lam, ref_idx):
        if jp is None:
            raw.append({"lam": lam[:, j], "vec": vecs[:, :, j], "partner": None, "branches": (j,)})
            continue
        take_j = _representative_member(lam[:, j], lam[:, jp])
        raw.append({"lam": np.where(take_j, lam[:, j], lam[:, jp]),
                    "partner": np.where(take_j, lam[:, jp], lam[:, j]),
                    "vec": np.where(take_j[:, None], vecs[:, :, j], vecs[:, :, jp]), "branches": (j, jp)})
    lab_rows = ref_idx if ref_idx is not None else user_idx
    labels = _label_modes(model, grid[lab_rows], [
        {"lam": m["lam"][lab_rows], "vec": m["vec"][lab_rows], "partner": None} for m in raw])
    crit = []
    if critical_speeds and v.size > 1:
        crit = _critical_speeds(model, grid, lam, vecs, [(lab, m["branches"]) for lab, m in zip(labels, raw)],
                                float(v[0]), float(v[-1]))
    modes = []
    for lab, m in zip(labels, raw):
        shapes = _normalise_shapes(m["vec"][user_idx], steer_index)
        partner = None if m["partner"] is None else m["partner"][user_idx]
        modes.append(Mode(lab, m["lam"][user_idx], partner, shapes, m["branches"]))
    order = {"weave": 0, "wobble": 1, "capsize": 2, "castor": 3}
    modes.sort(key=lambda m: (order.get(m.label, 4 + m.label.startswith("neutral_")), m.label))
    lam, vecs = lam[user_idx], vecs[user_idx]
    lag = np.full(v.size, np.nan)
    trusted = np.ones(v.size, bool)
    if hasattr(model, "lag_parameter") and not model.extra_state_names:
        sigma_max = float(np.max(model.parts.sigma))
        lag = np.max(np.abs(np.array([m.eigenvalues for m in modes])), axis=0) * sigma_max / v
        from .models.sharp71 import QUASI_STATIC_LAG_LIMIT
        trusted = lag <= QUASI_STATIC_LAG_LIMIT
    return EigenSweep(model.name, v, names, lam, vecs, tuple(modes), tuple(crit), trusted, lag)


def mode_shapes(model: Model, speed_mps: float) -> tuple[ModeShape, ...]:
    """Labelled mode shapes at one speed.

    Labels come from a short sweep around the speed (so that they agree with
    :func:`eigen_sweep`), shapes are normalised with the steer component = 1
    (phase relative to steer) where steer takes part.
    """
    v0 = float(model.check_speeds([speed_mps], name="speed_mps")[0])
    lo = max(v0 * 0.5, model.min_speed_mps() * 1.05 + 1e-6, 1e-3)
    grid = np.unique(np.concatenate([np.linspace(lo, v0, 12), np.linspace(v0, v0 * 1.5 + 1.0, 12)]))
    sweep = eigen_sweep(model, grid, critical_speeds=False)
    k = int(np.argmin(np.abs(sweep.speeds_mps - v0)))
    out = []
    for m in sweep.modes:
        lam = complex(m.eigenvalues[k])
        mag = abs(lam)
        out.append(ModeShape(m.label, lam, abs(lam.imag) / (2 * np.pi),
                             float(-lam.real / mag) if mag > 0 else float("nan"),
                             {n: complex(z) for n, z in zip(sweep.state_names, m.shapes[k])}))
    return tuple(out)
