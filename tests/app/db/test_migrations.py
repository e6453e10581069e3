"""The ORM metadata and the Alembic migrations agree; upgrade/downgrade round-trips, on SQLite and
on a real PostgreSQL server (``tests/app/pg.py``; skipped where its binaries are not installed)."""

import json
import re

import pytest
from alembic.autogenerate import compare_metadata
from alembic.runtime.migration import MigrationContext
from sqlalchemy import inspect, text

from app.db import migrate
from app.db.base import Base
from app.db.session import create_database

TABLES = {"vehicles", "track_logs", "cached_results", "jobs"}


@pytest.fixture(params=["sqlite", "postgresql"])
def empty_url(request, tmp_path):
    """The URL of an empty database of each backend."""
    if request.param == "sqlite":
        yield f"sqlite:///{tmp_path / 'm.sqlite3'}"
        return
    server = request.getfixturevalue("postgres_server")
    name = server.create_database()
    yield server.url(name)
    server.drop_database(name)


def _diff(engine):
    with engine.connect() as conn:
        ctx = MigrationContext.configure(conn, opts={"compare_type": True,
                                                     "compare_server_default": migrate.compare_server_default})
        return compare_metadata(ctx, Base.metadata)


def test_upgrade_from_empty_matches_the_orm_metadata(empty_url):
    db = create_database(empty_url)
    assert migrate.current_revision(db.engine) is None
    migrate.upgrade(db.engine)
    assert migrate.is_up_to_date(db.engine)
    assert TABLES <= set(inspect(db.engine).get_table_names())
    assert _diff(db.engine) == []
    db.dispose()


def test_downgrade_to_base_and_upgrade_again(empty_url):
    db = create_database(empty_url)
    migrate.upgrade(db.engine)
    migrate.downgrade(db.engine, "base")
    assert migrate.current_revision(db.engine) is None
    assert not (TABLES & set(inspect(db.engine).get_table_names()))
    migrate.upgrade(db.engine)
    assert _diff(db.engine) == []
    migrate.upgrade(db.engine)  # idempotent at head
    db.dispose()


def test_a_changed_json_default_is_seen_on_every_backend(empty_url):
    """The JSON-default comparison (text on PostgreSQL, where json has no '=') still finds a change."""
    db = create_database(empty_url)
    migrate.upgrade(db.engine)
    col = Base.metadata.tables["vehicles"].c.effects
    old = col.server_default
    try:
        from sqlalchemy.schema import DefaultClause
        col.server_default = DefaultClause("[1]")
        assert any("modify_default" in repr(d) for d in _diff(db.engine)), _diff(db.engine)
    finally:
        col.server_default = old
    db.dispose()


def test_upgrade_keeps_rows_of_an_older_schema(empty_url):
    """0002 gives the vehicles of 0001 their version 1 (an INSERT ... SELECT with a JSON literal)."""
    db = create_database(empty_url)
    migrate.upgrade(db.engine, "0001")
    with db.engine.begin() as conn:
        conn.execute(text("INSERT INTO vehicles (name, model, preset, overrides, parameters, created_at, updated_at) "
                          "VALUES ('old', 'sharp71_equivalent', NULL, '{}', '{\"m_kg\": 1.5}', "
                          "'2026-01-01 00:00:00', '2026-01-01 00:00:00')"))
    migrate.upgrade(db.engine)
    with db.engine.begin() as conn:
        row = conn.execute(text("SELECT v.version, vv.number, vv.effects, vv.parameters FROM vehicles v "
                                "JOIN vehicle_versions vv ON vv.vehicle_id = v.id")).one()
    import json
    effects = row[2] if isinstance(row[2], list) else json.loads(row[2])
    params = row[3] if isinstance(row[3], dict) else json.loads(row[3])
    assert (row[0], row[1], effects, params) == (1, 1, [], {"m_kg": 1.5})
    db.dispose()


