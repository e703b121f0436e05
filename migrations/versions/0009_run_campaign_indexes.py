"""runs: indexes for a campaign's progress counts and pages that read no row (docs/deploy.md "Scale")

(campaign_id, status, outcome) answers the progress counts of GET /campaigns from the index alone and replaces
(campaign_id, status), its prefix; (campaign_id, id) gives a page of a campaign's runs in id order.

Revision ID: 0009
Revises: 0008
"""

from collections.abc import Sequence

from alembic import op

revision: str = "0009"
down_revision: str | None = "0008"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    with op.batch_alter_table("runs", schema=None) as batch_op:
        batch_op.drop_index("ix_runs_campaign_status")
        batch_op.create_index("ix_runs_campaign_status_outcome", ["campaign_id", "status", "outcome"], unique=False)
        batch_op.create_index("ix_runs_campaign_id", ["campaign_id", "id"], unique=False)


def downgrade() -> None:
    with op.batch_alter_table("runs", schema=None) as batch_op:
        batch_op.drop_index("ix_runs_campaign_id")
        batch_op.drop_index("ix_runs_campaign_status_outcome")
        batch_op.create_index("ix_runs_campaign_status", ["campaign_id", "status"], unique=False)
