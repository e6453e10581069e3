"""The validation loop through the REST API: effects, versions, comparisons, diagnoses,
accept, history, studies. The end-to-end studies with hidden effects are in
test_api_validation_studies.py."""

from __future__ import annotations

import pytest

from helpers import API, assert_422_at, upload_study, wait_for_job


def test_effects_catalogue(client):
    r = client.get(f"{API}/effects")
    assert r.status_code == 200
    names = {e["name"] for e in r.json()["items"]}
    assert {"frame_torsional_compliance", "frame_lateral_compliance", "steering_coulomb_friction", "rider_lean",
            "tyre_relaxation_lag"} <= names
    for e in r.json()["items"]:
        assert e["description"] and e["parameters"] is not None


def test_vehicle_with_effects_and_its_versions(client):
    r = client.post(f"{API}/vehicles", json={"name": "with lag", "preset": "ttw_ct29",
                                             "effects": [{"name": "tyre_relaxation_lag", "parameters": {}}]})
    assert r.status_code == 201, r.text
    v = r.json()
    assert v["version"] == 1 and v["effects"][0]["name"] == "tyre_relaxation_lag"
    # analyses of a stored vehicle use its effects (lag states appear in the mode shapes)
    shapes = client.post(f"{API}/analyses/mode-shapes", json={"vehicle_id": v["id"], "speed_kmh": 65})
    assert shapes.status_code == 200, shapes.text
    assert "front_slip_lagged" in shapes.json()["state_names"]
    # a manual version
    r = client.post(f"{API}/vehicles/{v['id']}/versions", json={"effects": [], "parameters": {"steer_damping_Nms_per_rad": 12.0},
                                                              "note": "by hand"})
    assert r.status_code == 201, r.text
    assert r.json()["version"] == 2 and r.json()["effects"] == []
    versions = client.get(f"{API}/vehicles/{v['id']}/versions").json()
    assert [x["version"] for x in versions["items"]] == [1, 2] and versions["total"] == 2
    assert client.get(f"{API}/vehicles/{v['id']}").json()["version"] == 2


def test_bad_effects_are_422_naming_the_field(client):
    r = client.post(f"{API}/vehicles", json={"name": "x", "preset": "ttw_ct29", "effects": [{"name": "no_such_effect"}]})
    assert_422_at(r, "body", "effects", 0, "name")
    r = client.post(f"{API}/vehicles", json={"name": "x", "preset": "ttw_ct29", "effects": [
        {"name": "frame_torsional_compliance", "parameters": {"stiffness_Nm_per_rad": -5.0}}]})
    assert_422_at(r, "body", "effects", 0, "parameters")
    r = client.post(f"{API}/analyses/root-locus", json={"preset": "ttw_ct29", "speeds_kmh": [40],
                                                         "effects": [{"name": "rider_lean", "parameters": {"bogus": 1}}]})
    assert_422_at(r, "body", "effects", 0, "parameters")
    assert client.get(f"{API}/vehicles").json()["total"] == 0   # nothing half-stored


def test_comparison_errors(client):
    vid = client.post(f"{API}/vehicles", json={"name": "no logs", "preset": "ttw_ct29"}).json()["id"]
    assert_422_at(client.post(f"{API}/comparisons", json={"vehicle_id": vid}), "body", "log_ids")
    assert_422_at(client.post(f"{API}/comparisons", json={"vehicle_id": vid, "log_ids": [999]}), "body", "log_ids")
    assert client.post(f"{API}/comparisons", json={"vehicle_id": 12345}).status_code == 404
    assert client.post(f"{API}/diagnoses", json={"vehicle_id": 12345}).status_code == 404
    assert client.get(f"{API}/diagnoses/{'ab' * 32}").status_code == 404
    assert client.get(f"{API}/diagnoses/abcdef").status_code == 422   # not a diagnosis id (64 hex digits)
    assert client.post(f"{API}/diagnoses/{'ab' * 32}/accept", json={"candidate": "x"}).status_code == 404
    assert client.get(f"{API}/vehicles/12345/history").status_code == 404


