"""simulate(): interface, result shape and bad input (every argument named in its error)."""

from __future__ import annotations

import inspect
import json
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from ttw_core.models import build_model
from ttw_core.models.base import SpeedError
from ttw_core.params.presets import get_preset
from ttw_core.simulation import HalfSinePulse, RectangularPulse, SimulationResult, simulate

V65 = 65 / 3.6
PULSE = HalfSinePulse(20.0, 0.05)


@pytest.fixture(scope="module")
def model():
    p = get_preset("ttw_ct29")
    return build_model(p.model, p.params)


@pytest.fixture(scope="module", params=["linear", "nonlinear"])
def result(request, model) -> SimulationResult:
    return simulate(model, V65, HalfSinePulse(20.0, 0.05, start_s=0.0), duration_s=1.0, pre_trigger_s=0.1,
                    method=request.param)


def test_signature_is_the_public_contract():
    sig = inspect.signature(simulate)
    assert list(sig.parameters)[:3] == ["model", "speed_mps", "torque"]
    kw = {n: p.default for n, p in sig.parameters.items() if p.kind is inspect.Parameter.KEYWORD_ONLY}
    assert kw["sample_rate_hz"] == 1000.0 and kw["pre_trigger_s"] == 0.0 and kw["initial_state"] is None
    assert kw["method"] == "linear" and kw["hold"] in ("zoh", "foh") and "roll_limit_rad" in kw
    assert kw["duration_s"] is inspect.Parameter.empty


def test_result_shapes_units_and_time_axis(result, model):
    n = 1101  # 0.1 s pre-trigger + 1.0 s at 1 kHz, both ends
    assert result.n_samples == n and result.time_s.shape == (n,) and result.steer_torque_Nm.shape == (n,)
    assert result.time_s[0] == pytest.approx(-0.1) and result.time_s[-1] == pytest.approx(1.0)
    assert result.pre_trigger_s == pytest.approx(0.1) and result.sample_rate_hz == 1000.0
    assert result.model_name == "sharp71_equivalent" and result.speed_mps == V65 and not result.terminated
    assert set(result.outputs) == {"steer_angle", "roll_angle", "tilt_lever_angle", "yaw_rate", "lateral_velocity"}
    assert all(a.shape == (n,) for a in (*result.outputs.values(), *result.states.values()))
    assert {"delta", "phi", "y", "psi", "delta_dot"} <= set(result.states)
    assert result.units["steer_angle"] == "rad" and result.units["yaw_rate"] == "rad/s"
    assert result.units["lateral_velocity"] == "m/s" and result.units["time_s"] == "s"
    assert result.units["steer_torque_Nm"] == "N m" and result.units["y"] == "m"
    assert set(result.outputs) | set(result.states) | {"time_s", "steer_torque_Nm"} == set(result.units)


def test_torque_start_is_on_the_time_axis(result):
    """The pulse starts at t = 0 (the trigger); nothing moves before it."""
    on = np.flatnonzero(result.steer_torque_Nm)
    assert result.time_s[on[0]] == pytest.approx(0.001) and result.time_s[on[-1]] == pytest.approx(0.049)
    assert result.steer_torque_Nm.max() == pytest.approx(20.0)
    pre = result.time_s <= 0.0
    assert np.all(result.outputs["steer_angle"][pre] == 0.0)
    assert np.abs(result.outputs["steer_angle"][~pre]).max() > 1e-3


def test_tilt_lever_angle_is_ratio_times_roll(result, model):
    """Sect. 4: phi_l = (5/6) phi (tilt_lever_ratio, free tilting with rigid shock absorbers)."""
    assert model.params.tilt_lever_ratio == pytest.approx(5 / 6)
    assert_allclose(result.outputs["tilt_lever_angle"], 5 / 6 * result.outputs["roll_angle"], rtol=1e-12)
    assert_allclose(result.outputs["roll_angle"], result.states["phi"])
    assert_allclose(result.outputs["steer_angle"], result.states["delta"])


def test_result_is_read_only(result):
    with pytest.raises(Exception):
        result.method = "other"
    with pytest.raises(ValueError):
        result.time_s[0] = 1.0
    with pytest.raises(ValueError):
        result.outputs["steer_angle"][0] = 1.0
    with pytest.raises(TypeError):
        result.outputs["new"] = np.zeros(3)


def test_to_dict_is_json(result):
    d = json.loads(json.dumps(result.to_dict(), allow_nan=False))
    assert d["method"] == result.method and d["terminated"] is False and d["termination_reason"] is None
    assert len(d["time_s"]) == result.n_samples and len(d["outputs"]["tilt_lever_angle"]) == result.n_samples
    assert d["units"]["roll_angle"] == "rad" and d["model_name"] == "sharp71_equivalent"


