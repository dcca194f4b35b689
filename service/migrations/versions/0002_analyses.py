"""job kinds (evolution and the four analyses) and a result per job

Revision ID: 0002
Revises: 0001
Create Date: 2026-12-14 04:30:00

Columns are only added (SQLite's ALTER TABLE ADD COLUMN; no table is rebuilt, so no row of
``jobs`` or of the tables that reference it is copied or at risk). Analyses store an empty
``criterion`` (the column stays NOT NULL).
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0002"
down_revision: str | None = "0001"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

KINDS = ("evolution", "stability_map", "step_sweep", "ablation", "trajectory")


def upgrade() -> None:
    # SQLite cannot add a CHECK constraint to an existing table without rebuilding it (and a
    # rebuild would cascade-delete the rows that reference jobs): there, the application alone
    # checks the kinds.
    checked = op.get_bind().dialect.name != "sqlite"
    kind = sa.Enum(*KINDS, name="job_kind", native_enum=False, create_constraint=checked, length=16)
    op.add_column("jobs", sa.Column("kind", kind, nullable=False, server_default="evolution"))
    op.add_column("jobs", sa.Column("result", sa.JSON(), nullable=True))
    op.create_index("ix_jobs_kind", "jobs", ["kind", "seq"], unique=False)


def downgrade() -> None:
    op.drop_index("ix_jobs_kind", table_name="jobs")
    op.drop_column("jobs", "result")
    op.drop_column("jobs", "kind")
