"""Request body limits, error bodies, no 500 for client mistakes."""

import json

import pytest

from helpers import API, assert_422_at


def test_json_body_above_the_limit_is_413(make_client):
    c = make_client(max_request_mb=0.01)
    body = json.dumps({"preset": "ttw_ct29", "speeds_kmh": [10 + i * 0.001 for i in range(2000)]})
    assert len(body) > 0.01 * 2**20
    r = c.post(f"{API}/analyses/root-locus", content=body, headers={"content-type": "application/json"})
    assert r.status_code == 413 and "larger than" in r.json()["detail"]


def test_streamed_body_without_content_length_is_413(make_client):
    c = make_client(max_request_mb=0.01)

    def chunks():
        yield b'{"name": "'
        for _ in range(100):
            yield b"x" * 1000
        yield b'", "preset": "ttw_ct29"}'
    r = c.post(f"{API}/vehicles", content=chunks(), headers={"content-type": "application/json"})
    assert r.status_code == 413
    assert c.get(f"{API}/vehicles").json()["total"] == 0


def test_validation_errors_never_echo_the_input(client):
    r = client.post(f"{API}/vehicles", json={"name": "x" * 500, "preset": "ttw_ct29"})
    detail = assert_422_at(r, "body", "name")["detail"]
    assert all(set(item) == {"loc", "msg", "type"} for item in detail)


@pytest.mark.parametrize("path, body", [
    ("/vehicles", b"[]"),
    ("/vehicles", b"null"),
    ("/vehicles", b'{"name": 5, "preset": ["x"]}'),
    ("/vehicles", b'{"name": "a", "preset": "ttw_ct29", "parameters": {"tyre_shape": 5}}'),
    ("/vehicles", b'{"name": "a", "preset": "ttw_ct29", "parameters": {"castor_trail_m": "0.1x"}}'),
    ("/vehicles", b'{"name": "a", "preset": "ttw_ct29", "parameters": {"total_mass_kg": 1e308, "front_mass_kg": 1e308}}'),
    ("/vehicles", b'{"name": "a", "model": "sharp71_equivalent", "parameters": {"Jx_kgm2": 1e-300}}'),
    ("/analyses/root-locus", b'{"preset": "ttw_ct29", "speeds_kmh": "fast"}'),
    ("/analyses/root-locus", b'{"preset": "ttw_ct29", "speeds_kmh": {"start": 1e-300, "stop": 1000, "step": 1e-300}}'),
    ("/analyses/root-locus", b'{"preset": "ttw_ct29", "vehicle_id": 99999999999999999999999, "speeds_kmh": [20]}'),
    ("/analyses/mode-shapes", b'{"preset": "ttw_ct29", "speed_kmh": 1e-320}'),
    ("/simulations/steer-impulse", b'{"preset": "ttw_ct29", "speed_kmh": 60, "duration_s": 1e-300}'),
    ("/simulations/steer-impulse", b'{"preset": "ttw_ct29", "speed_kmh": 60, "initial_state": {"phi": 1e300}}'),
])
def test_odd_bodies_are_4xx_never_500(client, path, body):
    r = client.post(f"{API}{path}", content=body, headers={"content-type": "application/json"})
    assert 400 <= r.status_code < 500, (r.status_code, r.text)
    assert r.headers["content-type"].startswith("application/json")


@pytest.mark.parametrize("preset, name, value", [
    ("ttw_ct29", "e_m", 1e300), ("ttw_ct29", "e_m", -1e300), ("ttw_ct29", "h_m", 1e300),
    ("meijaard2007_benchmark", "rear_body_mass_kg", 1e300),
])
@pytest.mark.parametrize("path, extra", [
    ("/analyses/root-locus", {"speeds_kmh": [20, 40]}),
    ("/analyses/mode-shapes", {"speed_kmh": 30}),
    ("/simulations/steer-impulse", {"speed_kmh": 30, "duration_s": 0.5}),
])
def test_absurd_but_in_bounds_parameters_are_422_not_500(client, preset, name, value, path, extra):
    """Each value passes its own field's bounds; the numerics break (overflow, non-finite matrices)."""
    r = client.post(f"{API}{path}", json={"preset": preset, "parameters": {name: value}, **extra})
    assert r.status_code in (200, 422), r.text
    if r.status_code == 422:
        assert r.json()["detail"][0]["loc"][:2] == ["body", "parameters"]
