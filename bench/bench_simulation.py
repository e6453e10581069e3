"""Benchmark of ttw_core.simulation: the track test (Amati 2011 Sect. 4), 10 s at 1 kHz.

Run:  python bench/bench_simulation.py [--repeat N] [--accuracy]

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

Then the 16-DOF multibody model (ttw16_ct29, same test): the linear path, the cost of one
nonlinear right-hand side and of its generated parts (the joint ``ttw_rhs_terms`` against the
four separate functions it replaced), and the nonlinear path with the linear-split integrator
at its default tolerance (rtol 1e-4), at 1e-6 and 1e-3, and with LSODA at rtol 1e-6 (the
integrator before it): wall time and CPU time of this process (the machine may be shared: the
load average is printed), ratio to real time on both (target >= 50x), right-hand-side count,
ratio to the linear path. ``--accuracy`` adds the error of each over the whole 10 s against
Radau at rtol 1e-10 (about 3 minutes).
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


def median_time(fn, repeat: int, clock=time.perf_counter) -> float:
    fn()  # warm-up
    times = []
    for _ in range(repeat):
        t0 = clock()
        fn()
        times.append(clock() - t0)
    return float(np.median(times))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=50, help="repeats of the linear path (lsim and nonlinear: fewer)")
    ap.add_argument("--accuracy", action="store_true", help="multibody: errors against Radau at rtol 1e-10 (slow)")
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
    u, t = ref.steer_torque_Nm, ref.time_s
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


def multibody(repeat: int, accuracy: bool) -> None:
    """ttw_multibody (ttw16_ct29) at 65 km/h, 20 N m / 50 ms, 10 s at 1 kHz (issue 15: >= 50x real time)."""
    import dataclasses
    import os

    from ttw_core.models import _ttw16_generated as gen
    from ttw_core.simulation.nonlinear import SPLIT_RTOL, simulate_nonlinear

    preset = get_preset("ttw16_ct29")
    model = build_model(preset.model, preset.params)
    pulse = HalfSinePulse(20.0, 0.05)
    kw = dict(duration_s=DURATION_S, sample_rate_hz=RATE_HZ)
    print(f"\n{preset.name} / {model.name} ({len(model.state_names)} states) at 65 km/h, 20 N m 50 ms half-sine, "
          f"{DURATION_S:g} s at {RATE_HZ:g} Hz; load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    lin = median_time(lambda: simulate(model, SPEED_MPS, pulse, **kw), repeat)
    print(f"linear (foh): {lin * 1e3:7.2f} ms ({DURATION_S / lin:7.0f}x real time)")
    # what one right-hand side costs, and where (CPU time of this process)
    sysn = model.nonlinear_system(SPEED_MPS)
    S = model.system
    x = np.zeros(len(sysn.state_names)); x[sysn.state_names.index("phi")] = 0.01
    x[sysn.state_names.index("delta")] = 0.005
    w = np.zeros(1)
    q_all, du, abar = S.full_vectors(x, SPEED_MPS)
    q, uu, pv = q_all[1:1 + S.nq].tolist(), (S.u0(SPEED_MPS) + du).tolist(), S.pvec(SPEED_MPS).tolist()
    consts = gen.ttw_constants(pv)
    kin = gen.ttw_tyre_kinematics(q, uu, pv)[:, 0]
    tyres = S._scalar_tyres(SPEED_MPS, True)
    parts = {"whole right-hand side": lambda: sysn.rhs(0.0, x, w),
             "generated ttw_rhs_terms": lambda: gen.ttw_rhs_terms(q, uu, pv, consts),
             "the four separate generated functions": lambda: (
                 gen.ttw_mass_matrix(q, pv), gen.ttw_forcing(q, uu, pv), gen.ttw_load_map(q, pv),
                 gen.ttw_tyre_kinematics(q, uu, pv)),
             "tyres (floats)": lambda: tyres(kin.tolist(), abar.tolist()),
             "tyres (numpy)": lambda: S.tyre_loads(kin, abar, SPEED_MPS, True)}
    cost = {k: median_time(lambda f=f: [f() for _ in range(50)], 5, time.process_time) / 50 for k, f in parts.items()}
    print("right-hand side (CPU): " + ", ".join(f"{k} {v * 1e6:.0f} us" for k, v in cost.items()))
    calls = [0]
    counted = dataclasses.replace(sysn, rhs=lambda t, xx, ww: (calls.__setitem__(0, calls[0] + 1), sysn.rhs(t, xx, ww))[1])
    plain = dataclasses.replace(counted, linear_split=None)
    ref = simulate(model, SPEED_MPS, pulse, **kw)
    t, u = ref.time_s, ref.steer_torque_Nm
    args = dict(hold="foh", input_index=0, roll_index=sysn.state_names.index("phi"), roll_fn=None, roll_limit_rad=1.0)
    runs = {}
    for label, system, rtol in ((f"split, rtol {SPLIT_RTOL:g} (default)", counted, None),
                                ("split, rtol 1e-6", counted, 1e-6),
                                ("split, rtol 1e-3", counted, 1e-3),
                                ("LSODA, rtol 1e-6 (before)", plain, 1e-6)):
        n_rep = 1 if system is plain else max(1, repeat // 10)
        calls[0] = 0
        run = simulate_nonlinear(system, t, u, np.zeros(len(sysn.state_names)), rtol=rtol, atol=1e-9, **args)
        n_calls = calls[0]
        runs[label] = run
        go = lambda: simulate_nonlinear(system, t, u, np.zeros(len(sysn.state_names)), rtol=rtol, atol=1e-9, **args)
        wall = median_time(go, n_rep)
        cpu = median_time(go, n_rep, time.process_time)
        print(f"nonlinear {label:28s}: wall {wall * 1e3:7.1f} ms {DURATION_S / wall:6.1f}x | CPU {cpu * 1e3:7.1f} ms "
              f"{DURATION_S / cpu:6.1f}x real time (target >= 50x) | {n_calls} right-hand sides "
              f"({n_calls * cost['whole right-hand side'] * 1e3:.0f} ms CPU of them) | {wall / lin:6.0f}x the linear path")
    if accuracy:
        t0 = time.perf_counter()
        exact = simulate_nonlinear(dataclasses.replace(sysn, linear_split=None), t, u,
                                   np.zeros(len(sysn.state_names)), rtol=1e-10, atol=1e-13, solver="Radau", **args)
        print(f"accuracy over the 10 s against Radau at rtol 1e-10 ({time.perf_counter() - t0:.0f} s), "
              "largest error / peak:")
        names = sysn.state_names
        idx = [names.index(o) for o in ("delta", "phi", "tilt_lever")]
        peak = np.maximum(np.abs(exact.x).max(axis=1), 1e-300)
        for label, run in runs.items():
            err = np.abs(run.x - exact.x).max(axis=1) / peak
            print(f"  {label:28s}: delta {err[idx[0]]:.1e}, phi {err[idx[1]]:.1e}, lever {err[idx[2]]:.1e}; "
                  f"every state {err.max():.1e} ({names[int(np.argmax(err))]})")


if __name__ == "__main__":
    main()
    multibody(50, "--accuracy" in __import__("sys").argv[1:])
