"""Reliability: ids never reused (SQLite AUTOINCREMENT), parsed log samples stored once.

Revision ID: 0003
Revises: 0002
Create Date: 2026-12-15

SQLite hands out max(id) + 1 for a plain ``INTEGER PRIMARY KEY``, so the id of the last row
deleted comes back; an id that names a deleted vehicle or log in a client's URL (or in a cached
result) must never name another. The tables with integer ids are rebuilt with AUTOINCREMENT
(``app.db.migrate.upgrade`` runs migrations with foreign keys off, so the rebuild cascades
nothing). ``track_logs.arrays`` holds the parsed samples (compressed .npz); older rows keep
None and are parsed from ``content`` when read.
"""
from typing import Sequence, Union

import sqlalchemy as sa
from alembic import op

revision: str = "0003"
down_revision: Union[str, None] = "0002"
branch_labels: Union[str, Sequence[str], None] = None
depends_on: Union[str, Sequence[str], None] = None

TABLES = ("vehicles", "track_logs", "vehicle_versions", "comparisons")


def _rebuild(autoincrement: bool) -> None:
    if op.get_bind().dialect.name != "sqlite":
        return  # other backends never reuse sequence values
    for table in TABLES:
        with op.batch_alter_table(table, recreate="always",
                                  table_kwargs={"sqlite_autoincrement": autoincrement}) as batch:
            pass


def upgrade() -> None:
    with op.batch_alter_table("track_logs") as batch:
        batch.add_column(sa.Column("arrays", sa.LargeBinary(), nullable=True))
    _rebuild(True)


def downgrade() -> None:
    with op.batch_alter_table("track_logs") as batch:
        batch.drop_column("arrays")
    _rebuild(False)
