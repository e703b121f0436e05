"""runs: the damage analysis's judgement (docs/diagnosis.md, "In the service")

Revision ID: 0005_run_analysis
Revises: 0004
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

from backend.core.types import JSONType

revision: str = "0005_run_analysis"
down_revision: str | None = "0004"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    with op.batch_alter_table("runs", schema=None) as batch_op:
        batch_op.add_column(sa.Column("analysis", JSONType, nullable=True))


def downgrade() -> None:
    with op.batch_alter_table("runs", schema=None) as batch_op:
        batch_op.drop_column("analysis")
