"""Eigen-analysis over forward speed: root loci, tracked and labelled modes,
critical speeds, decay-rate curves and mode shapes (Amati 2011 Sect. 5,
Figs 13, 14, 16).

Convention: an eigenvalue ``lambda = sigma + j omega`` of the first-order
state matrix; ``real_part_per_s = sigma`` (positive = unstable, the paper's
Fig. 16 'decay rate' axis), ``frequency_hz = |omega| / 2 pi``, damping ratio
``zeta = -sigma / |lambda|``.

Algorithm
---------
1. All state matrices of the grid are built at once and decomposed by one
   batched LAPACK call (``numpy.linalg.eig`` on an (s, n, n) stack).
2. Tracking: eigenvectors (unit 2-norm) of neighbouring speeds are matched by
   maximising ``|u_i^H w_j| - |lambda_i - lambda_j| / scale`` (a linear sum
   assignment; vectorised, with the Hungarian solve only where the greedy match
   is not a permutation). Degenerate clusters (e.g. the two zero eigenvalues of
   the free lateral position and heading) are rotated onto the previous speed's
   vectors first. Tracking follows eigenvector continuity, not frequency order,
   so modes that cross in frequency keep their identity, and a complex pair
   that splits into two real roots stays one mode.
3. Modes: branches are paired into conjugate pairs (a *mode*); a branch never
   complex is a mode by itself. The representative eigenvalue per speed is the
   one with Im > 0, or, where the pair is split into two real roots, the larger
   real root (the other is ``partner``).
4. Labels (rule, applied to shape features averaged over a fixed reference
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

5. Critical speeds: every sign change of a mode's representative real part
   between grid points is refined by TOMS 748 (bracketing, like Brent's) on the real part of the
   eigenvalue nearest to the interpolated one (tolerance 1e-11 m/s).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np
import scipy.optimize

from .models.base import Model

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
    eigenvalues : (s,) complex, representative root per speed [1/s].
    partner : (s,) complex conjugate / second real root, or None for a real mode.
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
    """A zero crossing of a mode's real part.

    ``direction`` is 'destabilising' when the real part goes from negative to
    positive with increasing speed, else 'stabilising'.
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
    critical_speeds : zero crossings of the modes' real parts, by speed.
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
    has_cluster = np.zeros(s, bool)
    diffs = np.abs(lam[:, :, None] - lam[:, None, :])
    np.einsum("kii->ki", diffs)[...] = np.inf
    has_cluster = np.any(diffs < 1e-8 * max(scale, 1.0), axis=(1, 2))
    if sim is None:
        sim = _similarity(vecs)                                                # (s-1, n, n)
    if has_cluster[1:].any():
        # Only where the basis eig chose differs from the previous one.
        q = sim.max(axis=1).min(axis=1)
        fix = np.flatnonzero(has_cluster[1:] & (q < 0.99)) + 1
        for k in fix:
            vecs[k] = _align_degenerate(vecs[k - 1], lam[k], vecs[k], scale)
        if fix.size:
            sim = _similarity(vecs)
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


# -- pairing and labels -------------------------------------------------------------

