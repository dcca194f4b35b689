"""a generic queue: each job kind's data in a table of its own

Revision ID: 0004_generic_queue
Revises: 0002
Create Date: 2026-12-15 07:30:00

``jobs`` keeps what the queue needs; an evolution's mode, criterion, generations, best so far
and result move to ``evolutions``, an analysis's mode and result to ``analyses`` (one row per
job, keyed by its id), and ``settings`` becomes ``payload``. Every row is copied before a
column is dropped, in the migration's one transaction.

No table is rebuilt: on SQLite a rebuild of ``jobs`` (copy and rename) would cascade-delete the
rows of every table that references it, and ``PRAGMA foreign_keys`` cannot be switched off in a
transaction. The columns are dropped with ``ALTER TABLE … DROP COLUMN`` (SQLite 3.35 and later:
none of them is indexed once ``ix_jobs_mode`` is gone, or in a constraint) and ``settings`` is
renamed with ``RENAME COLUMN`` (3.25), on both backends. PostgreSQL loses the CHECK on
``jobs.kind`` too (SQLite never had it): a job's kind is the key of its handler, checked by the
store, so that a new kind needs no migration of the queue.
"""

from collections.abc import Sequence
from typing import Any

import sqlalchemy as sa
from alembic import op

revision: str = "0004_generic_queue"
down_revision: str | None = "0003_terrains"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

KINDS = ("evolution", "stability_map", "step_sweep", "ablation", "trajectory")
EVOLUTION = ("mode", "criterion", "generations_total", "generations_done", "best_genome",
             "best_success_rate", "best_mean_recovery", "best_generation", "result")  # fmt: skip
ANALYSIS = ("mode", "result")


def _job_id() -> sa.Column[str]:
    return sa.Column(
        "job_id",
        sa.String(length=32),
        sa.ForeignKey("jobs.id", ondelete="CASCADE"),
        primary_key=True,
        nullable=False,
    )


def upgrade() -> None:
    op.create_table(
        "evolutions",
        _job_id(),
        sa.Column("mode", sa.String(length=16), nullable=False),
        sa.Column("criterion", sa.String(length=16), nullable=False),
        sa.Column("generations_total", sa.Integer(), nullable=False),
        sa.Column("generations_done", sa.Integer(), nullable=False),
        sa.Column("best_genome", sa.JSON(), nullable=True),
        sa.Column("best_success_rate", sa.Float(), nullable=True),
        sa.Column("best_mean_recovery", sa.Float(), nullable=True),
        sa.Column("best_generation", sa.Integer(), nullable=True),
        sa.Column("result", sa.JSON(), nullable=True),
    )
    op.create_index("ix_evolutions_mode", "evolutions", ["mode"], unique=False)
    op.create_table(
        "analyses",
        _job_id(),
        sa.Column("mode", sa.String(length=16), nullable=False),
        sa.Column("result", sa.JSON(), nullable=True),
    )
    columns = ", ".join(EVOLUTION)
    op.execute(
        f"INSERT INTO evolutions (job_id, {columns}) "
        f"SELECT id, {columns} FROM jobs WHERE kind = 'evolution'"
    )
    columns = ", ".join(ANALYSIS)
    op.execute(
        f"INSERT INTO analyses (job_id, {columns}) "
        f"SELECT id, {columns} FROM jobs WHERE kind <> 'evolution'"
    )
    op.drop_index("ix_jobs_mode", table_name="jobs")
    for column in EVOLUTION:
        op.execute(f"ALTER TABLE jobs DROP COLUMN {column}")
    op.execute("ALTER TABLE jobs RENAME COLUMN settings TO payload")
    if op.get_bind().dialect.name == "postgresql":
        op.execute("ALTER TABLE jobs DROP CONSTRAINT IF EXISTS job_kind")


def downgrade() -> None:
    """Back to revision 0002: the columns come back to ``jobs`` with the rows' values (an
    analysis: no criterion, one step, done once it has a result). On SQLite the NOT NULL
    columns keep the server default they are added with."""
    postgresql = op.get_bind().dialect.name == "postgresql"
    op.execute("ALTER TABLE jobs RENAME COLUMN payload TO settings")
    required = {"mode": "''", "criterion": "''", "generations_total": "0", "generations_done": "0"}
    types: dict[str, sa.types.TypeEngine[Any]] = {
        "mode": sa.String(16),
        "criterion": sa.String(16),
        "best_genome": sa.JSON(),
        "best_success_rate": sa.Float(),
        "best_mean_recovery": sa.Float(),
        "result": sa.JSON(),
    }
    for column in EVOLUTION:
        default = required.get(column)
        server_default = None if default is None else sa.text(default)
        kind: sa.types.TypeEngine[Any] = types.get(column, sa.Integer())
        op.add_column(
            "jobs",
            sa.Column(column, kind, nullable=default is None, server_default=server_default),
        )
    values = ", ".join(
        f"{c} = (SELECT {c} FROM evolutions WHERE evolutions.job_id = jobs.id)" for c in EVOLUTION
    )
    op.execute(f"UPDATE jobs SET {values} WHERE kind = 'evolution'")
    op.execute(
        "UPDATE jobs SET "
        "mode = (SELECT mode FROM analyses WHERE analyses.job_id = jobs.id), "
        "result = (SELECT result FROM analyses WHERE analyses.job_id = jobs.id), "
        "criterion = '', generations_total = 1, generations_done = (SELECT CASE WHEN "
        "analyses.result IS NULL THEN 0 ELSE 1 END FROM analyses WHERE analyses.job_id = jobs.id) "
        "WHERE kind <> 'evolution'"
    )
    if postgresql:
        for column in required:
            op.alter_column("jobs", column, server_default=None)
        kinds = ", ".join(f"'{kind}'" for kind in KINDS)
        op.execute(f"ALTER TABLE jobs ADD CONSTRAINT job_kind CHECK (kind IN ({kinds}))")
    op.create_index("ix_jobs_mode", "jobs", ["mode"], unique=False)
    op.drop_table("analyses")
    op.drop_index("ix_evolutions_mode", table_name="evolutions")
    op.drop_table("evolutions")
