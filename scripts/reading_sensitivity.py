"""How much each contested reading of Appendix 2 moves weave and wobble (ttw_ct29, 65 km/h).

Run: ``python scripts/reading_sensitivity.py`` (prints Markdown). Each row changes one
reading of the scrambled Eq. A12-A14 against ours and reports the shifted roots.
"""

from __future__ import annotations

import numpy as np

from ttw_core.models.sharp71 import Sharp71Equivalent
from ttw_core.params.presets import get_preset

V = 65 / 3.6


class _Variant(Sharp71Equivalent):
    tweak = None

    def second_order(self, speeds_mps):
        M, C, K, F = super().second_order(speeds_mps)
        M, C, K = M.copy(), C.copy(), K.copy()
        type(self).tweak(self.params, M, C, K, speeds_mps)
        return M, C, K, F


def _roots(model):
    lam = np.linalg.eigvals(model.state_matrices([V])[0][0])
    osc = np.sort_complex(lam[lam.imag > 0.5])
    real = lam[(np.abs(lam.imag) <= 0.5) & (np.abs(lam) > 1e-9)]  # structural zeros excluded
    return osc, real[np.argmax(real.real)]


def variant(name, fn):
    cls = type(name, (_Variant,), {"tweak": staticmethod(fn)})
    return cls(get_preset("ttw_ct29").params)


def main() -> None:
    p = get_preset("ttw_ct29").params
    mh2 = p.total_mass_kg * p.h_m ** 2
    base = Sharp71Equivalent(p)
    rows = [("ours: Jx about the ground line, Jxz the product integral(x z dm)", base)]
    # Readings of the data, changed through the parameters (the model is unchanged):
    rows.append(("Jx read as central (M33 = Jx + m h^2)", Sharp71Equivalent(p.with_overrides(Jx_kgm2=p.Jx_kgm2 + mh2))))
    rows.append(("Jxz read as the z-up tensor entry (yaw-roll entry -19.62)",
                 Sharp71Equivalent(p.with_overrides(Jxz_kgm2=-p.Jxz_kgm2))))
    rows.append(("both (the previous baseline)",
                 Sharp71Equivalent(p.with_overrides(Jx_kgm2=p.Jx_kgm2 + mh2, Jxz_kgm2=-p.Jxz_kgm2))))
    # Readings of the printed equations, changed in the matrices:
    rows.append(("printed M44 = J1x",
                 variant("c", lambda p, M, C, K, v: M.__setitem__((slice(None), 3, 3), M[:, 3, 3] - p.front_Jz_kgm2 - p.front_mass_kg * p.e_m ** 2 + p.front_Jx_kgm2))))
    rows.append(("printed K33: migration counted twice",
                 variant("d", lambda p, M, C, K, v: K.__setitem__((slice(None), 2, 2), K[:, 2, 2] + p.total_mass_kg * p.gravity_mps2 * p.crown_radius_m))))
    print("| reading | weave | wobble | largest real root |")
    print("|---|---|---|---|")
    for name, model in rows:
        try:
            osc, real = _roots(model)
        except Exception as exc:  # a reading may make the model singular
            print(f"| {name} | {exc} | | |")
            continue
        f = lambda z: f"{z.real:.2f} {'+' if z.imag >= 0 else '-'} {abs(z.imag):.2f}j"
        print(f"| {name} | {f(osc[-1]) if len(osc) > 1 else '-'} | {f(osc[0])} | {real.real:.3f} |")


if __name__ == "__main__":
    main()