def test_initial_state_dict_equals_array(model):
    x0 = np.zeros(8)
    x0[model.state_names.index("phi")] = 0.01
    x0[model.state_names.index("delta_dot")] = -0.02
    a = simulate(model, V65, None, duration_s=0.5, initial_state=x0)
    b = simulate(model, V65, None, duration_s=0.5, initial_state={"phi": 0.01, "delta_dot": -0.02})
    assert_allclose(a.outputs["roll_angle"], b.outputs["roll_angle"], rtol=0, atol=0)
    assert a.states["phi"][0] == 0.01


def test_linear_and_nonlinear_share_the_interface(model):
    lin = simulate(model, V65, RectangularPulse(5.0, 0.02), duration_s=0.5, hold="zoh")
    nl = simulate(model, V65, RectangularPulse(5.0, 0.02), duration_s=0.5, hold="zoh", method="nonlinear")
    assert set(lin.outputs) == set(nl.outputs) and lin.hold == nl.hold == "zoh"
    assert_allclose(lin.steer_torque_Nm, nl.steer_torque_Nm)
    # nonlinear states: the linear ones plus the lagged slips (exact Eq. A10)
    assert set(nl.states) - set(lin.states) == {"front_slip_lagged", "rear_slip_lagged"}


# -- bad input ---------------------------------------------------------------------------

BAD = [
    (dict(duration_s=0.0), "duration_s"),
    (dict(duration_s=-1.0), "duration_s"),
    (dict(duration_s=math.nan), "duration_s"),
    (dict(sample_rate_hz=0.0), "sample_rate_hz"),
    (dict(sample_rate_hz=-1000.0), "sample_rate_hz"),
    (dict(sample_rate_hz=math.nan), "sample_rate_hz"),
    (dict(duration_s=20_000.0), "sample_rate_hz"),             # 20 million samples
    (dict(duration_s=1.0, sample_rate_hz=2e7), "sample_rate_hz"),
    (dict(pre_trigger_s=-0.5), "pre_trigger_s"),
    (dict(pre_trigger_s=math.inf), "pre_trigger_s"),
    (dict(speed_mps=0.0), "speed_mps"),
    (dict(speed_mps=-3.0), "speed_mps"),
    (dict(speed_mps=math.nan), "speed_mps"),
    (dict(speed_mps="fast"), "speed_mps"),
    (dict(speed_mps=1.0), "speed_mps"),                        # below sharp71's 2.41 m/s
    (dict(torque=np.zeros(10)), "torque"),                     # wrong length (grid has 1001)
    (dict(torque=np.r_[np.zeros(1000), np.nan]), "torque"),
    (dict(torque="half-sine"), "torque"),
    (dict(torque=20.0), "torque"),
    (dict(initial_state=np.zeros(7)), "initial_state"),
    (dict(initial_state=np.full(8, np.nan)), "initial_state"),
    (dict(initial_state={"theta": 0.1}), "initial_state"),
    (dict(initial_state={"phi": math.inf}), "initial_state"),
    (dict(initial_state={"phi": "x"}), "initial_state"),
    (dict(initial_state={"phi": 2.0}), "initial_state"),        # beyond roll_limit_rad = 1 rad
    (dict(initial_state=np.zeros(8), method="nonlinear"), "initial_state"),  # nonlinear has 10 states
    (dict(method="exact"), "method"),
    (dict(hold="cubic"), "hold"),
    (dict(roll_limit_rad=0.0), "roll_limit_rad"),
    (dict(roll_limit_rad=math.nan), "roll_limit_rad"),
    (dict(roll_limit_rad="big"), "roll_limit_rad"),
    (dict(method="nonlinear", rtol=0.0), "rtol"),
    (dict(method="nonlinear", atol=math.nan), "atol"),
]


@pytest.mark.parametrize("override, field", BAD)
def test_bad_input_names_the_argument(model, override, field):
    kw = dict(speed_mps=V65, torque=PULSE, duration_s=1.0)
    kw.update(override)
    with pytest.raises(ValueError, match=field):
        simulate(model, kw.pop("speed_mps"), kw.pop("torque"), **kw)


def test_speed_error_is_a_value_error(model):
    with pytest.raises(SpeedError, match=r"speed_mps = 1 m/s .*sharp71_equivalent"):
        simulate(model, 1.0, PULSE, duration_s=1.0)


def test_duration_is_required(model):
    with pytest.raises(TypeError):
        simulate(model, V65, PULSE)
