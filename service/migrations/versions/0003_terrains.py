"""per-terrain figures of each generation's best and of each genome

Revision ID: 0003_terrains
Revises: 0002
Create Date: 2026-12-15 07:20:00

Two nullable JSON columns are only added (SQLite's ALTER TABLE ADD COLUMN; no table is
rebuilt). ``terrains`` holds ``[{"step_height", "success_rate", "mean_recovery"}, …]``, one entry
per terrain of the job's scenario; rows written before this revision hold NULL and read as the
one terrain of their job's scenario, whose figures are the row's own (every job before terrain
sets had one terrain).
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0003_terrains"
down_revision: str | None = "0002"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    op.add_column("generations", sa.Column("terrains", sa.JSON(), nullable=True))
    op.add_column("genomes", sa.Column("terrains", sa.JSON(), nullable=True))


def downgrade() -> None:
    op.drop_column("genomes", "terrains")
    op.drop_column("generations", "terrains")
