"""The ORM metadata and the Alembic migrations agree; upgrade/downgrade round-trips, on SQLite and
on a real PostgreSQL server (``tests/app/pg.py``; skipped where its binaries are not installed)."""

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
