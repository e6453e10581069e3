"""Print the README tables of the 16-DOF TTW multibody model as Markdown.

    OPENBLAS_NUM_THREADS=1 python scripts/ttw16_report.py

Sections: static axle loads vs Table 1; frame modes against the wobble; Fig. 16's low-speed
real parts; the equivalent model against the multibody model (weave, wobble); tilting lever
locked vs free; the bicycle limit of the building blocks; benchmarks.
"""

from __future__ import annotations

import argparse
import importlib.util
import time
from pathlib import Path

import numpy as np

from ttw_core.models.sharp71 import Sharp71Equivalent
from ttw_core.models.ttw16 import TTWMultibody, static_equilibrium
from ttw_core.models.ttw16_bicycle import bicycle_system, whipple_critical_speeds, whipple_roots
from ttw_core.models.ttw16_labels import track_modes
from ttw_core.params.presets import get_preset, presets_of
from ttw_core.simulation import HalfSinePulse, simulate
from ttw_core.stability import eigen_sweep

TTW16_PRESETS = presets_of("ttw_multibody")

ROOT = Path(__file__).resolve().parents[1]
TRAILS = (15, 29, 46)


def _ref():
    path = ROOT / "tests" / "core" / "models" / "meijaard2007_reference.py"
    spec = importlib.util.spec_from_file_location("meijaard2007_reference", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def fz(lam):
    return abs(lam.imag) / (2 * np.pi), -lam.real / max(abs(lam), 1e-300)


def static_table():
    print("### Static axle loads (`static_equilibrium(model, with_preloads=False)`)\n")
    print("| | front axle N | rear axle N |")
    print("|---|---|---|")
    m = TTWMultibody(TTW16_PRESETS["ttw16_ct29"].params)
    q, F = static_equilibrium(m, with_preloads=False)
    f, r = m.params.static_axle_loads_N()
    print(f"| Table 1 lever rule (a = 0.75 m, l = 1.74 m, m = 301 kg) | {f:.1f} | {r:.1f} |")
    print(f"| multibody equilibrium (no preloads; settles z = {1000 * q['z']:.1f} mm, pitch {np.degrees(q['theta']):.3f} deg) "
          f"| {F[0] + F[1]:.1f} ({100 * (F[0] + F[1] - f) / f:+.3f} %) | {F[2]:.1f} ({100 * (F[2] - r) / r:+.3f} %) |\n")


def sweep(preset, speeds_kmh, **over):
    p = TTW16_PRESETS[preset].params
    if over:
        p = p.with_overrides(**over)
    m = TTWMultibody(p)
    lam, labels, _ = track_modes(m, np.asarray(speeds_kmh) / 3.6)
    return m, lam, labels


def frame_table():
    print("### Frame modes against the wobble (paper: 'almost three and five times')\n")
    print("| trail | km/h | wobble Hz | front_lateral Hz (ratio) | front_torsion Hz (ratio) |")
    print("|---|---|---|---|---|")
    sp = np.array([40, 65, 100])
    for t in TRAILS:
        _, lam, lab = sweep(f"ttw16_ct{t}", sp)
        for i, v in enumerate(sp):
            w = fz(lam[lab.index("wobble")][i])[0]
            fl = fz(lam[lab.index("front_lateral")][i])[0]
            ft = fz(lam[lab.index("front_torsion")][i])[0]
            print(f"| {t} mm | {v} | {w:.2f} | {fl:.1f} ({fl / w:.2f}) | {ft:.1f} ({ft / w:.2f}) |")
    print()


def fig16_table():
    print("### Fig. 16: real parts 5-50 km/h (1/s; positive = unstable)\n")
    sp = np.arange(5, 51, 5)
    main = ("capsize", "weave", "wobble", "rear_wobble")
    for t in TRAILS:
        m, lam, lab = sweep(f"ttw16_ct{t}", np.arange(5, 121, 5))
        print(f"**{t} mm**\n")
        print("| km/h | " + " | ".join(main) + " | positive real roots | complex Re>0 (rad/s) |")
        print("|---|" + "---|" * (len(main) + 2))
        A, _ = m.state_matrices(sp / 3.6)
        ev = np.linalg.eigvals(A)
        for i, v in enumerate(sp):
            row = []
            for name in main:
                e = lam[lab.index(name)][i] if name in lab else np.nan
                row.append(f"{e.real:+.3f}" + (f" ± {abs(e.imag):.2f}j" if abs(e.imag) > 1e-9 else ""))
            e = ev[i]
            pos_real = np.sort(e[(np.abs(e.imag) < 1e-9) & (e.real > 1e-6)].real)
            pos_cx = e[(e.imag > 1e-9) & (e.real > 1e-6)]
            print(f"| {v} | " + " | ".join(row) + f" | {', '.join(f'{x:.3f}' for x in pos_real) or '-'} | "
                  f"{', '.join(f'{z.real:.3f} ± {z.imag:.2f}j' for z in pos_cx) or '-'} |")
        print()


def equivalent_table():
    print("### Equivalent model (`sharp71_equivalent`) against the multibody model\n")
    print("| trail | km/h | weave f Hz (eq / mb) | weave ζ (eq / mb) | wobble f Hz (eq / mb) | wobble ζ (eq / mb) |")
    print("|---|---|---|---|---|---|")
    sp = np.array([40, 65, 100])
    for t in TRAILS:
        eq = Sharp71Equivalent(get_preset(f"ttw_ct{t}").params)
        es = eigen_sweep(eq, sp / 3.6)
        _, lam, lab = sweep(f"ttw16_ct{t}", sp)
        for i, v in enumerate(sp):
            cells = []
            for name in ("weave", "wobble"):
                mo = es.mode(name)
                fe, ze = float(mo.frequency_hz[i]), float(mo.damping_ratio[i])
                fm, zm = fz(lam[lab.index(name)][i])
                cells += [f"{fe:.2f} / {fm:.2f}", f"{ze:.3f} / {zm:.3f}"]
            print(f"| {t} mm | {v} | " + " | ".join(cells) + " |")
    print()


def lever_table():
    print("### Tilting lever: free vs locked (29 mm, labels from the 5-120 km/h sweep, values at 65 km/h)\n")
    print("| lever | states | labelled modes (f Hz, ζ) | largest non-zero real part 1/s |")
    print("|---|---|---|---|")
    speeds = np.arange(5, 121, 5)
    i65 = list(speeds).index(65)
    for mode in ("free", "locked", "actuated"):
        m, lam, lab = sweep("ttw16_ct29", speeds, tilt_lever_mode=mode)
        cells = []
        for name, e in zip(lab, lam[:, i65]):
            if name:
                f, z = fz(e)
                cells.append(f"{name} ({f:.2f}, {z:.2f})")
        A, _ = m.state_matrices([65 / 3.6])
        ev = np.linalg.eigvals(A[0])
        print(f"| {mode} | {A.shape[1]} | {'; '.join(cells)} | {ev.real[np.abs(ev) > 1e-6].max():+.3f} |")
    print()


def bicycle_table():
    ref = _ref()
    print("### Bicycle limit (the same blocks as Meijaard 2007's benchmark; knife-edge, camber-free tyres)\n")
    print("| stiffness scale | slip stiffness per load 1/rad | radial N/m | max root error 1/s (v = 2, 3, 5, 6, 8 m/s) | v_weave m/s | v_capsize m/s |")
    print("|---|---|---|---|---|---|")
    speeds = (2.0, 3.0, 5.0, 6.0, 8.0)
    for S in (10.0, 100.0, 1000.0, 10000.0):
        sysb = bicycle_system(ref.TABLE1, S)
        roots = whipple_roots(sysb, speeds)
        err = max(float(np.max(np.abs(r - np.sort_complex(np.array(ref.TABLE2_EIGENVALUES[v]))))) for v, r in zip(speeds, roots))

        vw, vc = whipple_critical_speeds(sysb)
        print(f"| {S:g} | {10 * S:g} | {1e5 * S:.0e} | {err:.2e} | {vw:.5f} | {vc:.5f} |")
    print(f"| Meijaard 2007 | | | | {ref.V_WEAVE:.5f} | {ref.V_CAPSIZE:.5f} |\n")


def bench():
    print("### Benchmarks (one run; this machine, BLAS threads as set by the environment)\n")
    m = TTWMultibody(TTW16_PRESETS["ttw16_ct29"].params)
    v = np.arange(5, 121, 1) / 3.6
    m.state_matrices(v[:2])
    best_floor = best_full = np.inf
    for _ in range(5):
        t0 = time.perf_counter()
        A, _ = m.state_matrices(v)
        np.linalg.eig(A)
        best_floor = min(best_floor, time.perf_counter() - t0)
        t0 = time.perf_counter()
        track_modes(m, v)
        best_full = min(best_full, time.perf_counter() - t0)
    print(f"- eigen sweep 5-120 km/h at 1 km/h ({v.size} speeds, {A.shape[1]} states): floor (state matrices + "
          f"one batched `numpy.linalg.eig`) {1e3 * best_floor:.1f} ms; with tracking and labels "
          f"(`track_modes`) {1e3 * best_full:.1f} ms = {best_full / best_floor:.2f}x the floor")
    hit = HalfSinePulse(peak_Nm=20.0, duration_s=0.05)
    t0 = time.perf_counter()
    res = simulate(m, 65 / 3.6, hit, duration_s=10.0, method="nonlinear")
    wall = time.perf_counter() - t0
    rhs = m.nonlinear_system(65 / 3.6).rhs
    x = np.zeros(len(m.state_names))
    t0 = time.perf_counter()
    for _ in range(200):
        rhs(0.0, x, np.zeros(1))
    per = (time.perf_counter() - t0) / 200
    print(f"- nonlinear 10 s steering impulse at 1 kHz (65 km/h, 20 N m, `simulate(..., method='nonlinear')`): "
          f"{wall:.2f} s wall = {10.0 / wall:.1f}x real time; one right-hand side costs {1e6 * per:.0f} µs "
          f"(peak δ {np.degrees(np.abs(res.outputs['steer_angle']).max()):.3f} deg)\n")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--skip-bench", action="store_true")
    args = ap.parse_args(argv)
    static_table()
    frame_table()
    fig16_table()
    equivalent_table()
    lever_table()
    bicycle_table()
    if not args.skip_bench:
        bench()


if __name__ == "__main__":
    main()
