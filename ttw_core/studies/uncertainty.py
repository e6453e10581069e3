"""Uncertainty studies: declared input distributions -> distributions of critical speeds
and mode damping, their quantiles and first-order sensitivity indices.

Inputs are independent parameters of the vehicle with declared distributions
(:class:`~ttw_core.studies.parameters.Distribution`: normal, uniform, truncated
normal), sampled by Latin hypercube or scrambled Sobol' points (scipy.stats.qmc)
mapped through each distribution's ``ppf``. For each sample the parameter set is
rebuilt and re-validated (a sample that breaks a cross-field rule is counted as invalid,
with its reason, never silently dropped) and its modes are analysed over the speed band.

Outputs per sample (:class:`OutputSpec`):

* ``max_real_part:<mode>`` - the mode's largest real part over the band [1/s];
* ``critical_speed:<mode>:<direction>`` - the lowest speed where the mode's largest real
  part crosses zero in that direction [m/s] (NaN in a sample without such a crossing;
  the share of samples that have one is reported);
* ``real_part:<mode>@<speed>`` [1/s] and ``damping_ratio:<mode>@<speed>`` [1] at each chosen speed.

Sensitivity (:mod:`ttw_core.studies.sensitivity`): with ``sampling="sobol"`` the
Saltelli design (``n_samples`` base rows, ``n_samples (d + 2)`` evaluations) and the
Saltelli 2010 / Jansen estimators; with ``sampling="lhs"`` the bias-corrected correlation
ratio from the ``n_samples`` rows.

Eigen-analysis: ``method="batched"`` (default; one stacked ``numpy.linalg.eig`` per chunk,
labels from the nominal tracked sweep, :func:`ttw_core.studies.modal.batched_curves`) or
``method="tracked"`` (one :func:`ttw_core.stability.eigen_sweep` per sample).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Literal, Sequence

import numpy as np
import scipy.stats.qmc

from ..models.base import Model
from ..stability import eigen_sweep
from .grid import MapChunks, build_point_model, check_labels
from .modal import ModeCurves, batched_curves, tracked_curves
from .parameters import Distribution, check_unique_names
from .sensitivity import correlation_ratio, saltelli_indices, sobol_design

Sampling = Literal["lhs", "sobol"]
Method = Literal["batched", "tracked"]
#: Samples per chunk handed to ``map_chunks``.
SAMPLE_CHUNK = 512
DEFAULT_QUANTILES = (0.05, 0.25, 0.5, 0.75, 0.95)
HISTOGRAM_BINS = 30


@dataclass(frozen=True)
class OutputSpec:
    """One scalar output of a sample: key, kind, mode label, speed [m/s] or direction, unit."""

    key: str
    kind: str                     # max_real_part | critical_speed | real_part | damping_ratio
    label: str
    unit: str
    speed_mps: float | None = None
    direction: str | None = None


def output_specs(labels: Sequence[str], damping_speeds_mps: Sequence[float]) -> tuple[OutputSpec, ...]:
    out = []
    for lab in labels:
        out.append(OutputSpec(f"max_real_part:{lab}", "max_real_part", lab, "1/s"))
        for d in ("destabilising", "stabilising"):
            out.append(OutputSpec(f"critical_speed:{lab}:{d}", "critical_speed", lab, "m/s", direction=d))
        for v in damping_speeds_mps:
            out.append(OutputSpec(f"real_part:{lab}@{v:g}", "real_part", lab, "1/s", speed_mps=float(v)))
            out.append(OutputSpec(f"damping_ratio:{lab}@{v:g}", "damping_ratio", lab, "1", speed_mps=float(v)))
    return tuple(out)


def sample_outputs(curves: ModeCurves, specs: Sequence[OutputSpec]) -> np.ndarray:
    """(N, K) outputs of every point of ``curves`` (NaN where undefined)."""
    v = curves.speeds_mps
    lab_index = {lab: i for i, lab in enumerate(curves.labels)}
    N = curves.n_points
    out = np.full((N, len(specs)), np.nan)
    for c, spec in enumerate(specs):
        i = lab_index[spec.label]
        if spec.kind == "max_real_part":
            sig = curves.real_part_per_s[:, i]
            out[:, c] = np.where(np.all(np.isfinite(sig), axis=1), np.max(sig, axis=1), np.nan)
        elif spec.kind in ("real_part", "damping_ratio"):
            k = int(np.argmin(np.abs(v - spec.speed_mps)))
            src = curves.real_part_per_s if spec.kind == "real_part" else curves.damping_ratio
            out[:, c] = src[:, i, k]
        else:
            for n in range(N):
                hits = [x.speed_mps for x in curves.crossings[n] if x.label == spec.label and x.direction == spec.direction]
                if hits:
                    out[n, c] = min(hits)
    return out


def evaluate_sample_chunk(model: Model, names: Sequence[str], values: np.ndarray, speeds_mps: np.ndarray,
                          labels: Sequence[str], specs: Sequence[OutputSpec], method: str,
                          reference: Any) -> tuple[np.ndarray, list[str | None]]:
    """Outputs (n, K) of some samples (rows of ``values``, SI) and each sample's error (None if valid).

    Picklable: a unit of work for an engine. ``reference`` is the nominal tracked sweep
    on ``speeds_mps`` (used by the batched method).
    """
    v = np.asarray(speeds_mps, float)
    models, errors = [], []
    for row in np.asarray(values, float):
        m, err = build_point_model(model, names, row, v)
        models.append(m)
        errors.append(err)
    if method == "batched":
        curves = batched_curves(models, v, labels, reference)
    else:
        curves = tracked_curves(models, v, labels)
    return sample_outputs(curves, specs), errors


@dataclass(frozen=True)
class OutputSummary:
    """Distribution of one output over the valid samples.

    ``fraction_defined``: share of valid samples where the output exists (a critical speed
    may not); ``quantiles``: (q, value) pairs; ``histogram_edges`` (B+1,) and
    ``histogram_counts`` (B,); ``first_order`` / ``total_order``: (d,) indices per input
    (NaN where they cannot be estimated; ``total_order`` only with the Sobol' design).
    """

    spec: OutputSpec
    n_defined: int
    fraction_defined: float
    mean: float
    sd: float
    quantiles: tuple[tuple[float, float], ...]
    histogram_edges: np.ndarray
    histogram_counts: np.ndarray
    nominal: float
    first_order: np.ndarray
    total_order: np.ndarray | None


@dataclass(frozen=True)
class UncertaintyStudy:
    """Result of :func:`uncertainty_study`.

    ``inputs`` (N, d) and ``outputs`` (N, K): the samples whose distribution is reported
    (A and B rows for the Sobol' design); ``n_evaluations`` counts every eigen-analysed
    set (with the AB_i rows); ``errors``: (row, reason) of invalid samples (first 20).
    ``sensitivity_estimator`` names the estimator used.
    """

    model_name: str
    distributions: tuple[Distribution, ...]
    sampling: str
    method: str
    n_samples: int
    n_evaluations: int
    n_invalid: int
    errors: tuple[tuple[int, str], ...]
    speeds_mps: np.ndarray
    labels: tuple[str, ...]
    specs: tuple[OutputSpec, ...]
    inputs: np.ndarray
    outputs: np.ndarray
    summaries: tuple[OutputSummary, ...]
    sensitivity_estimator: str
    eigen_analyses: int


def _unit_samples(d: int, n: int, sampling: str, seed: int | None):
    if sampling == "lhs":
        return scipy.stats.qmc.LatinHypercube(d, seed=seed).random(n), None
    if sampling == "sobol":
        A, B, AB = sobol_design(d, n, seed)
        return A, (B, AB)
    raise ValueError(f"sampling: unknown design {sampling!r}; known: lhs, sobol")


def _to_values(u: np.ndarray, frozen: Sequence[Any]) -> np.ndarray:
    # keep away from the exact 0 / 1 of the unit cube (ppf = +-inf for a normal)
    u = np.clip(u, 1e-12, 1 - 1e-12)
    return np.column_stack([f.ppf(u[..., i]) for i, f in enumerate(frozen)]) if u.ndim == 2 else \
        np.stack([np.column_stack([f.ppf(p[:, i]) for i, f in enumerate(frozen)]) for p in u])


def uncertainty_study(model: Model, distributions: Sequence[Distribution], n_samples: int, speeds_mps: Any,
                      labels: Sequence[str], *, damping_speeds_mps: Sequence[float] = (),
                      sampling: Sampling = "sobol", method: Method = "batched", seed: int | None = 0,
                      quantiles: Sequence[float] = DEFAULT_QUANTILES, chunk_size: int = SAMPLE_CHUNK,
                      map_chunks: MapChunks | None = None,
                      progress: Callable[[float], None] | None = None) -> UncertaintyStudy:
    """Propagate declared parameter distributions to critical speeds and mode damping.

    Parameters
    ----------
    model : the vehicle (its parameter set gives the values of every other field).
    distributions : one per uncertain parameter (field names of the model's parameter class).
    n_samples : LHS sample size, or the Sobol' design's base size N (a power of two;
        N (d + 2) evaluations).
    speeds_mps : (s,) increasing speed band [m/s].
    labels : modes to report (e.g. ``("weave", "wobble", "capsize")``).
    damping_speeds_mps : speeds [m/s] at which each mode's real part and damping ratio are
        reported (added to the band's grid).
    sampling : ``"sobol"`` or ``"lhs"``; method : ``"batched"`` or ``"tracked"``.
    map_chunks : the engine's map over chunks (serial by default).

    Raises
    ------
    ValueError naming the parameter, label or argument that is wrong.
    """
    dists = check_unique_names(distributions, "distributions", "declare at least one uncertain parameter")
    names = [d.name for d in dists]
    for d in dists:
        d.check(type(model.params))
    if method not in ("batched", "tracked"):
        raise ValueError(f"method: unknown {method!r}; known: batched, tracked")
    n = int(n_samples)
    if n < 8:
        raise ValueError(f"n_samples: at least 8 samples are needed, got {n_samples}")
    v = model.check_speeds(speeds_mps)
    if v.size < 2 or np.any(np.diff(v) <= 0):
        raise ValueError("speeds_mps: at least 2 strictly increasing speeds are needed")
    extra = np.asarray(damping_speeds_mps, float)
    for i, s in enumerate(extra):
        if not (v[0] <= s <= v[-1]):
            raise ValueError(f"damping_speeds_mps[{i}]: {s} m/s is outside the speed band [{v[0]}, {v[-1]}]")
    v = np.union1d(v, extra)
    labels = tuple(labels)
    check_labels(model, v, labels)
    specs = output_specs(labels, extra)
    frozen = [d.frozen() for d in dists]
    d = len(dists)
    u_main, sobol_rest = _unit_samples(d, n, sampling, seed)
    rows = [_to_values(u_main, frozen)]
    if sobol_rest is not None:
        B, AB = sobol_rest
        rows.append(_to_values(B, frozen))
        rows.extend(_to_values(AB, frozen))
    values = np.concatenate(rows)                                          # (n_eval, d)
    reference = eigen_sweep(model, v, critical_speeds=False) if method == "batched" else None
    chunks = [(model, names, values[i:i + chunk_size], v, labels, specs, method, reference)
              for i in range(0, values.shape[0], chunk_size)]
    if map_chunks is None:
        results = []
        for i, c in enumerate(chunks):
            results.append(evaluate_sample_chunk(*c))
            if progress is not None:
                progress((i + 1) / len(chunks))
    else:
        results = list(map_chunks(evaluate_sample_chunk, chunks))
    outputs = np.concatenate([r[0] for r in results])
    errors = [e for r in results for e in r[1]]
    n_dist = n if sobol_rest is None else 2 * n
    bad = [(i, e) for i, e in enumerate(errors) if e is not None]
    if len(bad) == len(errors):
        raise ValueError(f"distributions: every sample is an invalid parameter set (first: {bad[0][1]})")
    nominal = sample_outputs(tracked_curves([model], v, labels), specs)[0]
    if sobol_rest is None:
        first = np.array([correlation_ratio(values[:n], outputs[:, k]) for k in range(len(specs))])
        total = None
        estimator = ("correlation ratio from the Latin-hypercube sample (equal-count bins of each input, "
                     "round(sqrt(N)) bins, bias-corrected as omega squared)")
    else:
        f_A, f_B = outputs[:n].T, outputs[n:2 * n].T
        f_AB = outputs[2 * n:].reshape(d, n, -1).transpose(0, 2, 1)
        first, total = saltelli_indices(f_A, f_B, f_AB)
        estimator = ("Saltelli et al. 2010 first-order and Jansen 1999 total-effect estimators on a "
                     "scrambled Sobol' A/B/AB design (scipy.stats.sobol_indices)")
    summaries = []
    dist_out = outputs[:n_dist]
    n_valid = sum(1 for e in errors[:n_dist] if e is None)
    for k, spec in enumerate(specs):
        y = dist_out[:, k]
        y = y[np.isfinite(y)]
        if y.size:
            qs = tuple((float(q), float(np.quantile(y, q))) for q in quantiles)
            lo, hi = float(y.min()), float(y.max())
            if hi == lo:
                lo, hi = lo - 0.5 * abs(lo or 1) * 1e-6, hi + 0.5 * abs(hi or 1) * 1e-6
            counts, edges = np.histogram(y, bins=HISTOGRAM_BINS, range=(lo, hi))
            mean, sd = float(y.mean()), float(y.std(ddof=1)) if y.size > 1 else 0.0
        else:
            qs, counts, edges, mean, sd = (), np.zeros(0, int), np.zeros(0), float("nan"), float("nan")
        summaries.append(OutputSummary(spec, int(y.size), y.size / max(n_valid, 1), mean, sd, qs, edges, counts,
                                       float(nominal[k]), first[k], None if total is None else total[k]))
    return UncertaintyStudy(model.name, dists, sampling, method, n, int(values.shape[0]), len(bad),
                            tuple(bad[:20]), v, labels, specs, values[:n_dist], dist_out, tuple(summaries),
                            estimator, int(values.shape[0] - len(bad)) * int(v.size))
