"""app.services.outcomes.stored_body: the one writer of stored answers, the one place that sets ``cached``."""

import json

from app.schemas.analyses import RootLocusResult
from app.schemas.validation import ComparisonOut
from app.services.outcomes import stored_body


def test_stored_body_is_the_schema_with_cached_true():
    fresh = RootLocusResult(model="m", speeds_kmh=[20.0], state_names=["y"], modes=[], critical_speeds=[],
                            quasi_static_trusted=[True], cached=False)
    body = stored_body(fresh)
    assert json.loads(body) == {**fresh.model_dump(mode="json"), "cached": True}
    assert RootLocusResult.model_validate_json(body).cached is True
    assert fresh.cached is False   # the fresh answer itself is left alone


def test_a_schema_without_the_flag_is_stored_as_it_is():
    import datetime as dt

    c = ComparisonOut(id=1, vehicle_id=1, version=1, log_ids=[1], calibrate=[], total_error=0.2, result={},
                      created_at=dt.datetime(2026, 1, 1))
    assert json.loads(stored_body(c)) == c.model_dump(mode="json")
