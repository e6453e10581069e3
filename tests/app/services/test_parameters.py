"""app.services.parameters: a request is resolved once, and its model built once per parameter key."""

import pytest

from app.services import parameters
from app.services.errors import InvalidRequest
from app.services.parameters import model_of, resolve_parameters, task_model, validate_effects
from app.services.tasks import Task, canonical_json
from helpers import API


@pytest.fixture
def count_builds(monkeypatch):
    calls = {"build_model": 0, "resolve": 0}
    build, resolve = parameters.build_model, parameters._resolve

    def counting_build(*a, **k):
        calls["build_model"] += 1
        return build(*a, **k)

    def counting_resolve(*a, **k):
        calls["resolve"] += 1
        return resolve(*a, **k)
    monkeypatch.setattr(parameters, "build_model", counting_build)
    monkeypatch.setattr(parameters, "_resolve", counting_resolve)
    monkeypatch.setattr(parameters, "_MODELS", type(parameters._MODELS)())
    parameters._resolve_memo.cache_clear()
    yield calls
    parameters._resolve_memo.cache_clear()


def test_a_root_locus_request_resolves_once_and_builds_the_model_once(client, count_builds):
    body = {"preset": "ttw_ct29", "parameters": {"steer_damping_Nms_per_rad": 9.5}, "speeds_kmh": [20, 50, 80]}
    r = client.post(f"{API}/analyses/root-locus", json=body)
    assert r.status_code == 200 and r.json()["cached"] is False
    assert count_builds == {"build_model": 1, "resolve": 1}
    # a background request checks its speeds before the job is accepted, with the same model
    r = client.post(f"{API}/analyses/root-locus", params={"background": True},
                    json={**body, "speeds_kmh": [20, 60]})
    assert r.status_code == 202 and count_builds == {"build_model": 1, "resolve": 1}


def test_a_job_rebuilt_from_its_record_finds_the_same_model(count_builds):
    resolved = resolve_parameters(None, "ttw_ct46", {})
    task = resolved.task("root-locus", {"speeds_kmh": [30.0]})
    rebuilt = Task.from_record(task.to_record())
    assert rebuilt.built is None and task_model(rebuilt) is task.built and count_builds["build_model"] == 1


def test_a_stored_set_that_no_longer_validates_is_a_422_naming_the_field():
    with pytest.raises(InvalidRequest) as err:
        model_of("sharp71_equivalent", canonical_json({"castor_trail_m": "x"}))
    assert err.value.errors[0]["loc"][:2] == ["body", "parameters"]


def test_effects_are_accepted_by_name_or_as_objects():
    by_name = validate_effects("sharp71_equivalent", ["rider_lean"])
    as_object = validate_effects("sharp71_equivalent", [{"name": "rider_lean", "parameters": {}}])
    assert by_name == as_object and by_name[0]["name"] == "rider_lean"
    with pytest.raises(InvalidRequest) as err:
        validate_effects("sharp71_equivalent", ["rider_lean", "rider_lean"])
    assert err.value.errors[0]["loc"] == ["body", "effects", 1, "name"]
