"""Time histories of the steering-impulse track test (Amati et al. 2011, Sect. 4, Figs 10-12).

Straight running at constant speed; the rider lets go of the handlebar and hits
it; the steer angle delta and the tilting-lever angle phi_l are recorded at
1 kHz. :func:`simulate` reproduces the test for any registered model, linearly
(exact ZOH/FOH discretisation, :mod:`.linear`) or nonlinearly (the model's
:class:`~ttw_core.models.base.NonlinearSystem` through ``solve_ivp``,
:mod:`.nonlinear`).

Conventions
-----------
* Time axis: ``t = 0`` is the trigger. Samples are ``t_k = k / sample_rate_hz``
  for ``k = -round(pre_trigger_s * rate) ... floor(duration_s * rate)``; the
  torque inputs' ``start_s`` is on this axis; ``initial_state`` is the state at
  the first sample (``t = -pre_trigger_s``).
* Input: the torque is sampled on the grid and held between samples, ZOH
  (constant) or FOH (linear, default). *Both* paths apply exactly this held
  signal, so linear and nonlinear results differ by the model only. FOH of the
  paper's 50 ms half-sine at 1 kHz departs from the continuous pulse by at most
  ``(pi h / T)^2 / 8 = 4.9e-4`` of its peak; the response to it differs from the
  continuous-pulse response by 3.3e-4 of its peak (ZOH: 1.6 %, half a sample of
  delay), see ``tests/core/simulation/test_simulation_linear.py``.
* Outputs (SI, radians) come from the model: ``steer_angle`` delta,
  ``roll_angle`` phi, and where defined ``tilt_lever_angle``, ``yaw_rate``,
  ``lateral_velocity``. For the TTW models ``phi_l = tilt_lever_ratio * phi``
  (``EquivalentMotorcycleParameters.tilt_lever_ratio``, default 5/6 after
  Sect. 4, which says only that the two are "related by a fixed ratio (5/6)";
  phi_l takes the sign of phi, positive leaning right).
* Capsize: a run stops when ``|roll| > roll_limit_rad`` (both paths) and says
  so (``'capsized at t = 3.20 s (|roll| > 1.0 rad)'``); the arrays end at the
  last sample before.
* Linear vs nonlinear for sharp71_equivalent: its own linear matrices carry the
  quasi-static tyre lag of Appendix 2; its nonlinear system has exact lag states.
  The linearisation of the nonlinear path is the model with the
  ``tyre_relaxation_lag`` effect; the quasi-static model differs from it by
  O((|lambda| sigma / V)^2): 1.7e-3 of the steer response at 65 km/h.

Example
-------
>>> from ttw_core.models import build_model
>>> from ttw_core.params.presets import get_preset
>>> preset = get_preset("ttw_ct29")
>>> model = build_model(preset.model, preset.params)
>>> res = simulate(model, 65 / 3.6, HalfSinePulse(20.0, 0.05), duration_s=3.0)
>>> res.time_s.shape, sorted(res.outputs)[:2]
((3001,), ['lateral_velocity', 'roll_angle'])
>>> round(float(abs(res.outputs["steer_angle"]).max()), 4)   # rad, at t = 0.058 s
0.0155
"""

from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np

from ..models.base import Model, SpeedError
from .inputs import (MAX_SAMPLES, HalfSinePulse, RectangularPulse, SampledTorque, TorqueInput, sample_torque,
                     time_grid)
from .linear import HOLDS, discretise, simulate_linear
from .nonlinear import simulate_nonlinear
from .result import SimulationResult, capsize_reason, format_limit

METHODS = ("linear", "nonlinear")
STEER_INPUT = "steer_torque"

#: Units of the standard outputs when a model does not state them.
OUTPUT_UNITS = {"steer_angle": "rad", "roll_angle": "rad", "tilt_lever_angle": "rad", "yaw_rate": "rad/s",
                "lateral_velocity": "m/s"}


