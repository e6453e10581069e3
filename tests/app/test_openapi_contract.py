"""Schemathesis against the app's own OpenAPI schema: no 5xx, every status documented,
every response body matching its schema. Bounded (``max_examples``) so CI stays within minutes.

``negative_data_rejection`` is left out: FastAPI ignores unknown query parameters (as most
APIs do), and the generated "missing Authorization" cases are overridden by the token we send.

Runs with a token configured (as a deployment would), sending it, so the write endpoints are
exercised rather than refused; the caps are lowered so generated sweeps and simulations stay small.
"""

from __future__ import annotations

import re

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
@settings(max_examples=3, deadline=None, suppress_health_check=list(HealthCheck))
def test_api_conforms_to_its_schema(case):
    case.call_and_validate(headers=AUTH, checks=CHECKS)


# -- the API's conventions, read off the OpenAPI document (README "API conventions") ---------------

@pytest.fixture(scope="module")
def spec():
    return create_app().openapi()


def _resolve(spec, schema):
    while "$ref" in schema:
        schema = spec["components"]["schemas"][schema["$ref"].rsplit("/", 1)[1]]
    return schema


def _operations(spec):
    for path, ops in spec["paths"].items():
        for method, op in ops.items():
            yield path, method, op


def _json_2xx(spec, op):
    for code, r in op["responses"].items():
        schema = r.get("content", {}).get("application/json", {}).get("schema")
        if code.startswith("2") and schema is not None:
            yield code, _resolve(spec, schema)


def test_every_collection_is_one_envelope_with_paging(spec):
    """No bare arrays: a list is {items, total, limit, offset}, and its route takes limit and offset."""
    pages = 0
    for path, method, op in _operations(spec):
        for code, schema in _json_2xx(spec, op):
            assert schema.get("type") != "array", (method, path, "answers a bare array")
            props = schema.get("properties", {})
            if "items" in props and props["items"].get("type") == "array":
                pages += 1
                assert {"items", "total", "limit", "offset"} <= set(schema.get("required", [])), (method, path)
                query = {p["name"] for p in op.get("parameters", []) if p["in"] == "query"}
                assert {"limit", "offset"} <= query, (method, path)
    assert pages >= 9   # vehicles, logs, jobs, models, presets, effects, studies, versions, comparisons


def test_one_id_kind_per_resource_family(spec):
    """Stored records: integers >= 1; jobs: 32 hex digits; content-addressed results: 64 hex digits."""
    seen = set()
    for path, method, op in _operations(spec):
        for p in op.get("parameters", []):
            if p["in"] != "path" or not p["name"].endswith("_id"):
                continue
            s = p["schema"]
            if s["type"] == "integer":
                assert s["minimum"] == 1, (path, p["name"])
                kind = "integer"
            else:
                assert s.get("pattern") in (r"^[0-9a-f]{32}$", r"^[0-9a-f]{64}$"), (path, p["name"], s)
                kind = s["pattern"]
            family = p["name"]
            assert (family, kind) in seen or not any(f == family for f, _ in seen), (path, family, "two id kinds")
            seen.add((family, kind))
    assert ("job_id", r"^[0-9a-f]{32}$") in seen and ("diagnosis_id", r"^[0-9a-f]{64}$") in seen
    assert ("vehicle_id", "integer") in seen and ("log_id", "integer") in seen


def _numeric(schema) -> bool:
    """A number, a list of numbers, or either or null."""
    options = schema.get("anyOf", [schema])
    return any(o.get("type") in ("number", "integer") or (o.get("type") == "array" and _numeric(o.get("items", {})))
               for o in options)


def _property_names(spec):
    for name, schema in spec["components"]["schemas"].items():
        for prop, sub in schema.get("properties", {}).items():
            yield name, prop, sub
    for path, method, op in _operations(spec):
        for p in op.get("parameters", []):
            yield f"{method} {path}", p["name"], p.get("schema", {})


def test_names_carry_units_one_way(spec):
    """Speeds in km/h at the edge, a version is `version` (newtons and castor: the test below)."""
    for where, prop, schema in _property_names(spec):
        low = prop.lower()
        assert not low.endswith(("_mps", "_m_per_s")), (where, prop, "speeds are km/h at the edge")
        if "speed" in low and _numeric(schema):
            assert "kmh" in low, (where, prop, "a speed without km/h in its name")
        assert prop != "number", (where, prop, "a version is `version`")


#: A newton written with a lower-case n: ``_nm`` reads as nanometres; ``_nms_per_rad``, ``_n_per_m``
#: and a final ``_n`` likewise. Unit suffixes are lower-case except the newton (README "API conventions").
LOWER_CASE_NEWTON = re.compile(r"_(?:n|nm|nms)(?:_per_|$)")


def _all_property_names(schema):
    """Every key of every ``properties`` mapping in a JSON schema (nested objects, $defs, unions)."""
    if isinstance(schema, dict):
        for key, sub in schema.items():
            if key == "properties" and isinstance(sub, dict):
                yield from sub
            yield from _all_property_names(sub)
    elif isinstance(schema, list):
        for sub in schema:
            yield from _all_property_names(sub)


def test_no_name_writes_the_newton_lower_case_or_caster(spec, client):
    """Every name a client reads or writes: the OpenAPI document's properties and query/path parameters,
    each model's parameter set (``parameter_schema``, which the ``parameters`` objects take) and each
    effect's parameters. ``_Nm`` for newton metres, never ``_nm``; castor, never caster."""
    names = {(f"{m} {p}", n) for p, m, op in _operations(spec) for n in (q["name"] for q in op.get("parameters", []))}
    names |= {("openapi", n) for n in _all_property_names(spec)}
    for model in client.get(f"{API}/models", params={"limit": 100}).json()["items"]:
        names |= {(f"model {model['name']}", n) for n in _all_property_names(model["parameter_schema"])}
    for effect in client.get(f"{API}/effects", params={"limit": 100}).json()["items"]:
        names |= {(f"effect {effect['name']}", p["name"]) for p in effect["parameters"]}
    bad = sorted((where, n) for where, n in names if LOWER_CASE_NEWTON.search(n) or "caster" in n.lower())
    assert not bad, bad
    seen = {n for _, n in names}
    # The walk reaches the renamed names (so it cannot pass by finding nothing).
    assert {"peak_Nm", "torque_Nm", "steer_torque_Nm", "castor_angle_rad", "friction_torque_Nm",
            "steer_damping_Nms_per_rad"} <= seen, sorted(seen)


def test_every_operation_documents_its_errors(spec):
    """Each operation with a body or path parameters documents 422 with the error items."""
    for path, method, op in _operations(spec):
        if op.get("requestBody") or any(p["in"] == "path" for p in op.get("parameters", [])):
            assert "422" in op["responses"], (method, path)


def test_background_routes_document_the_job_answer(spec):
    """A route that takes ?background=true documents the 202 with a job; the job's result is the 200's schema."""
    n = 0
    for path, method, op in _operations(spec):
        if any(p["name"] == "background" for p in op.get("parameters", [])):
            n += 1
            accepted = op["responses"].get("202", {}).get("content", {}).get("application/json", {}).get("schema", {})
            assert accepted.get("$ref", "").endswith("/JobAccepted"), (method, path)
            assert any(code == "200" for code, _ in _json_2xx(spec, op)), (method, path)
    assert n >= 5   # root locus, decay rate, mode shapes, steer impulse, fit
