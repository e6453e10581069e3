"""Steering-impulse time histories. km/h at the edge, m/s in the core."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from sqlalchemy.orm import Session

from ttw_core import simulation
from ttw_core.models import SpeedError
from ttw_core.units import kmh_to_mps

from ..schemas.simulations import SimulationOut, SteerImpulseRequest
from .analyses import check_speeds, speed_error
from .errors import InvalidRequest
from .parameters import resolve_spec, task_model
from .tasks import Task, TaskContext

if TYPE_CHECKING:  # the container runs this module's tasks; it imports its computation
    from .container import Outcome, Services

#: Nonlinear runs (solve_ivp) cost about this many linear samples per sample when routing to jobs.
NONLINEAR_COST = 5
#: Run-time estimate per linear sample [s] (linear 3 s at 1 kHz: about 1 ms; wide margin).
SIMULATION_S_PER_SAMPLE = 2e-6

#: Which request field a core ValueError is about, from the words in its message.
_FIELDS = ("duration_s", "sample_rate_hz", "pre_trigger_s", "initial_state", "roll_limit_rad", "method", "hold",
           "torque", "speed_mps")


def _field_of(message: str) -> str:
    for name in _FIELDS:
        if name in message:
            return "speed_kmh" if name == "speed_mps" else name
    if "Torque" in message or "Pulse" in message:
        return "torque"
    return "body"


def n_samples(duration_s: float, sample_rate_hz: float, pre_trigger_s: float) -> int:
    return int(math.floor(duration_s * sample_rate_hz * (1 + 1e-12) + 1e-9) + round(pre_trigger_s * sample_rate_hz) + 1)


def _torque(spec: dict | None):
    if spec is None:
        return None
    kind = spec["type"]
    if kind == "half_sine":
        return simulation.HalfSinePulse(spec["peak_Nm"], spec["duration_s"], spec.get("start_s", 0.0))
    if kind == "rectangular":
        return simulation.RectangularPulse(spec["peak_Nm"], spec["duration_s"], spec.get("start_s", 0.0))
    return simulation.SampledTorque(np.asarray(spec["time_s"], float), np.asarray(spec["torque_Nm"], float))


def _series(a) -> list[float]:
    return np.asarray(a, dtype=float).tolist()


def compute_steer_impulse(task: Task, ctx: TaskContext) -> SimulationOut:
    model = task_model(task)
    inp = task.inputs
    speed_mps = float(kmh_to_mps(float(inp["speed_kmh"])))
    try:
        torque = _torque(inp["torque"])
        res = simulation.simulate(model, speed_mps, torque, duration_s=inp["duration_s"],
                                  sample_rate_hz=inp["sample_rate_hz"], pre_trigger_s=inp["pre_trigger_s"],
                                  initial_state=inp["initial_state"], method=inp["method"], hold=inp["hold"],
                                  roll_limit_rad=inp["roll_limit_rad"])
    except SpeedError as exc:   # the core's speed check
        raise speed_error(exc, model, [inp["speed_kmh"]], ("body", "speed_kmh"), single=True) from None
    except np.linalg.LinAlgError as exc:
        raise InvalidRequest.at(["body", "parameters"], f"the model is singular with these parameters ({exc})") from None
    except ValueError as exc:
        field = _field_of(str(exc))
        if field == "body":
            raise InvalidRequest.at(["body", "parameters"], f"the model cannot be simulated with these parameters: {exc}",
                                    "model_error") from None
        raise InvalidRequest.at(["body", field], str(exc)) from None
    except ArithmeticError as exc:  # overflow in the discretisation: absurd parameters
        raise InvalidRequest.at(["body", "parameters"], f"the model cannot be simulated with these parameters: {exc}",
                                "model_error") from None
    ctx.progress(0.9)
    arrays = [res.time_s, res.steer_torque_Nm, *res.outputs.values()]
    if inp["include_states"]:
        arrays += list(res.states.values())
    if not all(np.all(np.isfinite(a)) for a in arrays):
        raise InvalidRequest.at(["body", "parameters"], "the simulation gives non-finite values with these parameters")
    units = dict(res.units)
    if not inp["include_states"]:
        units = {k: v for k, v in units.items() if k in res.outputs or k in ("time_s", "steer_torque_Nm")}
    return SimulationOut(
        model=task.model, method=res.method, hold=res.hold, speed_kmh=float(inp["speed_kmh"]),
        sample_rate_hz=float(res.sample_rate_hz), pre_trigger_s=float(res.pre_trigger_s), n_samples=res.n_samples,
        time_s=_series(res.time_s), steer_torque_Nm=_series(res.steer_torque_Nm),
        outputs={k: _series(v) for k, v in res.outputs.items()},
        states={k: _series(v) for k, v in res.states.items()} if inp["include_states"] else None,
        units=units, terminated=bool(res.terminated), termination_reason=res.termination_reason,
        termination_time_s=None if res.termination_time_s is None else float(res.termination_time_s),
        cached=False)


def run_steer_impulse(session: Session, services: Services, request: SteerImpulseRequest, *,
                      background: bool) -> Outcome:
    settings = services.settings
    resolved = resolve_spec(session, request)
    n = n_samples(request.duration_s, request.sample_rate_hz, request.pre_trigger_s)
    if n > settings.max_simulation_samples:
        raise InvalidRequest.at(["body", "duration_s"], f"(pre_trigger_s + duration_s) x sample_rate_hz gives {n} "
                                                         f"samples, more than the limit of {settings.max_simulation_samples} "
                                                         "(TTW_MAX_SIMULATION_SAMPLES)")
    if request.torque is not None and request.torque.type == "sampled":
        t = request.torque.time_s
        k = next((i for i in range(1, len(t)) if t[i] <= t[i - 1]), None)
        if k is not None:
            raise InvalidRequest.at(["body", "torque", "time_s", k], "time_s must be strictly increasing")
    inputs = {
        "speed_kmh": float(request.speed_kmh),
        "torque": None if request.torque is None else request.torque.model_dump(mode="json"),
        "duration_s": float(request.duration_s), "sample_rate_hz": float(request.sample_rate_hz),
        "pre_trigger_s": float(request.pre_trigger_s),
        "initial_state": None if request.initial_state is None else {k: float(v) for k, v in request.initial_state.items()},
        "method": request.method, "hold": request.hold,
        "roll_limit_rad": None if request.roll_limit_rad is None else float(request.roll_limit_rad),
        "include_states": bool(request.include_states),
    }
    task = resolved.task("steer-impulse", inputs)
    cost = n * (NONLINEAR_COST if request.method == "nonlinear" else 1)

    def precheck() -> None:
        model = task.built
        check_speeds(model, [request.speed_kmh], ("body", "speed_kmh"), single=True)
        if request.method == "nonlinear" and not model.has_nonlinear:
            raise InvalidRequest.at(["body", "method"], f"model {model.name!r} has no nonlinear formulation; use 'linear'")

    return services.execute(session, task, background=background, size=cost, precheck=precheck,
                            cost_s=SIMULATION_S_PER_SAMPLE * cost)
