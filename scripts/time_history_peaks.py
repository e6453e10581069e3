"""Print the README's steering-impulse figures: peaks of delta and phi_l, linear vs nonlinear.

Run: ``python scripts/time_history_peaks.py``. ttw_ct29 at 65 km/h, a 50 ms half-sine hit of 20 and 200 N m.
"""

import numpy as np
from ttw_core.models import build_model
from ttw_core.params.presets import get_preset
from ttw_core.simulation import HalfSinePulse, simulate
preset = get_preset("ttw_ct29"); model = build_model(preset.model, preset.params)
for peak in (20.0, 200.0):
    hit = HalfSinePulse(peak_Nm=peak, duration_s=0.05)
    runs = {m: simulate(model, 65/3.6, hit, duration_s=3.0, pre_trigger_s=0.2, method=m) for m in ("linear","nonlinear")}
    for m, r in runs.items():
        t = r.time_s; d = np.degrees(r.outputs["steer_angle"]); l = np.degrees(r.outputs["tilt_lever_angle"])
        i = np.argmax(np.abs(d)); 
        # first local max of |phi_l| after hit
        j = np.argmax(np.abs(l[(t>0)&(t<1.0)])); tj = t[(t>0)&(t<1.0)][j]
        print(peak, m, f"delta peak {d[i]:.3f} deg at {t[i]*1000:.0f} ms; phil {l[(t>0)&(t<1.0)][j]:.3f} at {tj:.2f} s; end phil {l[-1]:.3f}")
    dl = runs["linear"]; dn = runs["nonlinear"]
    for ch in ("steer_angle","tilt_lever_angle"):
        a=np.max(np.abs(dl.outputs[ch][dl.time_s<1])); b=np.max(np.abs(dn.outputs[ch][dn.time_s<1]))
        print(peak, ch, f"nonlinear/linear peak ratio {b/a:.4f}")
