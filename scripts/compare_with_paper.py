"""Print the README's comparison of sharp71_equivalent with Amati et al. (2011).

Run: ``python scripts/compare_with_paper.py`` (prints Markdown). Every number of the README's
"sharp71_equivalent against the paper" section comes from this script.
"""

from __future__ import annotations

import numpy as np

from ttw_core.models import build_model
from ttw_core.params.presets import get_preset
from ttw_core.stability import eigen_sweep

SPEEDS_KMH = (40.0, 65.0, 100.0)
TRAILS_MM = (15, 29, 46)


def _model(ct: int, exact_lag: bool = False):
    from ttw_core.effects import get_effect
    p = get_preset(f"ttw_ct{ct}")
    return build_model(p.model, p.params, effects=[get_effect("tyre_relaxation_lag")()] if exact_lag else [])


def _low_speed_roots(model, speed_kmh: float) -> list[complex]:
    """Roots with Re > 0 (structural zeros left out), plain numpy.linalg.eigvals."""
    lam = np.linalg.eigvals(model.state_matrices([speed_kmh / 3.6])[0][0])
    lam = lam[(np.abs(lam) > 1e-8) & (lam.real > 0) & (lam.imag >= 0)]
    return sorted(lam, key=lambda z: -z.real)


def main() -> None:
    print("| trail | speed km/h | weave f Hz | weave Re 1/s | wobble f Hz | wobble Re 1/s | wobble ζ | capsize Re 1/s |")
    print("|---|---|---|---|---|---|---|---|")
    crit_rows, sweeps = [], {}
    for ct in TRAILS_MM:
        model = _model(ct)
        s = eigen_sweep(model, np.asarray(SPEEDS_KMH) / 3.6)
        sweeps[ct] = s
        for k, v in enumerate(SPEEDS_KMH):
            w, b, c = s.mode("weave"), s.mode("wobble"), s.mode("capsize")
            zeta = -b.real_part_per_s[k] / abs(b.eigenvalues[k])
            print(f"| {ct} mm | {v:.0f} | {w.frequency_hz[k]:.2f} | {w.real_part_per_s[k]:.2f} | "
                  f"{b.frequency_hz[k]:.2f} | {b.real_part_per_s[k]:.2f} | {zeta:.2f} | {c.real_part_per_s[k]:.3f} |")
        start = max(10.0, np.ceil(model.min_speed_mps() * 3.6 * 2 + 1e-9) / 2)   # first 0.5 km/h step above it
        full = eigen_sweep(model, np.arange(start, 120.5, 0.5) / 3.6)
        crit = ", ".join(f"{c.label} {c.direction} at {c.speed_mps * 3.6:.2f} km/h" for c in full.critical_speeds) or "none"
        unstable = [m.label for m in full.modes if m.real_part_per_s[-1] > 0]
        crit_rows.append((ct, model.min_speed_mps() * 3.6, crit, ", ".join(unstable) or "none"))
    print()
    print("| trail | model defined above (km/h) | critical speeds, from 10 km/h (or the first 0.5 km/h step above the limit) to 120 km/h | unstable at 120 km/h |")
    print("|---|---|---|---|")
    for ct, vmin, crit, unstable in crit_rows:
        print(f"| {ct} mm | {vmin:.2f} | {crit} | {unstable} |")

    print()
    print("Castor-trail sensitivity at 65 km/h, 15 mm -> 46 mm (Sect. 5, conclusion 4):")
    k = SPEEDS_KMH.index(65.0)
    for label in ("weave", "wobble"):
        a, b = sweeps[15].mode(label), sweeps[46].mode(label)
        d_re = b.real_part_per_s[k] - a.real_part_per_s[k]
        d_f = b.frequency_hz[k] - a.frequency_hz[k]
        print(f"- {label}: Re {a.real_part_per_s[k]:.2f} -> {b.real_part_per_s[k]:.2f} 1/s "
              f"(Δ {d_re:+.2f}, {abs(d_re / a.real_part_per_s[k]) * 100:.0f} % of its own size), "
              f"f {a.frequency_hz[k]:.2f} -> {b.frequency_hz[k]:.2f} Hz (Δ {d_f:+.2f})")

    print()
    print("Roots with a positive real part at low speed (Fig. 16 picture; exact lag states, the tyre_relaxation_lag "
          "effect, since the quasi-static form is undefined at the lowest speeds; numpy.linalg.eigvals, no tracking):")
    print()
    print("| speed km/h | " + " | ".join(f"{ct} mm" for ct in TRAILS_MM) + " |")
    print("|---|" + "---|" * len(TRAILS_MM))
    models = {ct: _model(ct, exact_lag=True) for ct in TRAILS_MM}
    for v in (5.0, 7.5, 10.0, 12.5, 15.0, 17.5, 20.0, 25.0, 30.0, 35.0, 40.0, 45.0, 50.0, 100.0):
        cells = []
        for ct in TRAILS_MM:
            roots = _low_speed_roots(models[ct], v)
            cells.append(", ".join(f"{z.real:.3f}" + (f" ± {z.imag:.2f}j" if z.imag > 1e-9 else "") for z in roots)
                         or "none (stable)")
        print(f"| {v:g} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