def _pair_branches(lam: np.ndarray) -> list[tuple[int, int | None]]:
    """Pair branches that are complex conjugates of each other at the most speeds.

    A branch can be the conjugate of different branches in different speed
    ranges (a pair splits into two real roots which re-combine with other
    partners, e.g. capsize and weave of the TTW below 20 km/h); the partner is
    the branch it is conjugate with most often.
    """
    s, n = lam.shape
    tol = np.maximum(1e-6 * np.abs(lam), 1e-9)
    cplx = np.abs(lam.imag) > _real_tol(lam)
    conj_match = (np.abs(lam[:, None, :] - lam[:, :, None].conj()) < tol[:, :, None]) & cplx[:, :, None]
    counts = conj_match.sum(axis=0).astype(float)          # counts[j, i]
    np.fill_diagonal(counts, 0)
    counts = np.minimum(counts, counts.T)
    pairs: list[tuple[int, int | None]] = []
    free = set(range(n))
    for flat in np.argsort(-counts, axis=None):
        j, i = divmod(int(flat), n)
        if counts[j, i] <= 0:
            break
        if j in free and i in free:
            free -= {j, i}
            pairs.append((j, i))
    pairs.extend((j, None) for j in sorted(free))
    return sorted(pairs)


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
        })
    labels: list[str | None] = [None] * len(raw_modes)
    for i, f in enumerate(feats):
        if f["zero"]:
            labels[i] = f"neutral_{f['dominant']}"
    osc = [i for i, f in enumerate(feats) if labels[i] is None and f["osc"]]
    base_dofs = set(model.dof_names)
    # Only modes dominated by the base coordinates compete for weave/wobble.
    osc_base = [i for i in osc if feats[i]["dominant"] in base_dofs]
    if len(osc_base) >= 2:
        wob = max(osc_base, key=lambda i: feats[i]["steer"])
        if feats[wob]["steer"] > feats[wob]["roll"]:
            labels[wob] = "wobble"
    if osc_base:
        rest = [i for i in osc_base if labels[i] is None]
        if rest:
            wea = max(rest, key=lambda i: feats[i]["roll"] + feats[i]["yaw"])
            labels[wea] = "weave"
    real_top = [i for i, f in enumerate(feats) if labels[i] is None and not f["osc_at_top"]
                and feats[i]["dominant"] in base_dofs]
    cands = [i for i in real_top if feats[i]["roll"] > feats[i]["steer"]]
    if cands:
        labels[min(cands, key=lambda i: feats[i]["abs_top"])] = "capsize"
    rest = [i for i in real_top if labels[i] is None and feats[i]["steer"] >= feats[i]["roll"]]
    if rest:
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

