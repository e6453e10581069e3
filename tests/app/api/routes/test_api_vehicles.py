import pytest

from helpers import API, assert_422_at

V = f"{API}/vehicles"


def _create(client, **body):
    body.setdefault("name", "ct29 soft damper")
    return client.post(V, json=body)


def test_create_from_preset_with_overrides(client):
    r = _create(client, preset="ttw_ct29", parameters={"steer_damping_Nms_per_rad": 12.0})
    assert r.status_code == 201, r.text
    body = r.json()
    assert body["id"] >= 1 and r.headers["location"] == f"{V}/{body['id']}"
    assert body["model"] == "sharp71_equivalent" and body["preset"] == "ttw_ct29"
    assert body["overrides"] == {"steer_damping_Nms_per_rad": 12.0}
    assert body["parameters"]["steer_damping_Nms_per_rad"] == 12.0
    assert body["parameters"]["castor_trail_m"] == 0.029
    assert body["log_count"] == 0


def test_create_from_model_defaults_and_nested_override(client):
    r = _create(client, name="whipple", model="whipple_benchmark")
    assert r.status_code == 201, r.text
    r = _create(client, name="stiffer tyre", preset="ttw_ct29", parameters={"tyre_shape": {"side_force_shape": 1.5}})
    assert r.status_code == 201, r.text
    assert r.json()["parameters"]["tyre_shape"]["side_force_shape"] == 1.5
    assert r.json()["parameters"]["tyre_shape"]["side_force_peak_per_load"] == 1.1  # merged, not replaced


def test_get_list_put_delete_roundtrip(client):
    vid = _create(client, preset="ttw_ct29").json()["id"]
    assert client.get(f"{V}/{vid}").json()["name"] == "ct29 soft damper"
    page = client.get(V).json()
    assert page["total"] == 1 and page["items"][0]["id"] == vid
    r = client.put(f"{V}/{vid}", json={"name": "ct46", "preset": "ttw_ct46"})
    assert r.status_code == 200 and r.json()["parameters"]["castor_trail_m"] == 0.046
    assert r.json()["updated_at"] >= r.json()["created_at"]
    assert client.delete(f"{V}/{vid}").status_code == 204
    assert client.get(f"{V}/{vid}").status_code == 404
    assert client.get(V).json()["total"] == 0


def test_list_filters_and_pages(client):
    for i in range(3):
        _create(client, name=f"v{i}", preset="ttw_ct29")
    _create(client, name="w", preset="meijaard2007_benchmark")
    assert client.get(V, params={"model": "whipple_benchmark"}).json()["total"] == 1
    page = client.get(V, params={"limit": 2, "offset": 1}).json()
    assert page["total"] == 4 and [v["name"] for v in page["items"]] == ["v1", "v2"]
    assert_422_at(client.get(V, params={"limit": 0}), "query", "limit")


@pytest.mark.parametrize("body, loc", [
    ({"preset": "ttw_ct29", "parameters": {"castor_trail_m": 5.0}}, ("body", "parameters", "castor_trail_m")),
    ({"preset": "ttw_ct29", "parameters": {"no_such_parameter": 1}}, ("body", "parameters", "no_such_parameter")),
    ({"preset": "ttw_ct29", "parameters": {"tyre_shape": {"side_force_shape": 7}}},
     ("body", "parameters", "tyre_shape", "side_force_shape")),
    ({"preset": "ttw_ct29", "parameters": {"front_mass_kg": 400.0}}, ("body", "parameters")),
    ({"preset": "nope"}, ("body", "preset")),
    ({"model": "nope"}, ("body", "model")),
    ({"model": "whipple_benchmark", "preset": "ttw_ct29"}, ("body", "model")),
    ({}, ("body", "model")),
    ({"preset": "ttw_ct29", "name": "   "}, ("body", "name")),
    ({"preset": "ttw_ct29", "colour": "red"}, ("body", "colour")),
])
def test_invalid_vehicle_is_422_naming_the_field(client, body, loc):
    assert_422_at(_create(client, **body), *loc)
    assert client.get(V).json()["total"] == 0  # nothing half-stored


def test_nan_in_parameters_is_422_not_500(client):
    r = client.post(V, content=b'{"name": "x", "preset": "ttw_ct29", "parameters": {"castor_trail_m": NaN}}',
                    headers={"content-type": "application/json"})
    assert_422_at(r, "body", "parameters", "castor_trail_m")
    r = client.post(V, content=b'{"name": "x", "preset": "ttw_ct29", "parameters": {"castor_trail_m": 1e999}}',
                    headers={"content-type": "application/json"})
    assert_422_at(r, "body", "parameters", "castor_trail_m")


