"""The ORM metadata and the Alembic migrations agree; upgrade/downgrade round-trips."""

from alembic.autogenerate import compare_metadata
from alembic.runtime.migration import MigrationContext
from sqlalchemy import inspect

from app.db import migrate
from app.db.base import Base
from app.db.session import create_database

TABLES = {"vehicles", "track_logs", "cached_results", "jobs"}


def _diff(engine):
    with engine.connect() as conn:
        ctx = MigrationContext.configure(conn, opts={"compare_type": True, "compare_server_default": True})
        return compare_metadata(ctx, Base.metadata)


def test_upgrade_from_empty_matches_the_orm_metadata(tmp_path):
    db = create_database(f"sqlite:///{tmp_path / 'm.sqlite3'}")
    assert migrate.current_revision(db.engine) is None
    migrate.upgrade(db.engine)
    assert migrate.is_up_to_date(db.engine)
    assert TABLES <= set(inspect(db.engine).get_table_names())
    assert _diff(db.engine) == []
    db.dispose()


def test_downgrade_to_base_and_upgrade_again(tmp_path):
    db = create_database(f"sqlite:///{tmp_path / 'm.sqlite3'}")
    migrate.upgrade(db.engine)
    migrate.downgrade(db.engine, "base")
    assert migrate.current_revision(db.engine) is None
    assert not (TABLES & set(inspect(db.engine).get_table_names()))
    migrate.upgrade(db.engine)
    assert _diff(db.engine) == []
    migrate.upgrade(db.engine)  # idempotent at head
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
    client = make_client(Settings(data_dir=data))
    assert (data / "ttw.sqlite3").exists()
    assert client.get("/api/v1/vehicles").json() == {"items": [], "total": 0}


def test_0003_keeps_every_row_and_stops_id_reuse(tmp_path):
    """Rebuilding the tables for AUTOINCREMENT must not cascade: versions, logs and comparisons of
    existing vehicles survive the upgrade, and a deleted id is not handed out again afterwards."""
    from sqlalchemy import text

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
