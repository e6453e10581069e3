"""Alembic, configured programmatically (works from a wheel: no alembic.ini needed).

The scripts live in the top-level ``migrations`` package; ``migrations/alembic.ini`` is
there for people who prefer the ``alembic`` command
(``alembic -c migrations/alembic.ini upgrade head``, URL from ``TTW_DATABASE_URL``).
"""

from __future__ import annotations

from pathlib import Path

from alembic import command
from alembic.config import Config
from alembic.runtime.migration import MigrationContext
from alembic.script import ScriptDirectory
from sqlalchemy import Engine


def script_location() -> Path:
    import migrations

    return Path(migrations.__file__).resolve().parent


def alembic_config(engine: Engine | None = None, url: str | None = None) -> Config:
    """A Config pointing at the packaged scripts; ``engine`` (preferred) or ``url`` as target."""
    cfg = Config()
    cfg.set_main_option("script_location", str(script_location()))
    if url is not None:
        cfg.set_main_option("sqlalchemy.url", url.replace("%", "%%"))
    if engine is not None:
        cfg.attributes["engine"] = engine
    return cfg


#: Key of the PostgreSQL advisory lock held while migrating (any constant unique to this schema).
MIGRATION_LOCK_KEY = 0x7477_0016


def _run(engine: Engine, fn, revision: str) -> None:
    """Run an Alembic command in one transaction. On SQLite, foreign keys are off meanwhile:
    rebuilding a table (batch mode: copy, drop, rename) must not cascade the drop to the rows
    that reference it. The pragma cannot change inside a transaction, so it is set before.

    On PostgreSQL the transaction first takes an advisory lock: several server processes started
    at once on an empty database (``uvicorn --workers N``) then migrate one after the other, and
    the later ones find the schema at head, instead of racing to create the same tables (a
    duplicate-key error that kills the worker; SQLite's file lock serialises them by itself)."""
    sqlite = engine.dialect.name == "sqlite"
    with engine.connect() as connection:
        if sqlite:
            connection.exec_driver_sql("PRAGMA foreign_keys=OFF")
            connection.commit()
        try:
            with connection.begin():
                if engine.dialect.name == "postgresql":
                    connection.exec_driver_sql(f"SELECT pg_advisory_xact_lock({MIGRATION_LOCK_KEY})")
                cfg = alembic_config()
                cfg.attributes["connection"] = connection
                fn(cfg, revision)
                if sqlite:
                    bad = connection.exec_driver_sql("PRAGMA foreign_key_check").fetchall()
                    if bad:
                        raise RuntimeError(f"foreign key violations after the migration: {bad[:5]}")
        finally:
            if sqlite:
                connection.exec_driver_sql("PRAGMA foreign_keys=ON")
                connection.commit()


def upgrade(engine: Engine, revision: str = "head") -> None:
    """Upgrade the schema (creates every table on an empty database)."""
    _run(engine, command.upgrade, revision)


def downgrade(engine: Engine, revision: str = "base") -> None:
    _run(engine, command.downgrade, revision)


def current_revision(engine: Engine) -> str | None:
    with engine.connect() as connection:
        return MigrationContext.configure(connection).get_current_revision()


def head_revision() -> str | None:
    return ScriptDirectory.from_config(alembic_config()).get_current_head()


def is_up_to_date(engine: Engine) -> bool:
    return current_revision(engine) == head_revision()


def compare_server_default(context, inspected_column, metadata_column, inspected_default, metadata_default,
                           rendered_metadata_default):
    """Alembic's ``compare_server_default`` hook: PostgreSQL's ``json`` type has no ``=`` operator,
    so Alembic's own check (``SELECT '[]'::json = '[]'``) fails there; a JSON column's default is
    compared as text instead (``'[]'::json`` against ``'[]'``). Other columns: Alembic decides."""
    import re

    from sqlalchemy import JSON

    if context.dialect.name != "postgresql" or not isinstance(metadata_column.type, JSON):
        return None
    def text(value):
        if value is None:
            return None
        value = re.sub(r"::jsonb?$", "", str(value).strip())
        return value.strip("'\"")
    return text(inspected_default) != text(rendered_metadata_default)
