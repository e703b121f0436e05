"""diagnosers: trained diagnosers as a resource (file, training campaigns, features, metrics, the default)

Revision ID: 0006
Revises: 0005_run_analysis
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op
from sqlalchemy.dialects import postgresql

revision: str = "0006"
down_revision: str | None = "0005_run_analysis"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

JSON = sa.JSON().with_variant(postgresql.JSONB(astext_type=sa.Text()), "postgresql")


def upgrade() -> None:
    op.create_table(
        "diagnosers",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("name", sa.String(length=200), nullable=False),
        sa.Column("status", sa.String(length=20), nullable=False),
        sa.Column("progress", sa.Float(), nullable=False),
        sa.Column("stage", sa.Text(), nullable=False),
        sa.Column("error", sa.Text(), nullable=True),
        sa.Column("data", sa.LargeBinary(), nullable=True),
        sa.Column("size_bytes", sa.Integer(), nullable=True),
        sa.Column("sha256", sa.String(length=64), nullable=True),
        sa.Column("version", sa.String(length=100), nullable=True),
        sa.Column("features", JSON, nullable=False),
        sa.Column("campaign_ids", JSON, nullable=False),
        sa.Column("metrics", JSON, nullable=False),
        sa.Column("is_default", sa.Boolean(), nullable=False),
        sa.Column("task_id", sa.String(length=100), nullable=True),
        sa.Column("eval_status", sa.String(length=20), nullable=True),
        sa.Column("eval_campaign_id", sa.Integer(), nullable=True),
        sa.Column("eval_progress", sa.Float(), nullable=False),
        sa.Column("eval_error", sa.Text(), nullable=True),
        sa.Column("eval_task_id", sa.String(length=100), nullable=True),
        sa.Column("created_by_id", sa.Integer(), nullable=True),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.Column("finished_at", sa.DateTime(timezone=True), nullable=True),
        sa.ForeignKeyConstraint(
            ["created_by_id"], ["users.id"], name=op.f("fk_diagnosers_created_by_id_users"), ondelete="SET NULL"
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_diagnosers")),
    )
    with op.batch_alter_table("diagnosers", schema=None) as batch_op:
        batch_op.create_index(batch_op.f("ix_diagnosers_created_at"), ["created_at"], unique=False)
        batch_op.create_index(batch_op.f("ix_diagnosers_is_default"), ["is_default"], unique=False)
        batch_op.create_index(batch_op.f("ix_diagnosers_name"), ["name"], unique=False)
        batch_op.create_index(batch_op.f("ix_diagnosers_sha256"), ["sha256"], unique=False)
        batch_op.create_index(batch_op.f("ix_diagnosers_status"), ["status"], unique=False)


def downgrade() -> None:
    with op.batch_alter_table("diagnosers", schema=None) as batch_op:
        batch_op.drop_index(batch_op.f("ix_diagnosers_status"))
        batch_op.drop_index(batch_op.f("ix_diagnosers_sha256"))
        batch_op.drop_index(batch_op.f("ix_diagnosers_name"))
        batch_op.drop_index(batch_op.f("ix_diagnosers_is_default"))
        batch_op.drop_index(batch_op.f("ix_diagnosers_created_at"))
    op.drop_table("diagnosers")
