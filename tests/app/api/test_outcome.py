"""app.api.outcome: a stored answer goes out as its bytes (the fast path); they must equal the
validated model of the fresh answer, with ``cached: true``."""

import json

import pytest

from app.schemas.analyses import DecayRateResult, ModeShapesResult, RootLocusResult
from app.schemas.logs import FitOut
from app.schemas.simulations import SimulationOut
from app.services.outcomes import stored_body
from helpers import API

CASES = [
    ("/analyses/root-locus", {"preset": "ttw_ct29", "speeds_kmh": [20, 45.5, 80]}, RootLocusResult),
    ("/analyses/decay-rate", {"preset": "ttw_ct46", "speeds_kmh": {"start": 20, "stop": 30, "step": 5}}, DecayRateResult),
    ("/analyses/mode-shapes", {"preset": "ttw_ct29", "speed_kmh": 65,
                               "effects": ["tyre_relaxation_lag"]}, ModeShapesResult),
    ("/simulations/steer-impulse", {"preset": "ttw_ct29", "speed_kmh": 60, "duration_s": 0.5,
                                    "torque": {"type": "half_sine", "peak_Nm": 10, "duration_s": 0.05}}, SimulationOut),
]


@pytest.mark.parametrize("path, body, schema", CASES, ids=[c[0] for c in CASES])
def test_a_stored_answer_is_the_validated_model_with_cached_true(client, path, body, schema):
    fresh = client.post(API + path, json=body)
    again = client.post(API + path, json=body)
    assert fresh.status_code == again.status_code == 200, fresh.text
    assert fresh.json()["cached"] is False and again.json()["cached"] is True
    validated = schema.model_validate_json(again.content)          # the bytes are the schema...
    assert json.loads(validated.model_dump_json()) == json.loads(again.content)
    assert {**fresh.json(), "cached": True} == again.json()       # ...and the fresh answer, flag aside
    assert again.content.decode() == stored_body(schema.model_validate(fresh.json()))


def test_a_stored_fit_is_the_validated_model(client, synthetic_log_csv):
    log_id = client.post(f"{API}/logs", files={"file": ("a.csv", synthetic_log_csv)}, data={"speed_kmh": "77"}).json()["id"]
    fresh = client.post(f"{API}/logs/{log_id}/fit", json={})
    again = client.post(f"{API}/logs/{log_id}/fit", json={})
    assert fresh.status_code == again.status_code == 200, fresh.text
    assert FitOut.model_validate_json(again.content).cached is True
    assert {**fresh.json(), "cached": True} == again.json()
