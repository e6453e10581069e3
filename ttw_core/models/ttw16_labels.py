"""Mode labels of the TTW multibody model from the mode shapes (Amati 2011 Fig. 13).

Identifiers: ``weave`` (1), ``wobble`` (2), ``front_lateral`` (3: front body lateral relative
to the rear), ``front_torsion`` (4: front body about the longitudinal elastic axis),
``rear_wobble`` (5), ``front_vertical_antiphase`` (T), ``rear_vertical`` (Vr),
``front_vertical_inphase`` (Vf) and ``capsize``. Everything else (neutral coordinates, the
fast real roots of the tyre lag, the lever, the wheel spins and the overdamped suspension)
is left to the generic rule (None).

The rule (each label given at most once, in this order):

1. shares are taken over the body coordinates only (wheel spins and lag states left out, then
   renormalised); modes are split by shape: *vertical* when the vertical coordinates (z, theta,
   the three wheel travels) hold more of it than the lateral ones (y, psi, phi, front_twist,
   front_lateral, delta); the lever, which moves with the roll and with the antiphase wheel
   travel alike, counts for neither;
2. vertical, oscillatory: ``front_vertical_antiphase`` for the mode whose front wheels move most
   in opposition (|z_left - z_right| against |z_left + z_right|, from the eigenvectors, which
   carry the phases the shares lack); then, of the rest, the mode with the largest ratio of
   rear-wheel to front-wheel vertical motion (absolute: body heave and pitch at the axle plus the
   wheel travel) is ``rear_vertical``, the one with the smallest ``front_vertical_inphase``;
3. lateral, oscillatory: ``front_lateral`` and ``front_torsion`` for the modes with the largest
   share of front_lateral and front_twist; ``wobble`` for the remaining mode with the largest
   steer share; ``weave`` for the remaining mode of lowest mean frequency whose roll, yaw and
   lateral motion exceed its steer share; ``rear_wobble`` for the remaining lateral mode of
   that kind that is oscillatory at the lowest reference speed (it may turn real at speed, as
   Sect. 5 says) and below 300 1/s in mean |lambda| where it is oscillatory, the one with the
   largest roll, yaw and lateral share;
4. lateral, real (over the grid): ``capsize`` for the slow real mode (mean |lambda| < 20 1/s)
   with the largest share of lateral motion, yaw and roll.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from .base import ModeFeatures

VERTICAL = ("z", "theta", "front_left_z", "front_right_z", "rear_z")
LATERAL = ("y", "psi", "phi", "front_twist", "front_lateral", "delta")


def _mechanical(f: ModeFeatures) -> dict[str, float]:
    """The shares over the body coordinates only (wheel spins and lag states left out), renormalised."""
    sh = {n: float(f.shares.get(n, 0.0)) for n in LATERAL + VERTICAL + ("tilt_lever",)}
    total = sum(sh.values())
    return {n: v / total for n, v in sh.items()} if total > 0 else sh


def _vectors(model, f: ModeFeatures, cache: dict):
    """Eigenvectors of ``model`` at the reference speeds for the mode's eigenvalues (rows: speeds)."""
    key = tuple(np.round(f.speeds_mps, 12))
    if key not in cache:
        cache[key] = np.linalg.eig(model.state_matrices(f.speeds_mps)[0])
    ev, vec = cache[key]
    out = []
    for r in range(len(f.speeds_mps)):
        j = int(np.argmin(np.abs(ev[r] - f.eigenvalues[r])))
        out.append(vec[r][:, j])
    return np.array(out)


