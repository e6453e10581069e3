"""Print the README's comparison of sharp71_equivalent with Amati et al. (2011).

Run: ``python scripts/compare_with_paper.py`` (prints Markdown).
"""

from __future__ import annotations

import numpy as np

from ttw_core.models import build_model
from ttw_core.params.presets import get_preset
from ttw_core.stability import eigen_sweep

SPEEDS_KMH = (40.0, 65.0, 100.0)


def main() -> None:
    print("| trail | speed km/h | weave f Hz | weave Re 1/s | wobble f Hz | wobble Re 1/s | capsize Re 1/s |")
    print("|---|---|---|---|---|---|---|")
    crit_rows = []
    for ct in (15, 29, 46):
        p = get_preset(f"ttw_ct{ct}")
        model = build_model(p.model, p.params)
        s = eigen_sweep(model, np.asarray(SPEEDS_KMH) / 3.6)
        for k, v in enumerate(SPEEDS_KMH):
            w, b, c = s.mode("weave"), s.mode("wobble"), s.mode("capsize")
            print(f"| {ct} mm | {v:.0f} | {w.frequency_hz[k]:.2f} | {w.real_part_per_s[k]:.2f} | "
                  f"{b.frequency_hz[k]:.2f} | {b.real_part_per_s[k]:.2f} | {c.real_part_per_s[k]:.3f} |")
        full = eigen_sweep(model, np.arange(10.0, 120.5, 0.5) / 3.6)
        crit = ", ".join(f"{c.label} {c.direction} at {c.speed_mps * 3.6:.2f} km/h" for c in full.critical_speeds) or "none"
        unstable = [m.label for m in full.modes if m.real_part_per_s[-1] > 0]
        crit_rows.append((ct, model.min_speed_mps() * 3.6, crit, ", ".join(unstable) or "none"))
    print()
    print("| trail | model defined above (km/h) | critical speeds, 10-120 km/h | unstable at 120 km/h |")
    print("|---|---|---|---|")
    for ct, vmin, crit, unstable in crit_rows:
        print(f"| {ct} mm | {vmin:.2f} | {crit} | {unstable} |")


if __name__ == "__main__":
    main()
