"""Print the README's table of eigenvalue shifts of each effect (ttw_core.effects) at default strength.

Run: ``python scripts/effect_shifts.py`` (prints Markdown). ttw_ct29 at 65 km/h; each effect's
weave and wobble are the roots nearest to the base model's (plain ``numpy.linalg.eigvals``, no
tracking), and the frame modes are the oscillatory roots the structural effects add.
"""

from __future__ import annotations

import numpy as np

from ttw_core.effects import EFFECTS, get_effect
from ttw_core.models import build_model
from ttw_core.params.presets import get_preset

V = 65 / 3.6
SHOWN = ("speed_dependent_steering_damping", "rider_arms", "frame_lateral_compliance",
         "frame_torsional_compliance", "rider_lean", "tyre_relaxation_lag")


def _roots(effects=()):
    preset = get_preset("ttw_ct29")
    model = build_model(preset.model, preset.params, effects=effects)
    lam = np.linalg.eigvals(model.state_matrices([V])[0][0])
    return lam[lam.imag > 0.5]


def main() -> None:
    base = _roots()
    weave, wobble = base[np.argmin(base.imag)], base[np.argmax(base.imag)]
    f = lambda z: f"{z.real:.3f} {'+' if z.imag >= 0 else '-'} {abs(z.imag):.3f}j"
    print(f"base weave {f(weave)}, wobble {f(wobble)}")
    print()
    print("| effect | weave ΔRe (1/s) | wobble ΔRe (1/s) | wobble Δf (Hz) |")
    print("|---|---|---|---|")
    frame = {}
    for name in SHOWN:
        assert name in EFFECTS, name
        lam = _roots([get_effect(name)()])
        w = lam[np.argmin(np.abs(lam - weave))]
        b = lam[np.argmin(np.abs(lam - wobble))]
        print(f"| `{name}` | {w.real - weave.real:+.3f} | {b.real - wobble.real:+.3f} | "
              f"{(b.imag - wobble.imag) / (2 * np.pi):+.3f} |")
        extra = [z for z in lam if abs(z - w) > 1e-9 and abs(z - b) > 1e-9 and z.imag > 2 * wobble.imag]
        if extra:
            frame[name] = max(extra, key=lambda z: z.imag)
    print()
    for name, z in frame.items():
        fz = z.imag / (2 * np.pi)
        print(f"{name}: frame mode {fz:.1f} Hz = {z.imag / wobble.imag:.2f} x the wobble frequency "
              f"({wobble.imag / (2 * np.pi):.2f} Hz)")


if __name__ == "__main__":
    main()