def test_malformed_json_is_422(client):
    r = client.post(V, content=b'{"name": ', headers={"content-type": "application/json"})
    assert r.status_code == 422


def test_duplicate_name_is_409(client):
    assert _create(client, preset="ttw_ct29").status_code == 201
    r = _create(client, preset="ttw_ct46")
    assert r.status_code == 409 and "already exists" in r.json()["detail"]
    other = _create(client, name="other", preset="ttw_ct15").json()["id"]
    assert client.put(f"{V}/{other}", json={"name": "ct29 soft damper", "preset": "ttw_ct15"}).status_code == 409


def test_unknown_id_is_404_for_get_put_delete(client):
    assert client.get(f"{V}/999").status_code == 404
    assert client.put(f"{V}/999", json={"name": "x", "preset": "ttw_ct29"}).status_code == 404
    assert client.delete(f"{V}/999").status_code == 404
    assert client.get(f"{V}/0").status_code == 422
    assert client.get(f"{V}/{2**70}").status_code == 422  # beyond any database integer: 422, not 500


def test_put_with_invalid_parameters_leaves_the_vehicle_unchanged(client):
    vid = _create(client, preset="ttw_ct29").json()["id"]
    r = client.put(f"{V}/{vid}", json={"name": "changed", "preset": "ttw_ct29", "parameters": {"castor_trail_m": 9}})
    assert_422_at(r, "body", "parameters", "castor_trail_m")
    assert client.get(f"{V}/{vid}").json()["name"] == "ct29 soft damper"


def test_put_replaces_the_vehicle_and_keeps_its_model_when_left_out(client):
    v = client.post(f"{API}/vehicles", json={"name": "put me", "preset": "ttw_ct29",
                                             "effects": ["rider_lean"]}).json()
    assert v["effects"][0]["name"] == "rider_lean"    # an effect given by its name
    r = client.put(f"{API}/vehicles/{v['id']}", json={"name": "put me", "parameters": {"steer_damping_Nms_per_rad": 8.0}})
    assert r.status_code == 200, r.text
    out = r.json()
    assert out["model"] == v["model"] and out["preset"] is None and out["effects"] == []   # replaced, not merged
    assert out["parameters"]["steer_damping_Nms_per_rad"] == 8.0 and out["version"] == 2


def test_vehicles_page_with_limit_and_offset(client):
    for k in range(3):
        assert client.post(f"{API}/vehicles", json={"name": f"v{k}", "preset": "ttw_ct15"}).status_code == 201
    page = client.get(f"{API}/vehicles", params={"limit": 2, "offset": 1}).json()
    assert [v["name"] for v in page["items"]] == ["v1", "v2"]
    assert (page["total"], page["limit"], page["offset"]) == (3, 2, 1)


@pytest.mark.parametrize("path, body, loc", [
    (V, {"name": "old", "preset": "ttw_ct29", "parameters": {"caster_angle_rad": 0.15}},
     ["body", "parameters", "caster_angle_rad"]),
    (V, {"name": "old", "model": "ttw_multibody", "parameters": {"caster_angle_rad": 0.15}},
     ["body", "parameters", "caster_angle_rad"]),
    (f"{API}/analyses/root-locus", {"model": "sharp71_equivalent", "parameters": {"caster_angle_rad": 0.15},
                                    "speeds_kmh": {"start": 20, "stop": 40, "step": 10}},
     ["body", "parameters", "caster_angle_rad"]),
])
def test_the_old_spelling_caster_is_422_saying_castor(client, path, body, loc):
    r = client.post(path, json=body)
    assert r.status_code == 422, r.text
    assert r.json()["detail"] == [{"loc": loc, "msg": "renamed to castor_angle_rad", "type": "renamed"}]


def test_a_parameter_named_by_its_old_spelling_says_the_new_one(client):
    """Names given as values (a study's axis) are looked up by the core, whose message names the new spelling."""
    r = client.post(f"{API}/parameter-studies", json={
        "preset": "ttw_ct29", "kind": "grid", "modes": ["weave"], "speeds_kmh": {"start": 20, "stop": 40, "step": 10},
        "grid": [{"parameter": "caster_angle_rad", "start": 0.1, "stop": 0.2, "num": 2}]})
    body = assert_422_at(r, "body", "grid", 0, "parameter")
    assert "renamed to castor_angle_rad" in body["detail"][0]["msg"]
