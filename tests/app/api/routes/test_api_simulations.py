import math

import numpy as np
import pytest

from helpers import API, assert_422_at, wait_for_job

SI = f"{API}/simulations/steer-impulse"
BASE = {"preset": "ttw_ct29", "speed_kmh": 65, "duration_s": 2.0, "pre_trigger_s": 0.1,
        "torque": {"type": "half_sine", "peak_Nm": 20, "duration_s": 0.05}}


def test_steer_impulse_time_history(client):
    r = client.post(SI, json=BASE)
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["n_samples"] == 2101 == len(body["time_s"]) == len(body["outputs"]["steer_angle"])
    assert body["time_s"][0] == pytest.approx(-0.1) and body["time_s"][-1] == pytest.approx(2.0)
    assert body["speed_kmh"] == 65 and body["method"] == "linear" and body["states"] is None
    assert max(body["steer_torque_Nm"]) == pytest.approx(20, rel=1e-3)
    assert body["units"]["steer_angle"] == "rad"
    assert body["cached"] is False


def test_steer_impulse_matches_the_core_and_is_cached(client, count_core_calls):
    from ttw_core.models import build_model
    from ttw_core.params.presets import get_preset
    from ttw_core.simulation import HalfSinePulse, simulate

    body = client.post(SI, json={**BASE, "include_states": True}).json()
    p = get_preset("ttw_ct29")
    ref = simulate(build_model(p.model, p.params), 65 / 3.6, HalfSinePulse(20, 0.05), duration_s=2.0, pre_trigger_s=0.1)
    np.testing.assert_allclose(body["outputs"]["roll_angle"], ref.outputs["roll_angle"], rtol=0, atol=1e-15)
    assert set(body["states"]) == set(ref.states)
    calls = count_core_calls["simulate"]  # the service's call and the reference above
    assert client.post(SI, json={**BASE, "include_states": True}).json()["cached"] is True
    assert count_core_calls["simulate"] == calls == 2


def test_other_torques_and_free_response(client):
    rect = client.post(SI, json={**BASE, "torque": {"type": "rectangular", "peak_Nm": 5, "duration_s": 0.01, "start_s": 0.0},
                                 "hold": "zoh"})
    assert rect.status_code == 200, rect.text
    sampled = client.post(SI, json={**BASE, "torque": {"type": "sampled", "time_s": [0, 0.02, 0.04], "torque_Nm": [0, 10, 0]}})
    assert sampled.status_code == 200, sampled.text
    free = client.post(SI, json={**BASE, "torque": None, "initial_state": {"phi": 0.01}})
    assert free.status_code == 200, free.text
    assert free.json()["outputs"]["roll_angle"][0] == pytest.approx(0.01)


def test_nonlinear_path(client):
    r = client.post(SI, json={**BASE, "duration_s": 1.0, "method": "nonlinear"})
    assert r.status_code == 200, r.text
    assert r.json()["method"] == "nonlinear"


@pytest.mark.parametrize("change, loc", [
    ({"speed_kmh": 2}, ("body", "speed_kmh")),
    ({"speed_kmh": -1}, ("body", "speed_kmh")),
    ({"duration_s": 0}, ("body", "duration_s")),
    ({"duration_s": 600, "sample_rate_hz": 100_000}, ("body", "duration_s")),  # above the sample cap
    ({"sample_rate_hz": 0}, ("body", "sample_rate_hz")),
    ({"torque": {"type": "half_sine", "peak_Nm": 20}}, ("body", "torque")),
    ({"torque": {"type": "sawtooth", "peak_Nm": 20, "duration_s": 0.1}}, ("body", "torque")),
    ({"torque": {"type": "sampled", "time_s": [0, 0.1], "torque_Nm": [1]}}, ("body", "torque")),
    ({"torque": {"type": "sampled", "time_s": [0, 0.1, 0.05], "torque_Nm": [1, 2, 3]}}, ("body", "torque", "time_s", 2)),
    ({"initial_state": {"nope": 1.0}}, ("body", "initial_state")),
    ({"initial_state": {"phi": 3.0}}, ("body", "initial_state")),  # beyond the roll limit
    ({"method": "magic"}, ("body", "method")),
    ({"preset": "meijaard2007_benchmark", "method": "nonlinear"}, ("body", "method")),
    ({"roll_limit_rad": 0}, ("body", "roll_limit_rad")),
])
def test_invalid_simulation_requests_are_422(client, change, loc):
    assert_422_at(client.post(SI, json={**BASE, **change}), *loc)


@pytest.mark.parametrize("torque, old, new", [
    ({"type": "half_sine", "peak_nm": 20, "duration_s": 0.05}, "peak_nm", "peak_Nm"),
    ({"type": "rectangular", "peak_nm": 5, "duration_s": 0.01}, "peak_nm", "peak_Nm"),
    ({"type": "sampled", "time_s": [0, 0.02], "torque_nm": [0, 10]}, "torque_nm", "torque_Nm"),
])
def test_an_old_torque_name_is_422_saying_the_new_one(client, torque, old, new):
    """Newton metres are _Nm (_nm reads as nanometres): the old name is refused at its place, with the new one."""
    body = assert_422_at(client.post(SI, json={**BASE, "torque": torque}), "body", "torque")
    assert [(i["loc"][-1], i["msg"], i["type"]) for i in body["detail"]] == [(old, f"renamed to {new}", "renamed")]


def test_nan_torque_is_422(client):
    r = client.post(SI, content=b'{"preset": "ttw_ct29", "speed_kmh": 65, "torque": {"type": "half_sine", '
                                b'"peak_Nm": NaN, "duration_s": 0.05}}', headers={"content-type": "application/json"})
    assert_422_at(r, "body", "torque")


def test_long_simulation_becomes_a_job(make_client):
    client = make_client(sync_simulation_samples=1000)
    r = client.post(SI, json=BASE)
    assert r.status_code == 202, r.text
    job = wait_for_job(client, r.json()["status_url"])
    assert job["state"] == "succeeded", job
    assert job["result"]["n_samples"] == 2101 and not math.isnan(job["result"]["outputs"]["roll_angle"][-1])
