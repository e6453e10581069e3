import math

import pytest

from helpers import API, assert_422_at, wait_for_job

RL = f"{API}/analyses/root-locus"
DR = f"{API}/analyses/decay-rate"
MS = f"{API}/analyses/mode-shapes"


def test_root_locus_of_a_preset(client):
    # 15 km/h: the quasi-static lag form of ttw_ct29 is defined above 12.63 km/h.
    r = client.post(RL, json={"preset": "ttw_ct29", "speeds_kmh": {"start": 15, "stop": 120, "step": 5}})
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["cached"] is False and body["model"] == "sharp71_equivalent"
    assert body["speeds_kmh"][0] == 15 and body["speeds_kmh"][-1] == 120 and len(body["speeds_kmh"]) == 22
    labels = [m["label"] for m in body["modes"]]
    assert "weave" in labels and "wobble" in labels
    for mode in body["modes"]:
        assert len(mode["eigenvalues"]) == len(body["speeds_kmh"]) == len(mode["frequency_hz"])
        assert all(z["im"] >= 0 for z in mode["eigenvalues"])
    for c in body["critical_speeds"]:
        assert 15 <= c["speed_kmh"] <= 120 and c["direction"] in ("destabilising", "stabilising")
    assert len(body["quasi_static_trusted"]) == 22


def test_root_locus_agrees_with_the_core(client):
    """Same numbers as ttw_core.stability.eigen_sweep called directly (km/h converted at the edge)."""
    from ttw_core import stability
    from ttw_core.models import build_model
    from ttw_core.params.presets import get_preset

    speeds = [20.0, 40.0, 60.0, 80.0]
    body = client.post(RL, json={"preset": "meijaard2007_benchmark", "speeds_kmh": speeds}).json()
    p = get_preset("meijaard2007_benchmark")
    sweep = stability.eigen_sweep(build_model(p.model, p.params), [v / 3.6 for v in speeds])
    for mode, ref in zip(body["modes"], sweep.modes):
        assert mode["label"] == ref.label
        for z, zr in zip(mode["eigenvalues"], ref.eigenvalues):
            assert math.isclose(z["re"], zr.real, rel_tol=1e-12, abs_tol=1e-12)
            assert math.isclose(z["im"], zr.imag, rel_tol=1e-12, abs_tol=1e-12)
    for c, cr in zip(body["critical_speeds"], sweep.critical_speeds):
        assert math.isclose(c["speed_kmh"], cr.speed_mps * 3.6, rel_tol=1e-12)


def test_identical_request_is_served_from_the_cache(client, count_core_calls):
    req = {"preset": "ttw_ct29", "speeds_kmh": [20, 40, 60]}
    first = client.post(RL, json=req)
    second = client.post(RL, json=req)
    assert first.json()["cached"] is False and second.json()["cached"] is True
    assert count_core_calls["eigen_sweep"] == 1
    a, b = first.json(), second.json()
    a.pop("cached"), b.pop("cached")
    assert a == b


def test_cache_is_shared_by_list_range_vehicle_and_inline_forms(client, count_core_calls):
    vid = client.post(f"{API}/vehicles", json={"name": "v", "preset": "ttw_ct29"}).json()["id"]
    client.post(RL, json={"preset": "ttw_ct29", "speeds_kmh": [20, 30, 40]})
    assert client.post(RL, json={"preset": "ttw_ct29", "speeds_kmh": {"start": 20, "stop": 40, "step": 10}}).json()["cached"]
    assert client.post(RL, json={"vehicle_id": vid, "speeds_kmh": [20, 30, 40]}).json()["cached"]
    assert client.post(RL, json={"model": "sharp71_equivalent", "parameters": {}, "speeds_kmh": [20, 30, 40]}).json()["cached"]
    assert count_core_calls["eigen_sweep"] == 1
    # Different parameters or speeds: computed again.
    assert not client.post(RL, json={"preset": "ttw_ct29", "parameters": {"steer_damping_Nms_per_rad": 10},
                                     "speeds_kmh": [20, 30, 40]}).json()["cached"]
    assert not client.post(RL, json={"preset": "ttw_ct29", "speeds_kmh": [20, 30, 41]}).json()["cached"]
    assert count_core_calls["eigen_sweep"] == 3