def test_ids_are_never_reused_after_a_delete(empty_url):
    """SQLite needs AUTOINCREMENT (0003) for this; PostgreSQL's sequences never hand a value out twice."""
    db = create_database(empty_url)
    migrate.upgrade(db.engine)
    insert = text("INSERT INTO vehicles (name, model, overrides, parameters, effects, version, created_at, "
                  "updated_at) VALUES (:n, 'm', '{}', '{}', '[]', 1, '2026-01-01 00:00:00', '2026-01-01 00:00:00')")
    with db.engine.begin() as conn:
        conn.execute(insert, {"n": "a"})
        conn.execute(insert, {"n": "b"})
        last = conn.execute(text("SELECT max(id) FROM vehicles")).scalar()
        conn.execute(text("DELETE FROM vehicles WHERE id = :i"), {"i": last})
        conn.execute(insert, {"n": "c"})
        assert conn.execute(text("SELECT id FROM vehicles WHERE name = 'c'")).scalar() == last + 1
    db.dispose()


def test_the_scripts_are_found_without_an_ini_file():
    """A non-editable install has no alembic.ini on a known path: the config is built in code."""
    from alembic.script import ScriptDirectory

    script = ScriptDirectory.from_config(migrate.alembic_config())
    assert script.get_current_head() == migrate.head_revision()
    assert [r.revision for r in script.walk_revisions()][-1] == "0001"


def test_the_app_upgrades_an_empty_database_at_start(make_client, tmp_path):
    from app.core.config import Settings

    data = tmp_path / "fresh" / "nested"
    client = make_client(Settings(data_dir=data, job_engine="local"))
    assert (data / "ttw.sqlite3").exists()
    body = client.get("/api/v1/vehicles").json()
    assert (body["items"], body["total"]) == ([], 0)


def test_the_app_upgrades_an_empty_postgresql_database_at_start(make_client, tmp_path, postgres_server):
    from app.core.config import Settings

    name = postgres_server.create_database()   # left to the throwaway server (the client still uses it)
    client = make_client(Settings(data_dir=tmp_path / "d", database_url=postgres_server.url(name),
                                  job_engine="local", job_processes=False))
    assert client.get("/api/v1/health").json()["status"] == "ok"
    body = client.get("/api/v1/vehicles").json()
    assert (body["items"], body["total"]) == ([], 0)
    r = client.post("/api/v1/vehicles", json={"name": "pg", "preset": "ttw_ct29"})
    assert r.status_code == 201, r.text


def test_0003_keeps_every_row_and_stops_id_reuse(tmp_path):
    """Rebuilding the tables for AUTOINCREMENT must not cascade: versions, logs and comparisons of
    existing vehicles survive the upgrade, and a deleted id is not handed out again afterwards."""
    db = create_database(f"sqlite:///{tmp_path / 'm.sqlite3'}")
    migrate.upgrade(db.engine, "0002")
    with db.engine.begin() as conn:
        for vid in (1, 2, 3):
            conn.execute(text("INSERT INTO vehicles (id, name, model, preset, overrides, parameters, effects, version, "
                              "created_at, updated_at) VALUES (:i, :n, 'sharp71_equivalent', NULL, '{}', '{}', '[]', 1, "
                              "'2026-01-01 00:00:00', '2026-01-01 00:00:00')"), {"i": vid, "n": f"v{vid}"})
            conn.execute(text("INSERT INTO vehicle_versions (vehicle_id, number, model, parameters, effects, note, "
                              "created_at) VALUES (:i, 1, 'sharp71_equivalent', '{}', '[]', '', '2026-01-01 00:00:00')"),
                         {"i": vid})
        conn.execute(text("INSERT INTO track_logs (id, name, vehicle_id, speed_kmh, format, size_bytes, sha256, content, "
                          "summary, created_at) VALUES (7, 'l', 2, 60, 'csv', 1, 'ab', x'00', '{}', "
                          "'2026-01-01 00:00:00')"))
        conn.execute(text("DELETE FROM vehicles WHERE id = 3"))   # cascades its version (foreign keys on)
    migrate.upgrade(db.engine)
    with db.engine.begin() as conn:
        assert conn.execute(text("SELECT count(*) FROM vehicle_versions")).scalar() == 2
        assert conn.execute(text("SELECT vehicle_id FROM track_logs")).scalar() == 2
        assert conn.execute(text("PRAGMA foreign_keys")).scalar() == 1
        assert "AUTOINCREMENT" in conn.execute(text("SELECT sql FROM sqlite_master WHERE name = 'vehicles'")).scalar()
        conn.execute(text("DELETE FROM vehicle_versions WHERE vehicle_id = 2"))
        conn.execute(text("DELETE FROM track_logs"))
        conn.execute(text("DELETE FROM vehicles WHERE id = 2"))
        conn.execute(text("INSERT INTO vehicles (name, model, overrides, parameters, effects, version, created_at, "
                          "updated_at) VALUES ('new', 'm', '{}', '{}', '[]', 1, '2026-01-01 00:00:00', "
                          "'2026-01-01 00:00:00')"))
        assert conn.execute(text("SELECT id FROM vehicles WHERE name = 'new'")).scalar() == 3
    migrate.downgrade(db.engine, "0002")
    migrate.upgrade(db.engine)
    assert _diff(db.engine) == []
    db.dispose()


