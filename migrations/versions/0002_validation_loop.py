"""The validation loop: vehicle versions and effects, comparisons, diagnoses.

Revision ID: 0002
Revises: 0001
Create Date: 2026-12-14
"""
from typing import Sequence, Union

import sqlalchemy as sa
from alembic import op

revision: str = "0002"
down_revision: Union[str, None] = "0001"
branch_labels: Union[str, Sequence[str], None] = None
depends_on: Union[str, Sequence[str], None] = None


def upgrade() -> None:
    with op.batch_alter_table("vehicles") as batch:
        batch.add_column(sa.Column("effects", sa.JSON(), nullable=False, server_default="[]"))
        batch.add_column(sa.Column("version", sa.Integer(), nullable=False, server_default="1"))
    op.create_table(
        "vehicle_versions",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("vehicle_id", sa.Integer(), nullable=False),
        sa.Column("number", sa.Integer(), nullable=False),
        sa.Column("model", sa.String(length=64), nullable=False),
        sa.Column("parameters", sa.JSON(), nullable=False),
        sa.Column("effects", sa.JSON(), nullable=False),
        sa.Column("note", sa.Text(), nullable=False),
        sa.Column("created_at", sa.DateTime(), nullable=False),
        sa.ForeignKeyConstraint(["vehicle_id"], ["vehicles.id"],
                                name=op.f("fk_vehicle_versions_vehicle_id_vehicles"), ondelete="CASCADE"),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_vehicle_versions")),
        sa.UniqueConstraint("vehicle_id", "number", name=op.f("uq_vehicle_versions_vehicle_id")),
    )
    op.create_index(op.f("ix_vehicle_versions_vehicle_id"), "vehicle_versions", ["vehicle_id"], unique=False)
    # Existing vehicles get their version 1.
    op.execute("INSERT INTO vehicle_versions (vehicle_id, number, model, parameters, effects, note, created_at) "
               "SELECT id, 1, model, parameters, '[]', 'created', created_at FROM vehicles")
    op.create_table(
        "comparisons",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("vehicle_id", sa.Integer(), nullable=False),
        sa.Column("version", sa.Integer(), nullable=False),
        sa.Column("log_ids", sa.JSON(), nullable=False),
        sa.Column("calibrate", sa.JSON(), nullable=False),
        sa.Column("total_error", sa.Float(), nullable=False),
        sa.Column("result", sa.JSON(), nullable=False),
        sa.Column("created_at", sa.DateTime(), nullable=False),
        sa.ForeignKeyConstraint(["vehicle_id"], ["vehicles.id"],
                                name=op.f("fk_comparisons_vehicle_id_vehicles"), ondelete="CASCADE"),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_comparisons")),
    )
    op.create_index(op.f("ix_comparisons_vehicle_id"), "comparisons", ["vehicle_id"], unique=False)
    op.create_table(
        "diagnoses",
        sa.Column("id", sa.String(length=64), nullable=False),
        sa.Column("vehicle_id", sa.Integer(), nullable=False),
        sa.Column("version", sa.Integer(), nullable=False),
        sa.Column("log_ids", sa.JSON(), nullable=False),
        sa.Column("result", sa.JSON(), nullable=False),
        sa.Column("accepted_candidate", sa.String(length=200), nullable=True),
        sa.Column("accepted_version", sa.Integer(), nullable=True),
        sa.Column("created_at", sa.DateTime(), nullable=False),
        sa.ForeignKeyConstraint(["vehicle_id"], ["vehicles.id"],
                                name=op.f("fk_diagnoses_vehicle_id_vehicles"), ondelete="CASCADE"),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_diagnoses")),
    )
    op.create_index(op.f("ix_diagnoses_vehicle_id"), "diagnoses", ["vehicle_id"], unique=False)


def downgrade() -> None:
    op.drop_index(op.f("ix_diagnoses_vehicle_id"), table_name="diagnoses")
    op.drop_table("diagnoses")
    op.drop_index(op.f("ix_comparisons_vehicle_id"), table_name="comparisons")
    op.drop_table("comparisons")
    op.drop_index(op.f("ix_vehicle_versions_vehicle_id"), table_name="vehicle_versions")
    op.drop_table("vehicle_versions")
    with op.batch_alter_table("vehicles") as batch:
        batch.drop_column("version")
        batch.drop_column("effects")
