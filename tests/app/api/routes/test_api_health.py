from helpers import API


def test_health_reports_status_and_version(client):
    import ttw_core

    r = client.get(f"{API}/health")
    assert r.status_code == 200
    body = r.json()
    assert body["status"] == "ok" and body["database"] == "ok"
    assert body["version"] == ttw_core.__version__
    assert set(body) == {"status", "version", "api_version", "database"}


def test_health_is_503_when_the_database_is_unreachable(client):
    from app.db.session import create_database

    client.app.state.services.db = create_database("sqlite:////nonexistent-dir/ttw.sqlite3")
    r = client.get(f"{API}/health")
    assert r.status_code == 503
    assert r.json()["database"] == "unavailable" and r.json()["status"] == "degraded"


def test_unknown_route_is_404_json(client):
    r = client.get(f"{API}/nope")
    assert r.status_code == 404
    assert r.json() == {"detail": "Not Found"}


def test_openapi_lists_every_endpoint_with_examples(client):
    spec = client.get("/openapi.json").json()
    paths = spec["paths"]
    expected = {
        ("get", "/api/v1/health"), ("get", "/api/v1/models"), ("get", "/api/v1/presets"),
        ("get", "/api/v1/presets/{name}"), ("post", "/api/v1/vehicles"), ("get", "/api/v1/vehicles"),
        ("get", "/api/v1/vehicles/{vehicle_id}"), ("put", "/api/v1/vehicles/{vehicle_id}"),
        ("delete", "/api/v1/vehicles/{vehicle_id}"), ("post", "/api/v1/analyses/root-locus"),
        ("post", "/api/v1/analyses/decay-rate"), ("post", "/api/v1/analyses/mode-shapes"),
        ("post", "/api/v1/simulations/steer-impulse"), ("post", "/api/v1/logs"), ("get", "/api/v1/logs"),
        ("get", "/api/v1/logs/{log_id}"), ("delete", "/api/v1/logs/{log_id}"), ("post", "/api/v1/logs/{log_id}/fit"),
        ("get", "/api/v1/jobs/{job_id}"),
    }
    have = {(m, p) for p, ops in paths.items() for m in ops}
    assert expected <= have
    ids = [op["operationId"] for ops in paths.values() for op in ops.values()]
    assert len(ids) == len(set(ids)) and "root_locus" in ids
    schemas = spec["components"]["schemas"]

    def has_example(ref_or_schema) -> bool:
        if "$ref" in ref_or_schema:
            ref_or_schema = schemas[ref_or_schema["$ref"].rsplit("/", 1)[1]]
        return bool(ref_or_schema.get("examples") or ref_or_schema.get("example"))

    for method, path in expected:
        op = paths[path][method]
        ok = [r for code, r in op["responses"].items() if code.startswith("2")]
        content = [r["content"]["application/json"]["schema"] for r in ok if "content" in r]
        body = op.get("requestBody", {}).get("content", {})
        json_body = body.get("application/json", {}).get("schema")
        if json_body is not None:
            assert has_example(json_body) or "anyOf" in json_body, (method, path)
        for schema in content:
            if schema.get("type") == "array":
                schema = schema["items"]
            assert has_example(schema) or schema == {}, (method, path, schema)