def test_cache_survives_a_restart_and_is_invalidated_by_a_new_package_version(make_client, make_settings,
                                                                                count_core_calls, monkeypatch):
    settings = make_settings()
    req = {"preset": "ttw_ct29", "speeds_kmh": [20, 40]}
    c1 = make_client(settings)
    assert c1.post(RL, json=req).json()["cached"] is False
    c1.__exit__(None, None, None)
    c2 = make_client(settings)
    assert c2.post(RL, json=req).json()["cached"] is True
    c2.__exit__(None, None, None)
    monkeypatch.setattr("app.services.results.package_version", lambda: "99.0.0")
    c3 = make_client(settings)
    assert c3.post(RL, json=req).json()["cached"] is False
    assert count_core_calls["eigen_sweep"] == 2


def test_decay_rate(client, count_core_calls):
    r = client.post(DR, json={"preset": "ttw_ct29", "speeds_kmh": {"start": 20, "stop": 100, "step": 20}})
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["speeds_kmh"] == [20, 40, 60, 80, 100]
    weave = next(m for m in body["modes"] if m["label"] == "weave")
    assert len(weave["real_part_per_s"]) == 5
    again = client.post(DR, json={"preset": "ttw_ct29", "speeds_kmh": {"start": 20, "stop": 100, "step": 20}})
    assert again.json()["cached"] is True and count_core_calls["eigen_sweep"] == 1


def test_mode_shapes(client, count_core_calls):
    r = client.post(MS, json={"preset": "ttw_ct29", "speed_kmh": 60})
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["speed_kmh"] == 60 and body["state_names"][:4] == ["y", "psi", "phi", "delta"]
    weave = next(m for m in body["modes"] if m["label"] == "weave")
    delta = next(c for c in weave["shape"] if c["state"] == "delta")
    assert math.isclose(delta["magnitude"], 1.0, rel_tol=1e-9)  # normalised: steer component = 1
    assert weave["eigenvalue"]["im"] > 0 and 0 < weave["damping_ratio"] < 1
    assert client.post(MS, json={"preset": "ttw_ct29", "speed_kmh": 60}).json()["cached"] is True
    assert count_core_calls["mode_shapes"] == 1


@pytest.mark.parametrize("body, loc", [
    ({"preset": "ttw_ct29", "speeds_kmh": []}, ("body", "speeds_kmh")),
    ({"preset": "ttw_ct29", "speeds_kmh": [20, 10]}, ("body", "speeds_kmh", 1)),
    ({"preset": "ttw_ct29", "speeds_kmh": [20, 20]}, ("body", "speeds_kmh", 1)),
    ({"preset": "ttw_ct29", "speeds_kmh": [5, 20]}, ("body", "speeds_kmh", 0)),  # below the model's range
    ({"preset": "ttw_ct29", "speeds_kmh": [-5]}, ("body", "speeds_kmh")),
    ({"preset": "ttw_ct29", "speeds_kmh": [5000]}, ("body", "speeds_kmh")),
    ({"preset": "ttw_ct29", "speeds_kmh": {"start": 50, "stop": 10, "step": 5}}, ("body", "speeds_kmh")),
    ({"preset": "ttw_ct29", "speeds_kmh": {"start": 10, "stop": 50, "step": 0}}, ("body", "speeds_kmh")),
    ({"preset": "ttw_ct29", "speeds_kmh": {"start": 10, "stop": 900, "step": 1e-6}}, ("body", "speeds_kmh")),
    ({"preset": "ttw_ct29", "speeds_kmh": {"start": 1, "stop": 2, "step": 5e-324}}, ("body", "speeds_kmh")),
    ({"preset": "ttw_ct29", "speeds_kmh": list(range(10, 30_011))}, ("body", "speeds_kmh")),
    ({"speeds_kmh": [20]}, ("body",)),
    ({"vehicle_id": 1, "preset": "ttw_ct29", "speeds_kmh": [20]}, ("body",)),
    ({"preset": "ttw_ct29", "parameters": {"castor_trail_m": -1}, "speeds_kmh": [20]}, ("body", "parameters", "castor_trail_m")),
    ({"preset": "zzz", "speeds_kmh": [20]}, ("body", "preset")),
])
def test_invalid_sweep_requests_are_422_naming_the_field(client, body, loc):
    assert_422_at(client.post(RL, json=body), *loc)


