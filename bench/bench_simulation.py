"""Benchmark of ttw_core.simulation: the track test (Amati 2011 Sect. 4), 10 s at 1 kHz.

Run:  python bench/bench_simulation.py [--repeat N]

Model sharp71_equivalent with preset ttw_ct29 at 65 km/h, 20 N m / 50 ms
half-sine steering pulse (Figs 11c, 12c). Prints:

* linear path (FOH and ZOH) against ``scipy.signal.lsim`` on the same system,
  same input samples, measured in this run: times and ratio (targets: >= 20x
  faster than lsim and < 2 ms), plus the largest difference between the two;
* the linear path of the lag-state model (``tyre_relaxation_lag`` effect);
* nonlinear path: wall time and real-time factor (target >= 200x), and how far
  its peaks are from its exact linearisation (the lag-state linear model).

Times are medians over the repeats of the whole ``simulate`` call (state
matrices, discretisation, recursion, outputs, result object).
"""

from __future__ import annotations

import argparse
import platform
import time

import numpy as np
import scipy
import scipy.signal

from ttw_core.effects import get_effect
from ttw_core.models import build_model
from ttw_core.params.presets import get_preset
from ttw_core.simulation import HalfSinePulse, simulate

DURATION_S = 10.0
RATE_HZ = 1000.0
SPEED_MPS = 65 / 3.6


def median_time(fn, repeat: int) -> float:
    fn()  # warm-up
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=50, help="repeats of the linear path (lsim and nonlinear: fewer)")
    args = ap.parse_args()

    preset = get_preset("ttw_ct29")
    model = build_model(preset.model, preset.params)
    pulse = HalfSinePulse(20.0, 0.05)
    kw = dict(duration_s=DURATION_S, sample_rate_hz=RATE_HZ)
    ref = simulate(model, SPEED_MPS, pulse, **kw)
    n = ref.n_samples
    print(f"ttw_core.simulation benchmark - python {platform.python_version()}, numpy {np.__version__}, "
          f"scipy {scipy.__version__}")
    print(f"{preset.name} / {model.name} at 65 km/h, 20 N m 50 ms half-sine, {DURATION_S:g} s at "
          f"{RATE_HZ:g} Hz ({n} samples)")

    A, B = model.state_matrices([SPEED_MPS])
    names, _, Cy = model.output_matrix(SPEED_MPS)
    system = (A[0], B[0], Cy, np.zeros((len(names), 1)))
    u, t = ref.steer_torque_nm, ref.time_s
    for hold, interp in (("foh", True), ("zoh", False)):
        ours = median_time(lambda: simulate(model, SPEED_MPS, pulse, hold=hold, **kw), args.repeat)
        theirs = median_time(lambda: scipy.signal.lsim(system, u, t, interp=interp), max(3, args.repeat // 10))
        res = simulate(model, SPEED_MPS, pulse, hold=hold, **kw)
        _, y, _ = scipy.signal.lsim(system, u, t, interp=interp)
        diff = max(np.abs(res.outputs[k] - y[:, i]).max() / np.abs(y[:, i]).max() for i, k in enumerate(names))
        print(f"linear ({hold}): simulate {ours * 1e3:7.3f} ms | scipy.signal.lsim {theirs * 1e3:7.2f} ms | "
              f"{theirs / ours:6.1f}x faster (target >= 20x, < 2 ms) | max rel. difference {diff:.1e}")

    lagged = build_model(preset.model, preset.params, effects=[get_effect("tyre_relaxation_lag")()])
    lag_time = median_time(lambda: simulate(lagged, SPEED_MPS, pulse, **kw), args.repeat)
    lag_ref = simulate(lagged, SPEED_MPS, pulse, **kw)
    print(f"linear (foh), with tyre_relaxation_lag (10 states): simulate {lag_time * 1e3:7.3f} ms")

    nl_repeat = max(3, args.repeat // 10)
    wall = median_time(lambda: simulate(model, SPEED_MPS, pulse, method="nonlinear", **kw), nl_repeat)
    res = simulate(model, SPEED_MPS, pulse, method="nonlinear", **kw)
    peak = {k: np.abs(res.outputs[k]).max() / np.abs(lag_ref.outputs[k]).max() - 1 for k in ("steer_angle", "roll_angle")}
    print(f"nonlinear (LSODA, rtol 1e-6, atol 1e-9): {wall * 1e3:7.1f} ms for {DURATION_S:g} s | real-time factor "
          f"{DURATION_S / wall:6.0f}x (target >= 200x) | peak vs its linearisation (lag states): "
          f"steer {peak['steer_angle']:+.2%}, roll {peak['roll_angle']:+.2%}")


if __name__ == "__main__":
    main()