def test_the_pool_is_sized_from_the_workers(make_client):
    client = make_client(request_threads=12, job_workers=3, short_job_workers=2)
    pool = client.app.state.services.db.engine.pool
    assert pool.size() == 12 + 3 + 2 + 4


def _migrate_in_process(url: str, barrier) -> str:
    from app.db import migrate
    from app.db.session import create_database

    db = create_database(url)
    try:
        barrier.wait(timeout=60)
        migrate.upgrade(db.engine)
        return "ok"
    except Exception as exc:  # reported to the parent
        return f"{type(exc).__name__}: {exc}"[:300]
    finally:
        db.dispose()


def test_server_processes_starting_at_once_on_an_empty_postgresql_database_migrate_in_turn(postgres_server):
    """Without the advisory lock of ``migrate._run`` the racers fail with DuplicateTable (measured)."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    url = postgres_server.url(postgres_server.create_database())
    ctx = multiprocessing.get_context("spawn")
    with ctx.Manager() as manager:
        barrier = manager.Barrier(3)
        with ProcessPoolExecutor(3, mp_context=ctx) as pool:
            results = list(pool.map(_migrate_in_process, [url] * 3, [barrier] * 3))
    assert results == ["ok"] * 3, results
    db = create_database(url)
    assert migrate.is_up_to_date(db.engine) and _diff(db.engine) == []
    db.dispose()


# -- 0004: castor, newton metres ----------------------------------------------------------------

#: The old names 0004 renames, written out here (not read from the migration or the code).
OLD_WORD = re.compile(r"\b(caster_angle_rad|peak_nm|peak_nm_se|torque_nm|steer_torque_nm)\b")


def _rows_of_0003(version: str):
    """Rows a 0003 database held, with the old names: a vehicle (overrides, full set, two versions, a
    note), a steering-impulse job and its cached answer, a failed job, a comparison, an accepted
    diagnosis, and a log whose summary names the file's steer_torque_Nm column (left alone)."""
    import datetime as dt

    from ttw_core.params.presets import get_preset

    at = dt.datetime(2026, 12, 1, tzinfo=dt.timezone.utc)
    params = {("caster_angle_rad" if k == "castor_angle_rad" else k): v
              for k, v in get_preset("ttw_ct29").params.model_dump(mode="json").items()}
    params["caster_angle_rad"] = 0.15
    params["uncertainty"] = {**params["uncertainty"], "caster_angle_rad": 0.01}
    physical = {k: v for k, v in params.items() if k != "uncertainty"}
    body = {"model": "sharp71_equivalent", "method": "linear", "hold": "foh", "speed_kmh": 65.0,
            "sample_rate_hz": 1000.0, "pre_trigger_s": 0.0, "n_samples": 3, "time_s": [0.0, 0.001, 0.002],
            "steer_torque_nm": [0.0, 1.25, 2.49], "outputs": {"steer_angle": [0.0, 1e-06, 4e-06]}, "states": None,
            "units": {"time_s": "s", "steer_torque_nm": "N m", "steer_angle": "rad"}, "terminated": False,
            "termination_reason": None, "termination_time_s": None, "cached": True}
    candidate = {"kind": "parameter", "name": "caster_angle_rad", "values": {"caster_angle_rad": 0.152},
                 "standard_errors": {"caster_angle_rad": 0.004}, "error_after": 0.18, "error_reduction": 0.1,
                 "bic": -10.0, "criterion_difference": -12.5, "identifiability": {"max_correlation": 0.2},
                 "screen_score": None, "fit_seconds": 0.5, "model": None, "parameters": None}
    diagnosis = {"id": "d" * 64, "vehicle_id": 1, "version": 1, "log_ids": [], "verdict": "recalibrate",
                 "explanation": "Recalibrate caster_angle_rad to 0.152 +- 0.004: error 0.200 -> 0.180.",
                 "criterion": "BIC with effective sample size", "n_samples": 6000, "n_effective_samples": 500.0,
                 "baseline_error": 0.2, "noise_floor": 0.05, "candidates": [candidate], "seconds": 3.0,
                 "cached": False}
    pulse = {"peak_nm": 20.1, "peak_nm_se": 0.3, "start_s": 0.0, "start_s_se": 0.001, "duration_s": 0.05,
             "duration_s_se": 0.001}
    torque = {"type": "half_sine", "peak_nm": 20.0, "duration_s": 0.05, "start_s": 0.0}
    inputs = {"speed_kmh": 65.0, "torque": torque, "duration_s": 0.002, "sample_rate_hz": 1000.0,
              "pre_trigger_s": 0.0, "method": "linear", "hold": "foh", "include_states": False}
    return {
        "vehicles": [{"id": 1, "name": "old", "model": "sharp71_equivalent", "preset": "ttw_ct29",
                      "overrides": {"caster_angle_rad": 0.15}, "parameters": params, "effects": [], "version": 2,
                      "created_at": at, "updated_at": at}],
        "vehicle_versions": [
            {"id": 1, "vehicle_id": 1, "number": 1, "model": "sharp71_equivalent", "parameters": params,
             "effects": [], "note": "created", "created_at": at},
            {"id": 2, "vehicle_id": 1, "number": 2, "model": "sharp71_equivalent", "parameters": params,
             "effects": [], "note": "recalibrated caster_angle_rad from diagnosis dddddddddddd", "created_at": at}],
        "cached_results": [{"key": "c" * 64, "kind": "steer-impulse", "package_version": version,
                            "body": json.dumps(body, separators=(",", ":")), "created_at": at}],
        "jobs": [
            {"id": "a" * 32, "kind": "steer-impulse", "state": "succeeded", "progress": 1.0, "created_at": at,
             "request": {"kind": "steer-impulse", "model": "sharp71_equivalent", "parameters": physical,
                         "inputs": inputs},
             "result_key": "c" * 64, "started_at": at, "finished_at": at},
            {"id": "b" * 32, "kind": "steer-impulse", "state": "failed", "progress": 0.0, "created_at": at,
             "request": {"kind": "steer-impulse", "model": "sharp71_equivalent", "parameters": physical,
                         "inputs": {**inputs, "torque": {**torque, "peak_nm": 1e5}}},
             "error": {"status_code": 422, "detail": [{"loc": ["body", "torque", "peak_nm"],
                                                       "msg": "Input should be less than or equal to 10000",
                                                       "type": "less_than_equal"}]},
             "finished_at": at}],
        "comparisons": [{"id": 1, "vehicle_id": 1, "version": 1, "log_ids": [], "calibrate": ["caster_angle_rad"],
                         "total_error": 0.2, "created_at": at,
                         "result": {"model": "sharp71_equivalent", "effects": [],
                                    "calibrated": {"caster_angle_rad": {"value": 0.152, "se": 0.004}},
                                    "logs": [{"name": "run 1", "speed_kmh": 65.0, "pulse": pulse}]}}],
        "diagnoses": [{"id": "d" * 64, "vehicle_id": 1, "version": 1, "log_ids": [], "result": diagnosis,
                       "accepted_candidate": "caster_angle_rad", "accepted_version": 2, "created_at": at}],
        "track_logs": [{"id": 1, "name": "run 1", "vehicle_id": 1, "speed_kmh": 65.0, "format": "csv",
                        "size_bytes": 1, "sha256": "ab", "content": b"\x00", "created_at": at,
                        "summary": {"columns": ["time_s", "steer_torque_Nm"], "source_units": {"steer_torque": "Nm"}}}],
    }


