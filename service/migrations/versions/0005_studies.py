"""studies: a named set of evolution jobs made from one request

Revision ID: 0005_studies
Revises: 0004_generic_queue
Create Date: 2026-12-20 00:45:00

A new table ``studies`` (its request, replicate axis, variant count, work budget — its jobs'
lane-steps summed and the largest —, creation time and its own idempotency key and
fingerprint) and three nullable columns of ``jobs``: ``study_id`` (indexed
with ``variant_index``, references ``studies.id``), ``variant`` (JSON: the variant's values by
path) and ``variant_index`` (0-based). Jobs from before this revision hold NULL in all three:
they belong to no study. The columns are only added (SQLite's ``ALTER TABLE ADD COLUMN``; its
``REFERENCES`` clause is the column's own, so ``DROP COLUMN`` removes it again on downgrade);
no table is rebuilt, so nothing cascades.
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0005_studies"
down_revision: str | None = "0004_generic_queue"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

FOREIGN_KEY = "fk_jobs_study_id"


def upgrade() -> None:
    op.create_table(
        "studies",
        sa.Column("seq", sa.Integer(), autoincrement=True, nullable=False),
        sa.Column("id", sa.String(length=32), nullable=False),
        sa.Column("name", sa.String(length=200), nullable=False),
        sa.Column("request", sa.JSON(), nullable=False),
        sa.Column("replicate_over", sa.String(length=100), nullable=False),
        sa.Column("variants", sa.Integer(), nullable=False),
        sa.Column("lane_steps", sa.BigInteger(), nullable=False),
        sa.Column("max_job_lane_steps", sa.BigInteger(), nullable=False),
        sa.Column("idempotency_key", sa.String(length=200), nullable=True),
        sa.Column("fingerprint", sa.String(length=64), nullable=True),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.PrimaryKeyConstraint("seq"),
        sa.UniqueConstraint("id"),
        sa.UniqueConstraint("idempotency_key"),
    )
    if op.get_bind().dialect.name == "postgresql":
        op.add_column("jobs", sa.Column("study_id", sa.String(length=32), nullable=True))
        op.create_foreign_key(FOREIGN_KEY, "jobs", "studies", ["study_id"], ["id"])
    else:  # SQLite adds a constraint only in the column's own REFERENCES clause
        op.execute("ALTER TABLE jobs ADD COLUMN study_id VARCHAR(32) REFERENCES studies (id)")
    op.add_column("jobs", sa.Column("variant", sa.JSON(), nullable=True))
    op.add_column("jobs", sa.Column("variant_index", sa.Integer(), nullable=True))
    op.create_index("ix_jobs_study", "jobs", ["study_id", "variant_index"], unique=False)


def downgrade() -> None:
    """Back to revision 0004_generic_queue: the studies and the columns go; their jobs stay, as
    ordinary jobs."""
    op.drop_index("ix_jobs_study", table_name="jobs")
    if op.get_bind().dialect.name == "postgresql":
        op.drop_constraint(FOREIGN_KEY, "jobs", type_="foreignkey")
    for column in ("variant_index", "variant", "study_id"):
        op.execute(f"ALTER TABLE jobs DROP COLUMN {column}")
    op.drop_table("studies")
