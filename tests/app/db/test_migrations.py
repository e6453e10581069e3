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