def _read(engine, rows):
    """The rows of ``rows``' tables as stored now (JSON decoded; the cached body parsed)."""
    out = {}
    with engine.connect() as conn:
        for name, items in rows.items():
            table = Base.metadata.tables[name]
            pk = list(table.primary_key.columns)[0]
            got = [dict(r._mapping) for r in conn.execute(table.select().order_by(pk))]
            for r in got:
                if name == "cached_results":
                    r["body"] = json.loads(r["body"])
            out[name] = [{k: r[k] for k in item} for r, item in zip(got, items)]
    return out


def test_0004_renames_castor_and_the_torques_in_every_stored_json(empty_url, tmp_path):
    """A 0003 database holding the old names, upgraded, reads back through the service with the new
    ones only (the cached answer of a job in the new shape, the vehicle usable); downgraded, every row
    is as it was. The log summary, which describes a file, is not touched either way."""
    from fastapi.testclient import TestClient

    from app.core.config import Settings
    from app.main import create_app
    from app.schemas.simulations import SimulationOut
    from app.services.tasks import package_version

    db = create_database(empty_url)
    migrate.upgrade(db.engine, "0003")
    rows = _rows_of_0003(package_version())
    with db.engine.begin() as conn:
        for name in ("vehicles", "vehicle_versions", "track_logs", "cached_results", "jobs", "comparisons",
                     "diagnoses"):
            for row in rows[name]:
                conn.execute(Base.metadata.tables[name].insert(), row)
    before = _read(db.engine, rows)
    assert OLD_WORD.search(json.dumps(before, default=str))
    migrate.upgrade(db.engine)
    assert migrate.current_revision(db.engine) == "0004"
    after = _read(db.engine, rows)
    stored = json.dumps({k: v for k, v in after.items() if k != "track_logs"}, default=str)
    assert not OLD_WORD.search(stored), OLD_WORD.findall(stored)
    assert after["track_logs"] == before["track_logs"]
    assert after["cached_results"][0]["body"]["steer_torque_Nm"] == [0.0, 1.25, 2.49]
    db.dispose()

    settings = Settings(data_dir=tmp_path / "d", database_url=empty_url, job_engine="local", job_processes=False)
    with TestClient(create_app(settings)) as client:
        texts = []

        def get(path):
            r = client.get(f"/api/v1{path}")
            assert r.status_code == 200, (path, r.text)
            texts.append(r.text)
            return r.json()
        v = get("/vehicles/1")
        assert v["parameters"]["castor_angle_rad"] == 0.15 and v["overrides"] == {"castor_angle_rad": 0.15}
        assert v["parameters"]["uncertainty"]["castor_angle_rad"] == 0.01
        versions = get("/vehicles/1/versions")["items"]
        assert versions[1]["note"] == "recalibrated castor_angle_rad from diagnosis dddddddddddd"
        job = get(f"/jobs/{'a' * 32}")
        assert job["state"] == "succeeded"
        SimulationOut.model_validate(job["result"])     # the stored answer in the schema of today's 200
        assert job["result"]["steer_torque_Nm"] == [0.0, 1.25, 2.49]
        assert job["result"]["units"]["steer_torque_Nm"] == "N m"
        failed = get(f"/jobs/{'b' * 32}")
        assert failed["error"]["detail"][0]["loc"] == ["body", "torque", "peak_Nm"]
        comparison = get("/comparisons/1")
        assert comparison["calibrate"] == ["castor_angle_rad"]
        assert set(comparison["result"]["calibrated"]) == {"castor_angle_rad"}
        assert comparison["result"]["logs"][0]["pulse"]["peak_Nm"] == 20.1
        assert comparison["result"]["logs"][0]["pulse"]["peak_Nm_se"] == 0.3
        diagnosis = get(f"/diagnoses/{'d' * 64}")
        assert diagnosis["accepted_candidate"] == "castor_angle_rad" == diagnosis["candidates"][0]["name"]
        assert diagnosis["candidates"][0]["values"] == {"castor_angle_rad": 0.152}
        assert diagnosis["explanation"].startswith("Recalibrate castor_angle_rad to 0.152")
        get("/vehicles/1/history")
        for text_ in texts:
            assert not OLD_WORD.search(text_), OLD_WORD.findall(text_)
        r = client.post("/api/v1/analyses/root-locus",
                        json={"vehicle_id": 1, "speeds_kmh": {"start": 20, "stop": 40, "step": 10}})
        assert r.status_code == 200, r.text          # the stored set validates under the new name

    db = create_database(empty_url)
    migrate.downgrade(db.engine, "0003")
    assert _read(db.engine, rows) == before
    db.dispose()