def test_studies_listing_and_loading(client):
    studies = {s["name"]: s for s in client.get(f"{API}/studies").json()["items"]}
    assert "control" in studies and studies["control"]["expected_verdict"] == "adequate"
    r = client.post(f"{API}/studies/control/load", json={})
    assert r.status_code == 201, r.text
    assert len(r.json()["log_ids"]) == studies["control"]["n_logs"]
    first = client.get(f"{API}/vehicles/{r.json()['vehicle_id']}").json()["name"]
    assert r.json()["vehicle_name"] == first == "study control"
    again = client.post(f"{API}/studies/control/load", json={})   # a reload picks a free name
    assert again.status_code == 201 and again.json()["vehicle_name"] == "study control (2)"
    assert again.json()["vehicle_id"] != r.json()["vehicle_id"]
    taken = client.post(f"{API}/studies/control/load", json={"vehicle_name": "study control"})
    assert taken.status_code == 409 and "vehicle_name" in taken.json()["detail"]
    assert client.post(f"{API}/studies/nope/load", json={}).status_code == 404


def test_recalibration_loop_end_to_end(client):
    """Logs from a truth with another steering damping: compare, diagnose (job), accept,
    and watch the error fall in the history. The diagnosis tries the truth against one declared
    parameter (every declared one, with every effect, is the slow set's full diagnosis of this study)."""
    vid, log_ids = upload_study(client, "steer_damping_mismatch")
    cmp0 = client.post(f"{API}/comparisons", json={"vehicle_id": vid})
    assert cmp0.status_code == 201, cmp0.text
    before = cmp0.json()["total_error"]
    assert cmp0.json()["result"]["failures"]
    request = {"vehicle_id": vid, "effects": [], "recalibrate": ["steer_damping_Nms_per_rad", "Jp1_kgm2"]}
    r = client.post(f"{API}/diagnoses", json=request)
    assert r.status_code == 202, r.text
    job = wait_for_job(client, r.json()["status_url"], timeout_s=120)
    assert job["state"] == "succeeded", job
    diag = job["result"]
    assert diag["verdict"] == "recalibrate", diag["explanation"]
    best = diag["candidates"][0]
    assert best["name"] == "steer_damping_Nms_per_rad"
    assert best["values"]["steer_damping_Nms_per_rad"] == pytest.approx(11.0, abs=0.5)
    # the identical request is answered from the store
    again = client.post(f"{API}/diagnoses", json=request)
    assert again.status_code == 200 and again.json()["cached"] is True and again.json()["id"] == diag["id"]
    assert_422_at(client.post(f"{API}/diagnoses/{diag['id']}/accept", json={"candidate": "nope"}), "body", "candidate")
    acc = client.post(f"{API}/diagnoses/{diag['id']}/accept", json={"candidate": best["name"]})
    assert acc.status_code == 201, acc.text
    assert acc.json()["version"]["version"] == 2
    assert acc.json()["version"]["parameters"]["steer_damping_Nms_per_rad"] == pytest.approx(11.0, abs=0.5)
    after = acc.json()["comparison"]["total_error"]
    assert after < 0.8 * before
    assert client.post(f"{API}/diagnoses/{diag['id']}/accept", json={"candidate": best["name"]}).status_code == 409
    hist = client.get(f"{API}/vehicles/{vid}/history").json()
    assert [h["version"] for h in hist["versions"]] == [1, 2]
    errors = [h["total_error"] for h in hist["versions"]]
    assert errors[1] < errors[0]
    assert sorted(hist["log_ids"]) == sorted(log_ids)
    assert client.get(f"{API}/diagnoses/{diag['id']}").json()["accepted_version"] == 2
    # deleting the vehicle takes versions, comparisons and diagnoses with it (cascade)
    assert client.delete(f"{API}/vehicles/{vid}", params={"cascade": True}).status_code == 204
    assert client.get(f"{API}/diagnoses/{diag['id']}").status_code == 404


def test_model_moves_are_checked_before_the_job(client):
    vid = client.post(f"{API}/studies/control/load", json={}).json()["vehicle_id"]
    assert_422_at(client.post(f"{API}/diagnoses", json={"vehicle_id": vid, "models": ["ttw_quantum"]}),
                  "body", "models", 0)
    whipple = client.post(f"{API}/vehicles", json={"name": "bike", "preset": "meijaard2007_benchmark"}).json()["id"]
    r = client.post(f"{API}/diagnoses", json={"vehicle_id": whipple, "log_ids": [1], "models": ["ttw_multibody"]})
    body = assert_422_at(r, "body", "models", 0)
    assert "does not apply" in body["detail"][0]["msg"]