def test_nan_and_inf_speeds_are_422(client):
    for text in (b'[20, NaN]', b'[20, Infinity]', b'{"start": 10, "stop": Infinity, "step": 1}'):
        r = client.post(RL, content=b'{"preset": "ttw_ct29", "speeds_kmh": ' + text + b"}",
                        headers={"content-type": "application/json"})
        assert_422_at(r, "body", "speeds_kmh")


def test_unknown_vehicle_is_404(client):
    r = client.post(RL, json={"vehicle_id": 12345, "speeds_kmh": [20]})
    assert r.status_code == 404 and r.json() == {"detail": "vehicle 12345 not found"}


def test_mode_shapes_invalid_speed(client):
    assert_422_at(client.post(MS, json={"preset": "ttw_ct29", "speed_kmh": 3}), "body", "speed_kmh")
    assert_422_at(client.post(MS, json={"preset": "ttw_ct29"}), "body", "speed_kmh")


def test_long_sweep_becomes_a_job(make_client, count_core_calls):
    client = make_client(sync_speeds_limit=10)
    req = {"preset": "ttw_ct29", "speeds_kmh": {"start": 15, "stop": 120, "step": 1}}
    r = client.post(RL, json=req)
    assert r.status_code == 202, r.text
    accepted = r.json()
    assert accepted["state"] == "queued" and r.headers["location"] == accepted["status_url"]
    job = wait_for_job(client, accepted["status_url"])
    assert job["state"] == "succeeded" and job["progress"] == 1.0, job
    assert len(job["result"]["speeds_kmh"]) == 106
    # Now stored: the same request answers 200 from the cache, no new job, no new computation.
    again = client.post(RL, json=req)
    assert again.status_code == 200 and again.json()["cached"] is True
    assert count_core_calls["eigen_sweep"] == 1


def test_background_flag_and_invalid_job_request_answers_422_at_once(client):
    r = client.post(RL, params={"background": "true"}, json={"preset": "ttw_ct29", "speeds_kmh": [20, 30]})
    assert r.status_code == 202
    assert wait_for_job(client, r.json()["status_url"])["state"] == "succeeded"
    bad = client.post(RL, params={"background": "true"}, json={"preset": "ttw_ct29", "speeds_kmh": [1, 30]})
    assert_422_at(bad, "body", "speeds_kmh", 0)
    assert client.get(f"{API}/jobs").json()["total"] == 1


def test_422_locations_are_in_the_clients_terms(client):
    """No pydantic union tags (``list[constrained-float]``, ``function-after[...]``) in ``loc``."""
    bad_speed = client.post(f"{API}/analyses/root-locus", json={"preset": "ttw_ct29", "speeds_kmh": [20, 30, -5]})
    assert [e["loc"] for e in bad_speed.json()["detail"]] == [["body", "speeds_kmh", 2]]
    bad_range = client.post(f"{API}/analyses/root-locus",
                            json={"preset": "ttw_ct29", "speeds_kmh": {"start": 50, "stop": 20, "step": 5}})
    assert [e["loc"] for e in bad_range.json()["detail"]] == [["body", "speeds_kmh"]]
    assert "must not be below" in bad_range.json()["detail"][0]["msg"]
    for r in (bad_speed, bad_range):
        assert not any("[" in str(p) or "constrained" in str(p) for e in r.json()["detail"] for p in e["loc"])


def test_a_speed_below_the_models_range_is_the_cores_check_as_a_422(client):
    # ttw_ct29 is defined above 12.63 km/h (README); the request's index and km/h in the answer
    for params in ({}, {"background": True}):
        r = client.post(f"{API}/analyses/root-locus", params=params, json={"preset": "ttw_ct29", "speeds_kmh": [5, 8, 60]})
        body = assert_422_at(r, "body", "speeds_kmh", 0)
        msg = body["detail"][0]["msg"]
        assert msg.startswith("5 km/h is outside the range of sharp71_equivalent") and "above 12.6" in msg
