"""Uncertainty-study throughput (issue 16 part 2): a 10^4-sample study of the equivalent model
(ttw_ct29, every declared uncertainty, Latin hypercube), 10-120 km/h every 1 km/h, against
serial loops measured in the same run (the serial loop before and after the studies: on a
shared machine the load drifts).

The equivalent model's quasi-static tyre lag is undefined below 12.6 km/h (README, "Low
speed"), so the model carries the ``tyre_relaxation_lag`` effect (exact lag states, 10
states), which is defined at every speed.

Prints eigen-analyses (one state matrix decomposed) per second for

* ``serial loop``: per sample, per speed: the state matrix, ``numpy.linalg.eigvals`` and a
  greedy nearest-eigenvalue match to the previous speed (a plain tracking loop, no labels, no
  critical speeds), on a subset;
* ``tracked sweep``: per sample, :func:`ttw_core.stability.eigen_sweep` (batched over speed,
  eigenvector tracking, labels, critical speeds), on a subset;
* ``batched study``: :func:`ttw_core.studies.uncertainty_study` with ``method="batched"``
  (one stacked ``eigvals`` per chunk of 512 samples, roots matched to the nominal sweep's
  labelled branches by eigenvalue, by eigenvectors where that is ambiguous; critical speeds
  refined), all 10^4 samples, serial;
* ``batched study, 2 processes``: the same, its chunks spread over a 2-process pool (what
  the job engine's ``parallel_map`` does on 2 Dask workers).

Run: ``OPENBLAS_NUM_THREADS=1 python bench/bench_studies.py`` (``--samples N`` for a smaller run).
"""

from __future__ import annotations

import argparse
import os
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from ttw_core.effects import EFFECTS
from ttw_core.models import build_model
from ttw_core.params.presets import get_preset
from ttw_core.stability import eigen_sweep
from ttw_core.studies import declared_distributions, uncertainty_study
from ttw_core.studies.grid import build_point_model
from ttw_core.studies.uncertainty import _to_values

import scipy.stats.qmc

LABELS = ("weave", "wobble", "capsize")


def serial_loop(models, v):
    """Per sample and speed: matrix, eigvals, greedy match to the previous speed's roots."""
    for m in models:
        prev = None
        for s in v:
            A, _ = m.state_matrices([s])
            lam = np.linalg.eigvals(A[0])
            if prev is not None:
                d = np.abs(prev[:, None] - lam[None, :])
                lam = lam[np.argmin(d, axis=1)]
            prev = lam


def tracked(models, v):
    for m in models:
        eigen_sweep(m, v)


def _pool_map(pool):
    def run(fn, chunks):
        return list(pool.map(fn, *zip(*chunks)))
    return run


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--samples", type=int, default=10_000)
    ap.add_argument("--subset", type=int, default=200, help="samples timed by the serial loops")
    args = ap.parse_args()
    p = get_preset("ttw_ct29")
    model = build_model(p.model, p.params, [EFFECTS["tyre_relaxation_lag"]()])
    v_kmh = np.arange(10.0, 120.0 + 1e-9, 1.0)
    v = v_kmh / 3.6
    dists = declared_distributions(p.params)
    print(f"model {model.name} + tyre_relaxation_lag ({len(model.state_names)} states), {v.size} speeds "
          f"{v_kmh[0]:g}-{v_kmh[-1]:g} km/h, {len(dists)} uncertain parameters (declared, truncated at 3 sd), "
          f"{args.samples} LHS samples; OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS', 'unset')}, "
          f"{os.cpu_count()} CPUs")

    u = scipy.stats.qmc.LatinHypercube(len(dists), seed=7).random(args.subset)
    values = _to_values(u, [d.frozen() for d in dists])
    subset = [m for m in (build_point_model(model, [d.name for d in dists], row, v)[0] for row in values) if m]
    n_sub = len(subset) * v.size
    t0 = time.perf_counter(); serial_loop(subset, v); t_loop = time.perf_counter() - t0
    t0 = time.perf_counter(); tracked(subset, v); t_track = time.perf_counter() - t0

    t0 = time.perf_counter()
    st = uncertainty_study(model, dists, args.samples, v, LABELS, damping_speeds_mps=[65 / 3.6],
                           sampling="lhs", method="batched", seed=7)
    t_batch = time.perf_counter() - t0
    with ProcessPoolExecutor(2) as pool:
        list(pool.map(abs, range(2)))                                     # start the workers first
        t0 = time.perf_counter()
        st2 = uncertainty_study(model, dists, args.samples, v, LABELS, damping_speeds_mps=[65 / 3.6],
                                sampling="lhs", method="batched", seed=7, map_chunks=_pool_map(pool))
        t_pool = time.perf_counter() - t0
    t0 = time.perf_counter(); serial_loop(subset, v); t_loop_after = time.perf_counter() - t0
    t_loop = 0.5 * (t_loop + t_loop_after)          # the machine's load drifts: the loop before and after
    assert np.array_equal(np.isnan(st.outputs), np.isnan(st2.outputs))
    assert np.allclose(st.outputs, st2.outputs, equal_nan=True, rtol=0, atol=1e-12)

    rate_loop, rate_track = n_sub / t_loop, n_sub / t_track
    rate_batch, rate_pool = st.eigen_analyses / t_batch, st.eigen_analyses / t_pool
    print(f"load average {os.getloadavg()[0]:.1f} (1 min) at the end; serial loop {n_sub / t_loop_after:.0f}/s after, "
          f"the mean of before and after is the baseline")
    print(f"valid samples {args.samples - st.n_invalid} of {args.samples} "
          f"({st.n_invalid} break the inertia realisability check), {st.eigen_analyses} eigen-analyses")
    print(f"{'path':32s} {'eigen-analyses/s':>17s} {'x serial loop':>14s}  wall")
    for name, rate, t, n in (("serial loop (subset)", rate_loop, t_loop, n_sub),
                             ("tracked sweep (subset)", rate_track, t_track, n_sub),
                             ("batched study", rate_batch, t_batch, st.eigen_analyses),
                             ("batched study, 2 processes", rate_pool, t_pool, st.eigen_analyses)):
        print(f"{name:32s} {rate:17.0f} {rate / rate_loop:14.1f}  {t:.2f} s for {n}")
    out = {o.spec.key: o for o in st.summaries}
    for key in ("damping_ratio:wobble@18.0556", "real_part:weave@18.0556", "critical_speed:weave:stabilising"):
        o = out[key]
        scale, unit = (3.6, "km/h") if key.startswith("critical_speed") else (1.0, o.spec.unit)
        qs = ", ".join(f"q{int(q * 100)} {x * scale:.4g}" for q, x in o.quantiles)
        print(f"{key} [{unit}]: n {o.n_defined}, {qs}; first-order indices (largest): "
              + ", ".join(f"{st.distributions[i].name} {o.first_order[i]:.2f}"
                          for i in np.argsort(-np.nan_to_num(o.first_order))[:3]))


if __name__ == "__main__":
    main()