def simulate(model: Model, speed_mps: float, torque: Any = None, *, duration_s: float,
             sample_rate_hz: float = 1000.0, pre_trigger_s: float = 0.0,
             initial_state: Any = None, method: str = "linear", hold: str = "foh",
             roll_limit_rad: float | None = 1.0, rtol: float | None = None, atol: float = 1e-9) -> SimulationResult:
    """Simulate the steering-impulse track test (Amati 2011 Sect. 4).

    Parameters
    ----------
    model : any registered model (with its effects).
    speed_mps : constant forward speed [m/s], > 0.
    torque : :class:`HalfSinePulse`, :class:`RectangularPulse`, :class:`SampledTorque`
        (or anything with ``.torque(t_s)``), a 1-D series of N samples on the
        simulation grid [N m], or None (free response from ``initial_state``).
    duration_s : record length after the trigger [s], > 0.
    sample_rate_hz : output (and input) sample rate [Hz]; 1 kHz as in Sect. 4.
    pre_trigger_s : record length before the trigger [s], >= 0 (rounded to whole samples).
    initial_state : state at ``t = -pre_trigger_s``: an (n,) array in the order of
        the path's state names (``model.state_names`` for ``'linear'``,
        ``model.nonlinear_system(V).state_names`` for ``'nonlinear'``) or a dict
        name -> value (missing states are 0). Default: straight running (zeros).
    method : ``'linear'`` (exact discretisation; one matrix exponential per call)
        or ``'nonlinear'`` (``solve_ivp`` on the model's nonlinear system).
    hold : how the torque samples are read between samples: ``'foh'`` (linear,
        default; matches ``scipy.signal.lsim``) or ``'zoh'`` (constant; exact for a
        rectangular pulse whose edges are sample instants).
    roll_limit_rad : stop the run when ``|roll angle|`` exceeds it [rad] (None: never).
    rtol, atol : integrator tolerances (nonlinear path only; atol in state units). rtol None: the
        integrator's default (solve_ivp 1e-6; the multibody model's linear-split integrator 1e-4,
        :data:`ttw_core.simulation.nonlinear.SOLVE_IVP_RTOL` / ``SPLIT_RTOL``).

    Returns
    -------
    SimulationResult
        time, applied torque, named outputs and states, units, termination status.

    Raises
    ------
    ValueError (or :class:`~ttw_core.models.base.SpeedError`) naming the argument:
    ``duration_s``, ``sample_rate_hz``, ``pre_trigger_s`` (non-finite, non-positive,
    more than 10 million samples), ``speed_mps`` (<= 0, NaN, outside the model's
    range), ``torque`` (wrong type or length, NaN), ``initial_state``, ``method``
    (unknown, or ``'nonlinear'`` for a model without a nonlinear formulation),
    ``hold``, ``roll_limit_rad``, ``rtol``/``atol``.
    """
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    if hold not in HOLDS:
        raise ValueError(f"hold must be one of {HOLDS}, got {hold!r}")
    speed = _check_speed(model, speed_mps)
    time_s = time_grid(duration_s, sample_rate_hz, pre_trigger_s)
    u = sample_torque(torque, time_s)
    limit = _check_roll_limit(roll_limit_rad)
    tolerances = (None if rtol is None else _check_tolerance("rtol", rtol)), _check_tolerance("atol", atol)
    if method == "linear":
        run = _run_linear(model, speed, time_s, 1.0 / float(sample_rate_hz), u, initial_state, hold, limit)
    else:
        run = _run_nonlinear(model, speed, time_s, u, initial_state, hold, limit, *tolerances)
    names, state_units, X, outputs, units, k_end, stop_time, reason = run
    units = {"time_s": "s", "steer_torque_Nm": "N m", **units, **dict(zip(names, state_units))}
    return SimulationResult(
        model_name=model.name, effects=tuple(e.name for e in model.effects), method=method, hold=hold,
        speed_mps=speed, sample_rate_hz=float(sample_rate_hz), pre_trigger_s=abs(float(time_s[0])),
        time_s=time_s[:k_end], steer_torque_Nm=u[:k_end], outputs=outputs,
        states={name: X[i, :k_end] for i, name in enumerate(names)}, units=units,
        terminated=reason is not None, termination_reason=reason, termination_time_s=stop_time)


def _run_linear(model: Model, speed: float, time_s: np.ndarray, h: float, u: np.ndarray, initial_state: Any,
                hold: str, limit: float):
    A, B = model.state_matrices([speed])
    out_names, out_units, Cy = model.output_matrix(speed)
    names = model.state_names
    x0 = _initial_state(initial_state, names, np.zeros(len(names)))
    roll = out_names.index("roll_angle")
    _check_initial_roll(float(Cy[roll] @ x0), limit)
    X = simulate_linear(A[0], B[0][:, _input_index(model.input_names)], x0, u, h, hold)
    Y = Cy @ X
    k_end, stop_time, reason = _linear_stop(time_s, Y[roll], X, limit)
    outputs = {name: Y[i, :k_end] for i, name in enumerate(out_names)}
    return names, model.state_units, X, outputs, dict(zip(out_names, out_units)), k_end, stop_time, reason


def _run_nonlinear(model: Model, speed: float, time_s: np.ndarray, u: np.ndarray, initial_state: Any, hold: str,
                   limit: float, rtol: float | None, atol: float):
    system = _nonlinear_system(model, speed)
    names = tuple(system.state_names)
    default = np.zeros(len(names)) if system.initial_state is None else np.asarray(system.initial_state, float)
    x0 = _initial_state(initial_state, names, default)

    def roll_of(x: np.ndarray) -> float:
        return float(np.asarray(system.outputs(x[:, None])["roll_angle"]).ravel()[0])

    roll_index = names.index(model.roll_dof) if model.roll_dof in names else None
    _check_initial_roll(float(x0[roll_index]) if roll_index is not None else roll_of(x0), limit)
    run = simulate_nonlinear(system, time_s, u, x0, hold=hold, input_index=_input_index(system.input_names),
                             roll_index=roll_index, roll_fn=roll_of, roll_limit_rad=limit, rtol=rtol, atol=atol)
    reason = None
    if run.kind == "capsize":
        reason = capsize_reason(run.stop_time_s, limit)
    elif run.kind == "failure":
        reason = f"integration failed at t = {run.stop_time_s:.2f} s: {run.message}"
    outputs = {name: np.asarray(val, dtype=float).reshape(-1) for name, val in system.outputs(run.x).items()}
    model_units = dict(zip(*model.output_matrix(speed)[:2]))
    units = {name: model_units.get(name, OUTPUT_UNITS.get(name, "")) for name in outputs}
    return (names, tuple(system.state_units), run.x, outputs, units, run.n_samples, run.stop_time_s, reason)


