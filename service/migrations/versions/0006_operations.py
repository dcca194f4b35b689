"""operations: the workers registry, a token per person, who submitted what, generation timings

Revision ID: 0006_operations
Revises: 0005_studies
Create Date: 2026-12-20 04:10:00

New tables, each read by no part of the queue (claiming never depends on them):

- ``workers``: one row per job worker process (its id, host, PID, slipevo version,
  ``--concurrency``, workers kind ``local``/``ray``, the CPUs of the Ray cluster it sees, its
  lease, when it started, last heart-beat and stopped cleanly; the ids of the jobs it holds;
  how many jobs it finished and how many attempts failed);
- ``tokens``: one row per person's API token (its name, role, the SHA-256 of the token — never
  the token —, when it was created, last used and revoked, and its quotas: the most queued and
  running jobs, the largest work budget of one job; NULL: the service's limit).

New nullable columns: ``jobs.submitted_by`` and ``studies.submitted_by`` (the token name that
submitted it; NULL before this revision, or on a service without tokens), indexed with the
job's status for quotas and filters; ``generations.seconds`` (wall time of the generation as
the worker measured it) and ``generations.lanes`` (lanes it evaluated), NULL before this
revision. Columns are only added, so nothing cascades; the downgrade drops them again.
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0006_operations"
down_revision: str | None = "0005_studies"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

ROLES = ("read", "submit", "admin")


def upgrade() -> None:
    op.create_table(
        "workers",
        sa.Column("id", sa.String(length=200), nullable=False),
        sa.Column("host", sa.String(length=255), nullable=False),
        sa.Column("pid", sa.Integer(), nullable=False),
        sa.Column("version", sa.String(length=64), nullable=False),
        sa.Column("concurrency", sa.Integer(), nullable=False),
        sa.Column("workers", sa.String(length=16), nullable=False),
        sa.Column("ray_cpus", sa.Float(), nullable=True),
        sa.Column("lease_seconds", sa.Float(), nullable=False),
        sa.Column("started_at", sa.DateTime(timezone=True), nullable=False),
        sa.Column("heartbeat_at", sa.DateTime(timezone=True), nullable=False),
        sa.Column("stopped_at", sa.DateTime(timezone=True), nullable=True),
        sa.Column("jobs", sa.JSON(), nullable=False),
        sa.Column("jobs_finished", sa.Integer(), nullable=False),
        sa.Column("jobs_failed", sa.Integer(), nullable=False),
        sa.PrimaryKeyConstraint("id"),
    )
    op.create_index("ix_workers_heartbeat", "workers", ["heartbeat_at"], unique=False)
    op.create_table(
        "tokens",
        sa.Column("seq", sa.Integer(), autoincrement=True, nullable=False),
        sa.Column("name", sa.String(length=100), nullable=False),
        sa.Column(
            "role",
            sa.Enum(
                *ROLES, name="token_role", native_enum=False, create_constraint=True, length=16
            ),
            nullable=False,
        ),
        sa.Column("token_hash", sa.String(length=64), nullable=False),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.Column("last_used_at", sa.DateTime(timezone=True), nullable=True),
        sa.Column("revoked_at", sa.DateTime(timezone=True), nullable=True),
        sa.Column("max_active_jobs", sa.Integer(), nullable=True),
        sa.Column("max_job_lane_steps", sa.Float(), nullable=True),
        sa.PrimaryKeyConstraint("seq"),
        sa.UniqueConstraint("name"),
        sa.UniqueConstraint("token_hash"),
    )
    op.add_column("jobs", sa.Column("submitted_by", sa.String(length=100), nullable=True))
    op.create_index("ix_jobs_submitter", "jobs", ["submitted_by", "status"], unique=False)
    op.add_column("studies", sa.Column("submitted_by", sa.String(length=100), nullable=True))
    op.add_column("generations", sa.Column("seconds", sa.Float(), nullable=True))
    op.add_column("generations", sa.Column("lanes", sa.BigInteger(), nullable=True))


def downgrade() -> None:
    """Back to revision 0005_studies: the registry, the tokens and the new columns go."""
    added = (("generations", "lanes"), ("generations", "seconds"), ("studies", "submitted_by"))
    for table, column in added:
        op.execute(f"ALTER TABLE {table} DROP COLUMN {column}")
    op.drop_index("ix_jobs_submitter", table_name="jobs")
    op.execute("ALTER TABLE jobs DROP COLUMN submitted_by")
    op.drop_table("tokens")
    op.drop_index("ix_workers_heartbeat", table_name="workers")
    op.drop_table("workers")
