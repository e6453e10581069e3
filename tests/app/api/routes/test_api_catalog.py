from helpers import API


def test_models_list_name_description_dofs_states_and_parameter_schema(client):
    from ttw_core.models import MODELS

    r = client.get(f"{API}/models")
    assert r.status_code == 200
    assert r.json()["total"] == len(MODELS) and r.json()["offset"] == 0
    models = {m["name"]: m for m in r.json()["items"]}
    assert set(models) == set(MODELS)
    m = models["sharp71_equivalent"]
    assert [d["name"] for d in m["degrees_of_freedom"]] == ["y", "psi", "phi", "delta"]
    assert [s["name"] for s in m["states"]][:4] == ["y", "psi", "phi", "delta"]
    assert m["parameter_schema"]["properties"]["castor_trail_m"]["unit"] == "m"
    assert m["min_speed_kmh"] > 0


def test_one_model_and_unknown_model(client):
    assert client.get(f"{API}/models/whipple_benchmark").json()["name"] == "whipple_benchmark"
    r = client.get(f"{API}/models/no_such_model")
    assert r.status_code == 404 and "no_such_model" in r.json()["detail"]


def test_presets_list_the_four_parameter_sets(client):
    r = client.get(f"{API}/presets")
    assert r.status_code == 200
    names = {p["name"] for p in r.json()["items"]}
    assert {"ttw_ct15", "ttw_ct29", "ttw_ct46", "meijaard2007_benchmark"} <= names
    only = client.get(f"{API}/presets", params={"model": "whipple_benchmark"}).json()
    assert [p["name"] for p in only["items"]] == ["meijaard2007_benchmark"] and only["total"] == 1
    page = client.get(f"{API}/presets", params={"limit": 1, "offset": 1}).json()
    assert len(page["items"]) == 1 and page["total"] == len(names) and page["items"][0]["name"] == sorted(names)[1]


def test_preset_detail_has_the_parameters(client):
    r = client.get(f"{API}/presets/ttw_ct29")
    assert r.status_code == 200
    body = r.json()
    assert body["model"] == "sharp71_equivalent"
    assert body["parameters"]["castor_trail_m"] == 0.029  # Amati 2011 Table 1: 29 mm
    assert "Table" in body["source"]


def test_unknown_preset_is_404(client):
    r = client.get(f"{API}/presets/ttw_ct99")
    assert r.status_code == 404
    assert r.json() == {"detail": "preset 'ttw_ct99' not found"}