# -- argument checks -----------------------------------------------------------------

def _check_speed(model: Model, speed_mps: Any) -> float:
    try:
        v = float(speed_mps)
    except (TypeError, ValueError):
        raise ValueError(f"speed_mps: expected a number, got {speed_mps!r}") from None
    if not math.isfinite(v) or v <= 0:
        raise SpeedError(f"speed_mps must be finite and > 0, got {v}")
    try:
        model.check_speeds([v], name="speed_mps")
    except SpeedError as exc:
        raise SpeedError(str(exc).replace("speed_mps[0]", "speed_mps", 1)) from None
    return v


def _check_tolerance(name: str, value: Any) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a number, got {value!r}") from None
    if not (math.isfinite(x) and x > 0):
        raise ValueError(f"{name} must be finite and > 0, got {x}")
    return x


def _check_roll_limit(roll_limit_rad: Any) -> float:
    if roll_limit_rad is None:
        return math.inf
    try:
        lim = float(roll_limit_rad)
    except (TypeError, ValueError):
        raise ValueError(f"roll_limit_rad: expected a number or None, got {roll_limit_rad!r}") from None
    if math.isnan(lim) or lim <= 0:
        raise ValueError(f"roll_limit_rad must be > 0 (or None for no limit), got {lim}")
    return lim


def _check_initial_roll(roll: float, limit: float) -> None:
    if not abs(roll) < limit:
        raise ValueError(f"initial_state: |roll| = {abs(roll):.4g} rad is already beyond roll_limit_rad = "
                         f"{format_limit(limit)} rad")


def _input_index(input_names: tuple[str, ...]) -> int:
    names = tuple(input_names)
    if STEER_INPUT in names:
        return names.index(STEER_INPUT)
    if len(names) == 1:
        return 0
    raise ValueError(f"model inputs {names} have no {STEER_INPUT!r} input")


def _initial_state(value: Any, names: tuple[str, ...], default: np.ndarray) -> np.ndarray:
    x = np.array(default, dtype=float)
    if value is None:
        return x
    if isinstance(value, Mapping):
        for key, val in value.items():
            if key not in names:
                raise ValueError(f"initial_state: unknown state {key!r}; states are {names}")
            try:
                fv = float(val)
            except (TypeError, ValueError):
                raise ValueError(f"initial_state[{key!r}]: expected a number, got {val!r}") from None
            if not math.isfinite(fv):
                raise ValueError(f"initial_state[{key!r}] must be finite, got {fv}")
            x[names.index(key)] = fv
        return x
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError("initial_state: expected an array of numbers or a dict state name -> value") from None
    if arr.shape != (len(names),):
        raise ValueError(f"initial_state: expected shape ({len(names)},) for states {names}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        i = int(np.flatnonzero(~np.isfinite(arr))[0])
        raise ValueError(f"initial_state[{i}] ({names[i]}) must be finite, got {arr[i]}")
    return arr


def _nonlinear_system(model: Model, speed: float):
    if not model.has_nonlinear:
        raise ValueError(f"method='nonlinear': model {model.name!r} has no nonlinear formulation; "
                         "use method='linear'")
    try:
        return model.nonlinear_system(speed)
    except NotImplementedError as exc:
        raise ValueError(f"method='nonlinear': {exc}") from None


def _linear_stop(time_s: np.ndarray, roll: np.ndarray, X: np.ndarray, limit: float):
    """(samples kept, stop time, reason) for a linear run: stop at |roll| > limit or a non-finite state."""
    N = time_s.size
    over = np.abs(roll) > limit
    bad = ~np.isfinite(X).all(axis=0)
    first_over = int(np.argmax(over)) if over.any() else N
    first_bad = int(np.argmax(bad)) if bad.any() else N
    if first_over >= N and first_bad >= N:
        return N, None, None
    if first_over <= first_bad:
        k = first_over
        r0, r1 = abs(roll[k - 1]), abs(roll[k])
        t_cross = float(time_s[k - 1] + (limit - r0) / (r1 - r0) * (time_s[k] - time_s[k - 1]))
        return k, t_cross, capsize_reason(t_cross, limit)
    k = first_bad
    return k, float(time_s[k]), f"diverged at t = {time_s[k]:.2f} s (state no longer finite)"


__all__ = ["simulate", "SimulationResult", "HalfSinePulse", "RectangularPulse", "SampledTorque", "TorqueInput",
           "time_grid", "sample_torque", "discretise", "MAX_SAMPLES", "METHODS", "HOLDS"]
