"""Eigen-sweep benchmark (issue 2): 1000 speeds for each model (the multibody model: the paper's
5-120 km/h at 1 km/h, issue 15).

Prints microseconds per speed for
* ``floor``: the model's state matrices for all speeds built at once + one batched
  ``numpy.linalg.eig`` call (no tracking, no labels);
* ``ttw eigen_sweep``: the full sweep (batched eig, tracking, labels, critical speeds), with
  the number of speeds it decomposes (asked + refinement + label reference + root finding);
* ``scipy loop``: a per-speed ``scipy.linalg.eig`` loop (eigenvalues + vectors);
* ``BicycleParameters``: ``Bicycle.eig`` + ``sort_modes`` for the Whipple model, when the
  package is installed (``pip install bicycleparameters``; dev only, not a dependency).

All measured in the same run (best of N repeats). Run: ``python bench/bench_eigen.py``.

``python bench/bench_eigen.py --critical-speeds`` prints instead the critical speeds of the
TTW presets with the quasi-static lag of Appendix 2 and with exact lag states (the
``tyre_relaxation_lag`` effect), from 5 km/h (or just above the model's minimum speed)
to 120 km/h, on a 0.5 km/h and a 5 km/h grid.
"""

from __future__ import annotations

import sys
import time

import numpy as np
import scipy.linalg

from ttw_core.models import build_model
from ttw_core.params.presets import get_preset
from ttw_core.stability import eigen_sweep

N_SPEEDS = 1000
REPEATS = 7


def best_of(fn, repeats=REPEATS):
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def floor(model, v):
    A, _ = model.state_matrices(v)
    np.linalg.eig(A)


def decomposed_speeds(model, v) -> int:
    """Speeds whose state matrices one ``eigen_sweep`` decomposes (asked + refinement + labels
    + critical-speed root finding)."""
    count = [0]
    orig = model.state_matrices

    def counted(speeds):
        count[0] += int(np.size(speeds))
        return orig(speeds)
    model.state_matrices = counted
    try:
        eigen_sweep(model, v)
    finally:
        del model.state_matrices
    return count[0]


def scipy_loop(model, v):
    A, _ = model.state_matrices(v)
    for k in range(v.size):
        scipy.linalg.eig(A[k])


def bicycleparameters_time(v):
    """BicycleParameters' own benchmark model: eigenvalues + eigenvectors over the grid and
    its ``sort_modes`` (the 1.x equivalent of ``Bicycle.eig`` + ``sort_modes``)."""
    try:
        from bicycleparameters.bicycle import sort_modes
        from bicycleparameters.models import Meijaard2007Model
        from bicycleparameters.parameter_sets import Meijaard2007ParameterSet
    except Exception as exc:  # pragma: no cover - optional
        return None, f"not installed ({type(exc).__name__})"
    par = get_preset("meijaard2007_benchmark").params.to_meijaard()
    par = {("lam" if k == "lambda" else k): float(val) for k, val in par.items()}
    par["v"] = 5.0
    model = Meijaard2007Model(Meijaard2007ParameterSet(par, True))

    def run():
        evals, evecs = model.calc_eigen(v=v)
        sort_modes(evals, evecs)
    return best_of(run, 3), ""


def critical_speed_table() -> None:
    from ttw_core.effects import get_effect

    print(f"{'preset':10s} {'tyre lag':12s} {'grid km/h':>9s}  critical speeds [km/h]")
    for preset in ("ttw_ct15", "ttw_ct29", "ttw_ct46"):
        p = get_preset(preset)
        for lag in ("quasi-static", "exact states"):
            effects = [get_effect("tyre_relaxation_lag")()] if lag == "exact states" else []
            model = build_model(p.model, p.params, effects=effects)
            lo = max(5.0, 1.05 * model.min_speed_mps() * 3.6)
            for step in (0.5, 5.0):
                sweep = eigen_sweep(model, np.arange(lo, 120.0 + 1e-9, step) / 3.6)
                crit = ", ".join(f"{c.label} {c.speed_mps * 3.6:.3f} ({c.direction}, {c.frequency_hz:.3f} Hz)"
                                 for c in sweep.critical_speeds) or "none"
                print(f"{preset:10s} {lag:12s} {step:9.1f}  from {lo:.2f}: {crit}")


def main() -> None:
    if "--critical-speeds" in sys.argv[1:]:
        critical_speed_table()
        return
    rows = []
    cases = {
        "sharp71_equivalent (ttw_ct29), 15-120 km/h": ("ttw_ct29", np.linspace(15, 120, N_SPEEDS) / 3.6),
        "whipple_benchmark, 0.5-10 m/s": ("meijaard2007_benchmark", np.linspace(0.5, 10.0, N_SPEEDS)),
        # issue 15: the paper's range at 1 km/h (116 speeds, 33 states), target within 3x the floor
        **{f"ttw_multibody ({pr}), 5-120 km/h, 1 km/h": (pr, np.arange(5.0, 120.5, 1.0) / 3.6)
           for pr in ("ttw16_ct15", "ttw16_ct29", "ttw16_ct46")},
    }
    for title, (preset, v) in cases.items():
        p = get_preset(preset)
        model = build_model(p.model, p.params)
        n_decomposed = decomposed_speeds(model, v)  # also the warm-up
        t_floor = best_of(lambda: floor(model, v))
        t_sweep = best_of(lambda: eigen_sweep(model, v))
        t_loop = best_of(lambda: scipy_loop(model, v), 3)
        rows.append((title, "floor (batched state matrices + numpy.linalg.eig)", t_floor, t_floor, v.size))
        rows.append((title, f"ttw eigen_sweep (tracking, labels, critical speeds; {n_decomposed} speeds)",
                     t_sweep, t_floor, v.size))
        rows.append((title, "per-speed scipy.linalg.eig loop", t_loop, t_floor, v.size))
        if preset == "meijaard2007_benchmark":
            t_bp, why = bicycleparameters_time(v)
            if t_bp is None:
                print(f"BicycleParameters: {why}")
            else:
                rows.append((title, "BicycleParameters Bicycle.eig + sort_modes", t_bp, t_floor, v.size))
    print(f"{'case':48s} {'method':72s} {'us/speed':>9s} {'x floor':>8s}")
    for title, method, t, tf, ns in rows:
        print(f"{title:48s} {method:72s} {t / ns * 1e6:9.2f} {t / tf:8.2f}")


if __name__ == "__main__":
    main()