def _unit(x: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(x)
    return x / n if n > 0 else x


def _structural_zero_penalty(ev: np.ndarray) -> np.ndarray:
    """Keep exactly-zero roots (free lateral position, heading) out of the root search."""
    return np.where(np.abs(ev) < 1e-12, np.inf, 0.0)


def _pair_on_subgrid(model: Model, anchor_v: float, anchor_lams: Sequence[complex], v0: float, v1: float,
                     n_sub: int = 17):
    """Re-track a mode on a fine grid in [v0, v1], starting from an anchor speed.

    ``anchor_lams`` are the mode's member roots at ``anchor_v`` (<= v0), where the
    sweep's tracking identified them. Returns the sub-grid (without the anchor),
    the representative roots (s,) and their unit eigenvectors (s, n).
    """
    grid = np.concatenate([[anchor_v], np.linspace(v0, v1, n_sub)]) if anchor_v < v0 else np.linspace(v0, v1, n_sub)
    lam, vecs = _tracked_eig(model, grid)
    cols: list[int] = []
    for z in anchor_lams:
        d = np.abs(lam[0] - z)
        d[cols] = np.inf
        cols.append(int(np.argmin(d)))
    off = 1 if anchor_v < v0 else 0
    cand = lam[off:, cols]
    score = np.where(np.abs(cand.imag) > _real_tol(cand), np.inf, cand.real)
    pick = np.argmax(score, axis=1)
    rows = np.arange(cand.shape[0])
    rep = cand[rows, pick]
    flip = rep.imag < 0
    rep = np.where(flip, rep.conj(), rep)
    vec = _normalise_columns(vecs[off:])[rows, :, np.array(cols)[pick]]
    vec = np.where(flip[:, None], vec.conj(), vec)
    return grid[off:], rep, vec


def _critical_speeds(model: Model, speeds: np.ndarray, branches: np.ndarray,
                     modes: Sequence[Mode]) -> list[CriticalSpeed]:
    """Zero crossings of each mode's representative real part, refined to ~1e-11 m/s.

    Each bracket of the user grid is re-tracked on finer grids (two levels of 17
    points, anchored at the previous grid speed where the sweep identified the
    mode's roots) so that the root belongs to the same mode even where roots
    split or coalesce inside the bracket; TOMS 748 root bracketing then solves
    ``Re(lambda(V)) = 0`` for the root whose eigenvector matches the mode's (so
    that the structurally zero roots of free lateral position and heading are
    never mistaken for it).
    """
    out = []
    for mode in modes:
        if mode.label.startswith("neutral_"):
            continue
        re = mode.eigenvalues.real
        sgn = np.sign(re)
        for k in np.flatnonzero(sgn[:-1] * sgn[1:] < 0):
            a = max(int(k) - 1, 0)
            anchor_v = float(speeds[a])
            anchor = [complex(branches[a, j]) for j in mode.branches]
            v0, v1 = float(speeds[k]), float(speeds[k + 1])
            found = True
            kind_changes = (mode.oscillatory[k] != mode.oscillatory[k + 1])
            # A clean bracket (same kind of root at both ends, shape continuous) needs no re-tracking.
            clean = (not kind_changes) and abs(np.vdot(_unit(mode.shapes[k]), _unit(mode.shapes[k + 1]))) > 0.98
            if clean:
                l0, l1 = complex(mode.eigenvalues[k]), complex(mode.eigenvalues[k + 1])
                u0 = None
            for _level in range(0 if clean else 2):
                sub, rep, vec = _pair_on_subgrid(model, anchor_v, anchor, v0, v1)
                cross = np.flatnonzero(np.sign(rep.real[:-1]) * np.sign(rep.real[1:]) < 0)
                if cross.size == 0:
                    found = False
                    break
                i = int(cross[0])
                anchor_v, anchor = float(sub[i]), [complex(rep[i])]
                v0, v1, l0, l1, u0 = float(sub[i]), float(sub[i + 1]), complex(rep[i]), complex(rep[i + 1]), vec[i]
                anchor_v = v0
                # the second level follows the representative root only
                anchor = [l0] if abs(l0.imag) <= _real_tol(np.array([l0]))[0] else [l0, l0.conjugate()]
            if not found:
                continue

            def nearest(v: float, v0=v0, v1=v1, l0=l0, l1=l1, u0=u0) -> complex:
                A, _ = model.state_matrices([v])
                if u0 is None:
                    ev, W = np.linalg.eigvals(A[0]), None
                else:
                    ev, W = np.linalg.eig(A[0])
                t = (v - v0) / (v1 - v0)
                guess = l0 + t * (l1 - l0)
                dist = (np.abs(ev.real - guess.real) + np.abs(np.abs(ev.imag) - abs(guess.imag))) / (abs(l1 - l0) + 1e-12)
                if u0 is None:
                    return ev[int(np.argmin(dist + _structural_zero_penalty(ev)))]
                W = _normalise_columns(W)
                sim = np.maximum(np.abs(W.conj().T @ u0), np.abs(W.T @ u0))
                return ev[int(np.argmax(sim - 0.1 * dist))]

            try:
                vc = scipy.optimize.toms748(lambda v: nearest(v).real, v0, v1, xtol=1e-11,
                                            rtol=4 * np.finfo(float).eps)
            except ValueError:
                continue
            lam_c = nearest(vc)
            out.append(CriticalSpeed(mode.label, float(vc), float(abs(lam_c.imag) / (2 * np.pi)),
                                     "destabilising" if re[k] < 0 else "stabilising"))
    return sorted(out, key=lambda c: c.speed_mps)


# -- adaptive grid for tracking ------------------------------------------------------

#: A neighbour match with eigenvector similarity below this triggers grid refinement.
TRACKING_MIN_SIMILARITY = 0.8
#: Maximum number of bisection levels added between two user speeds.
TRACKING_MAX_REFINE = 5



def _tracked_eig(model: Model, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Batched eig on the grid, refined by bisection where neighbours match poorly.

    The refinement points only serve the tracking; the result is returned on the
    user's grid.
    """
    A, _ = model.state_matrices(v)
    lam, vecs = np.linalg.eig(A)
    vecs = _normalise_columns(vecs)
    grid, is_user = v.copy(), np.ones(v.size, bool)
    sim = _similarity(vecs) if grid.size > 1 else None
    for _ in range(TRACKING_MAX_REFINE):
        if grid.size < 2:
            break
        bad = np.flatnonzero(sim.max(axis=2).min(axis=1) < TRACKING_MIN_SIMILARITY)
        if bad.size == 0:
            break
        mids = 0.5 * (grid[bad] + grid[bad + 1])
        Am, _ = model.state_matrices(mids)
        lm, vm = np.linalg.eig(Am)
        grid = np.concatenate([grid, mids]); is_user = np.concatenate([is_user, np.zeros(mids.size, bool)])
        lam = np.concatenate([lam, lm]); vecs = np.concatenate([vecs, _normalise_columns(vm)])
        o = np.argsort(grid, kind="stable")
        grid, is_user, lam, vecs = grid[o], is_user[o], lam[o], vecs[o]
        sim = _similarity(vecs)
    lam, vecs = _track(lam, vecs, sim)
    return lam[is_user], vecs[is_user]


# -- public API -------------------------------------------------------------------------

#: Speeds [m/s] on which each model's modes are labelled, whatever the user's grid: the
#: sweep is tracked on the union of both grids, so a mode keeps the label it has here.
LABEL_REFERENCE_SPEEDS_MPS: dict[str, np.ndarray] = {
    "sharp71_equivalent": np.linspace(6.0, 35.0, 16),
    "whipple_benchmark": np.linspace(0.5, 10.0, 20),
}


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
    critical_speeds : refine zero crossings of the real parts by root finding.

    Returns
    -------
    EigenSweep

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
    if ref is not None:
        grid = np.union1d(v, ref)
        user_idx = np.searchsorted(grid, v)
        ref_idx = np.searchsorted(grid, ref)
    else:
        grid, user_idx, ref_idx = v, np.arange(v.size), np.arange(v.size)
    lam, vecs = _tracked_eig(model, grid)
    names = model.state_names
    steer_index = names.index(model.steer_dof)
    raw = []
    for j, jp in _pair_branches(lam):
        lam_j, vec_j = lam[:, j], vecs[:, :, j]
        if jp is None:
            raw.append({"lam": lam_j, "vec": vec_j, "partner": None, "branches": (j,)})
            continue
        lam_p, vec_p = lam[:, jp], vecs[:, :, jp]
        # Representative: the oscillatory member (upper half plane); for two real
        # roots the larger one. A member with Im < 0 is shown by its conjugate.
        im_j, im_p = np.abs(lam_j.imag), np.abs(lam_p.imag)
        take_j = np.where(np.isclose(im_j, im_p, rtol=1e-6, atol=1e-9),
                          np.where(im_j > _real_tol(lam_j), lam_j.imag > 0, lam_j.real >= lam_p.real),
                          im_j > im_p)
        rep = np.where(take_j, lam_j, lam_p)
        par = np.where(take_j, lam_p, lam_j)
        vec = np.where(take_j[:, None], vec_j, vec_p)
        flip = rep.imag < 0
        rep = np.where(flip, rep.conj(), rep)
        vec = np.where(flip[:, None], vec.conj(), vec)
        raw.append({"lam": rep, "vec": vec, "partner": par, "branches": (j, jp)})
    labels = _label_modes(model, grid[ref_idx], [
        {"lam": m["lam"][ref_idx], "vec": m["vec"][ref_idx], "partner": None} for m in raw])
    lam, vecs = lam[user_idx], vecs[user_idx]
    for m in raw:
        m["lam"], m["vec"] = m["lam"][user_idx], m["vec"][user_idx]
        if m["partner"] is not None:
            m["partner"] = m["partner"][user_idx]
    modes = []
    for lab, m in zip(labels, raw):
        shapes = _normalise_shapes(m["vec"], steer_index)
        modes.append(Mode(lab, m["lam"], m["partner"], shapes, m["branches"]))
    order = {"weave": 0, "wobble": 1, "capsize": 2, "castor": 3}
    modes.sort(key=lambda m: (order.get(m.label, 4 + m.label.startswith("neutral_")), m.label))
    crit = _critical_speeds(model, v, lam, modes) if (critical_speeds and v.size > 1) else []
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