def label_modes(model, features: Sequence[ModeFeatures]) -> list[str | None]:
    """Labels of Fig. 13 for the modes described by ``features`` (None: left to the generic rule)."""
    labels: list[str | None] = [None] * len(features)
    names = model.state_names
    idx = {n: names.index(n) for n in names}
    mech = [_mechanical(f) for f in features]

    def share(k, names):
        return sum(mech[k][n] for n in names)

    cand = [k for k, f in enumerate(features) if not f.zero]
    vertical = [k for k in cand if share(k, VERTICAL) > share(k, LATERAL)]
    lateral = [k for k in cand if k not in vertical]
    osc_v = [k for k in vertical if features[k].oscillatory]
    osc_l = [k for k in lateral if features[k].oscillatory]
    real_l = [k for k in lateral if not features[k].oscillatory]

    def body_lat(k):
        return share(k, ("y", "psi", "phi")) > mech[k]["delta"]

    p = model.params
    xa, xb = p.front_axle_to_cg_m, -p.rear_axle_to_cg_m

    def take(pool, key, label, *, largest=True, require=None):
        pool = [k for k in pool if labels[k] is None and (require is None or require(k))]
        if not pool:
            return None
        vals = [key(k) for k in pool]
        k = pool[int(np.argmax(vals) if largest else np.argmin(vals))]
        labels[k] = label
        return k

    if osc_v:
        cache: dict = {}
        vecs = {k: _vectors(model, features[k], cache) for k in osc_v}

        def antiphase(k):
            v = vecs[k]
            zl, zr = v[:, idx["front_left_z"]], v[:, idx["front_right_z"]]
            return float(np.mean(np.abs(zl - zr) / (np.abs(zl + zr) + 1e-12 * (np.abs(zl) + np.abs(zr)) + 1e-300)))

        def rear_over_front(k):
            v = vecs[k]
            body = v[:, idx["z"]]
            th = v[:, idx["theta"]]
            front = body - xa * th + 0.5 * (v[:, idx["front_left_z"]] + v[:, idx["front_right_z"]])
            rear = body - xb * th + v[:, idx["rear_z"]]
            return float(np.mean(np.abs(rear) / (np.abs(front) + 1e-300)))

        take(osc_v, antiphase, "front_vertical_antiphase", require=lambda k: antiphase(k) > 1.0)
        take(osc_v, rear_over_front, "rear_vertical", require=lambda k: rear_over_front(k) > 1.0)
        take(osc_v, rear_over_front, "front_vertical_inphase", largest=False,
             require=lambda k: rear_over_front(k) < 1.0)
    if osc_l:
        take(osc_l, lambda k: mech[k]["front_lateral"], "front_lateral")
        take(osc_l, lambda k: mech[k]["front_twist"], "front_torsion")
        take(osc_l, lambda k: mech[k]["delta"], "wobble")

        def mean_freq(k):
            return float(np.mean(np.abs(features[k].eigenvalues.imag)))

        take(osc_l, mean_freq, "weave", largest=False, require=body_lat)

    def oscillatory_magnitude(k):
        # Mean |lambda| where the branch is oscillatory: where a pair has turned into two real roots, which
        # of the two a tracked branch follows is a tie that rounding breaks (seen 2026-12-25 with numpy 2.4.6
        # on an AMD EPYC: the rear wobble's branch ended at -22 1/s for the 46 mm set, at -1275 1/s for 29 mm).
        e = features[k].eigenvalues
        osc = np.abs(e.imag) > 1e-6 * np.maximum(np.abs(e), 1.0)
        return float(np.mean(np.abs(e[osc]))) if osc.any() else np.inf

    # the rear wobble: oscillatory at the lowest speed, it may turn real at speed (Sect. 5)
    take(lateral, lambda k: share(k, ("y", "psi", "phi")), "rear_wobble",
         require=lambda k: (features[k].eigenvalues[0].imag > 1e-6 and body_lat(k)
                            and oscillatory_magnitude(k) < 300.0))
    if real_l:
        take(real_l, lambda k: share(k, ("y", "psi", "phi")), "capsize",
             require=lambda k: float(np.mean(np.abs(features[k].eigenvalues))) < 20.0)
    return labels


def track_modes(model, speeds_mps, *, reference=None):
    """Eigenvalues of ``model`` over ``speeds_mps`` tracked by eigenvector continuity, with labels.

    One batched ``numpy.linalg.eig``; branches are followed from speed to speed by the optimal
    assignment of eigenvector correlations (MAC), so crossing frequencies do not swap modes.
    Branches with negative imaginary parts (the conjugate partners) are dropped. Each branch is
    described by :class:`ModeFeatures` on the grid (or on the ``reference`` index subset) and
    labelled by :func:`label_modes`.

    ``reference``: indices of the speeds the features average over (default: at most 24
    speeds spread over the grid, as a labelling reference grid).

    Returns
    -------
    (eigenvalues (b, s) complex, labels list of b, features list of b)
    """
    from scipy.optimize import linear_sum_assignment

    v = model.check_speeds(speeds_mps)
    A, _ = model.state_matrices(v)
    ev, vec = np.linalg.eig(A)
    vec = vec / np.linalg.norm(vec, axis=1, keepdims=True)
    s, n = ev.shape
    order = np.zeros((s, n), dtype=int)
    order[0] = np.arange(n)
    for r in range(1, s):
        prev = vec[r - 1][:, order[r - 1]]
        mac = np.abs(prev.conj().T @ vec[r])                       # (n, n)
        scale = np.maximum(np.abs(ev[r - 1][order[r - 1]]), 1.0)[:, None]
        cost = (1.0 - mac) + 0.1 * np.abs(ev[r - 1][order[r - 1]][:, None] - ev[r][None, :]) / scale
        rows, cols = linear_sum_assignment(cost)
        order[r, rows] = cols
    lam = np.take_along_axis(ev, order, axis=1).T                   # (n, s)
    vecs = np.stack([vec[r][:, order[r]] for r in range(s)], axis=0)  # (s, n_state, n)
    keep = [b for b in range(n) if np.mean(lam[b].imag) >= -1e-9]
    names = model.state_names
    nq = len(model.all_dof_names)
    rows = list(range(nq)) + list(range(2 * nq, len(names)))
    share_names = [names[i] for i in rows]
    ref = np.unique(np.linspace(0, s - 1, min(s, 24)).round().astype(int)) if reference is None else np.asarray(reference)
    feats = []
    for b in keep:
        x = np.abs(vecs[ref][:, rows, b])
        x = x / np.maximum(x.sum(axis=1, keepdims=True), 1e-300)
        e = lam[b][ref]
        e = np.where(e.imag < 0, e.conj(), e)
        osc = np.abs(e.imag) > 1e-6 * np.maximum(np.abs(e), 1.0)
        feats.append(ModeFeatures(eigenvalues=e, speeds_mps=v[ref], oscillatory=bool(osc.mean() > 0.2),
                                  oscillatory_at_top=bool(osc[-1]), zero=bool(np.all(np.abs(e) < 1e-6)),
                                  shares=dict(zip(share_names, x.mean(axis=0)))))
    labels = label_modes(model, feats)
    return lam[keep], labels, feats
