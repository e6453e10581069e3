"""Realistic steering-impulse track logs with a known truth, for testing the automatic Eq. 9 fit.

Written independently of ``ttw_core.fitting`` and ``ttw_core.io`` detection: the only
library pieces used are the model's state matrices (the truth) and ``TrackLog`` (the
container the fit reads).

A log (Amati et al. 2011, Sect. 4, Figs. 10-12) is made as follows:

* truth: the ``sharp71_equivalent`` model of a TTW preset (``ttw_ct15/29/46``) at a
  speed, ``x' = A x + B u`` from :meth:`Model.state_matrices`, integrated by
  ``scipy.integrate.solve_ivp`` (DOP853, rtol 1e-10) on a *continuous* half-sine
  steering torque of random peak (15-30 N m, random sign), duration (30-80 ms) and
  start (0.3-0.9 s after the record starts: a quiet pre-trigger of unknown length),
  output at the 1 kHz sample times (the integration is split at the pulse's ends);
* channels: ``steer_angle`` = delta and ``tilt_lever_angle`` = 5/6 phi (the lever
  ratio of the paper's test vehicle); no torque channel;
* sensors: offset N(0, 2 mrad), drift N(0, 0.5 mrad/s), noise of 1.5 % of the
  channel's peak, white or AR(1) (``rho``; the same marginal variance), then
  12-bit quantisation over 110 deg;
* the capsize root of the model (positive for 15 and 29 mm) drifts the roll.

The truth's poles are the eigenvalues of A at the speed: weave is the lowest-
frequency complex pair, wobble the highest.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.integrate

from ttw_core.io import TrackLog
from ttw_core.models import build_model
from ttw_core.params.presets import get_preset

RATE_HZ = 1000.0
POT_RANGE_RAD = math.radians(110.0)
ADC_BITS = 12
LEVER_RATIO = 5.0 / 6.0
PRESETS = ("ttw_ct15", "ttw_ct29", "ttw_ct46")
#: Sensor noise sd as a fraction of the channel's clean peak.
NOISE_FRACTION = 0.015


@dataclass(frozen=True)
class Truth:
    preset: str
    speed_kmh: float
    weave: complex           # pole [1/s], -sigma + j omega_d
    wobble: complex
    real_poles: tuple[float, ...]
    hit_time_s: float        # start of the torque pulse [s] (record time base)
    pulse_duration_s: float
    pulse_peak_Nm: float
    noise: str
    rho: float


_MODELS: dict[str, object] = {}


def _model(preset: str):
    if preset not in _MODELS:
        p = get_preset(preset)
        _MODELS[preset] = build_model(p.model, p.params)
    return _MODELS[preset]


def truth_poles(preset: str, speed_kmh: float) -> tuple[complex, complex, tuple[float, ...]]:
    """(weave, wobble, real poles) of the truth: eigenvalues of the state matrix A."""
    A, _ = _model(preset).state_matrices([speed_kmh / 3.6])
    ev = np.linalg.eigvals(A[0])
    cplx = sorted((e for e in ev if e.imag > 1e-6), key=lambda e: e.imag)
    reals = tuple(sorted(float(e.real) for e in ev if abs(e.imag) <= 1e-6 and abs(e) > 1e-9))
    return complex(cplx[0]), complex(cplx[-1]), reals


def _ar1(rng, n, sd, rho):
    w = rng.normal(0.0, sd * math.sqrt(1.0 - rho ** 2), n)
    e = np.empty(n)
    e[0] = rng.normal(0.0, sd)
    for i in range(1, n):
        e[i] = rho * e[i - 1] + w[i]
    return e


def make_log(seed: int, preset: str, speed_kmh: float, *, noise: str = "white", rho: float = 0.9,
             duration_s: float = 4.0, noise_fraction: float = NOISE_FRACTION) -> tuple[TrackLog, Truth]:
    """One realistic log and its truth (deterministic in ``seed``)."""
    rng = np.random.default_rng(seed)
    model = _model(preset)
    A, B = model.state_matrices([speed_kmh / 3.6])
    A, b = A[0], B[0][:, 0]
    names = model.state_names
    i_delta, i_phi = names.index("delta"), names.index("phi")

    peak = float(rng.uniform(15.0, 30.0) * rng.choice([-1.0, 1.0]))
    dur = float(rng.uniform(0.03, 0.08))
    start = float(rng.uniform(0.3, 0.9))
    t = np.arange(int(round(duration_s * RATE_HZ)) + 1) / RATE_HZ

    def u(tt):
        return peak * math.sin(math.pi * (tt - start) / dur) if start <= tt <= start + dur else 0.0

    def rhs(tt, x):
        return A @ x + b * u(tt)

    X = np.zeros((A.shape[0], t.size))
    x = np.zeros(A.shape[0])
    for a, c in ((start, start + dur), (start + dur, t[-1])):
        sel = (t > a) & (t <= c)
        t_eval = np.append(t[sel], c) if not (sel.any() and t[sel][-1] == c) else t[sel]
        sol = scipy.integrate.solve_ivp(rhs, (a, c), x, method="DOP853", t_eval=t_eval, rtol=1e-10, atol=1e-13)
        assert sol.success, sol.message
        X[:, sel] = sol.y[:, :int(sel.sum())]
        x = sol.y[:, -1]
    clean = {"steer_angle": X[i_delta], "tilt_lever_angle": LEVER_RATIO * X[i_phi]}
    step = POT_RANGE_RAD / 2 ** ADC_BITS
    channels = {}
    for name, y in clean.items():
        sd = noise_fraction * float(np.max(np.abs(y)))
        e = rng.normal(0.0, sd, t.size) if noise == "white" else _ar1(rng, t.size, sd, rho)
        meas = y + rng.normal(0.0, 0.002) + rng.normal(0.0, 0.0005) * t + e
        channels[name] = np.round(meas / step) * step
    weave, wobble, reals = truth_poles(preset, speed_kmh)
    log = TrackLog(time_s=t, channels=channels, speed_mps=speed_kmh / 3.6,
                   castor_trail_m=get_preset(preset).params.castor_trail_m, name=f"{preset}_{speed_kmh:.0f}_{seed}")
    return log, Truth(preset, float(speed_kmh), weave, wobble, reals, start, dur, peak, noise, rho)


def log_set(n_logs: int, *, seed: int = 0, speeds_kmh=(30.0, 100.0), noise: str = "white", rho: float = 0.9):
    """``n_logs`` logs cycling over the three trails, speeds spread evenly over the range."""
    rng = np.random.default_rng(seed)
    speeds = np.linspace(speeds_kmh[0], speeds_kmh[1], n_logs)
    out = []
    for i, v in enumerate(speeds):
        out.append(make_log(int(rng.integers(2 ** 31)), PRESETS[i % 3], float(v), noise=noise, rho=rho))
    return out


def mode_error(est_freq_hz: float, est_decay: float, pole: complex) -> tuple[float, float]:
    """Relative errors (frequency, decay rate) of an estimate against a truth pole."""
    f = pole.imag / (2 * math.pi)
    s = -pole.real
    return abs(est_freq_hz - f) / f, abs(est_decay - s) / abs(s)
