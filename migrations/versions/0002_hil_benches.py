"""hil benches: worker link state, run extra, run tlogs

Revision ID: 0002
Revises: 0001
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op
from sqlalchemy.dialects import postgresql

revision: str = "0002"
down_revision: str | None = "0001"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    op.create_table(
        "run_tlogs",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("run_id", sa.Integer(), nullable=False),
        sa.Column("size", sa.Integer(), nullable=False),
        sa.Column("codec", sa.String(length=20), nullable=False),
        sa.Column("data", sa.LargeBinary(), nullable=False),
        sa.ForeignKeyConstraint(["run_id"], ["runs.id"], name=op.f("fk_run_tlogs_run_id_runs"), ondelete="CASCADE"),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_run_tlogs")),
        sa.UniqueConstraint("run_id", name=op.f("uq_run_tlogs_run_id")),
    )
    with op.batch_alter_table("runs", schema=None) as batch_op:
        batch_op.add_column(
            sa.Column(
                "extra", sa.JSON().with_variant(postgresql.JSONB(astext_type=sa.Text()), "postgresql"), nullable=True
            )
        )
    with op.batch_alter_table("workers", schema=None) as batch_op:
        batch_op.add_column(sa.Column("protocol", sa.String(length=30), nullable=True))
        batch_op.add_column(sa.Column("endpoint", sa.String(length=200), nullable=True))
        batch_op.add_column(sa.Column("link_state", sa.String(length=20), nullable=True))
        batch_op.add_column(sa.Column("mavlink_out", sa.String(length=300), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table("workers", schema=None) as batch_op:
        batch_op.drop_column("mavlink_out")
        batch_op.drop_column("link_state")
        batch_op.drop_column("endpoint")
        batch_op.drop_column("protocol")
    with op.batch_alter_table("runs", schema=None) as batch_op:
        batch_op.drop_column("extra")
    op.drop_table("run_tlogs")
