"""Schemathesis against the app's own OpenAPI schema: no 5xx, every status documented,
every response body matching its schema. Bounded (``max_examples``) so CI stays within minutes.

``negative_data_rejection`` is left out: FastAPI ignores unknown query parameters (as most
APIs do), and the generated "missing Authorization" cases are overridden by the token we send.

Runs with a token configured (as a deployment would), sending it, so the write endpoints are
exercised rather than refused; the caps are lowered so generated sweeps and simulations stay small.
"""

from __future__ import annotations

import pytest
import schemathesis
from hypothesis import HealthCheck, settings
from schemathesis import checks

from helpers import API, TOKEN

from app.main import create_app

AUTH = {"Authorization": f"Bearer {TOKEN}"}
CHECKS = [checks.not_a_server_error, checks.status_code_conformance, checks.content_type_conformance,
          checks.response_schema_conformance, checks.response_headers_conformance]


@pytest.fixture
def api_schema(make_settings, synthetic_log_csv):
    from fastapi.testclient import TestClient

    s = make_settings(api_token=TOKEN, max_speeds_per_sweep=200, sync_speeds_limit=100,
                      max_simulation_samples=20_000, sync_simulation_samples=5_000, max_upload_mb=1.0,
                      max_request_mb=1.0, job_workers=1)
    # Seed a vehicle and a log (ids 1) so that generated ids sometimes exist.
    with TestClient(create_app(s)) as c:
        assert c.post(f"{API}/vehicles", json={"name": "seed", "preset": "ttw_ct29"}, headers=AUTH).status_code == 201
        assert c.post(f"{API}/logs", files={"file": ("seed.csv", synthetic_log_csv, "text/csv")},
                      headers=AUTH).status_code == 201
    return schemathesis.openapi.from_asgi("/openapi.json", create_app(s))


schema = schemathesis.pytest.from_fixture("api_schema")


@schema.parametrize()
@settings(max_examples=25, deadline=None, suppress_health_check=list(HealthCheck))
def test_api_conforms_to_its_schema(case):
    case.call_and_validate(headers=AUTH, checks=CHECKS)
