"""runs: the campaign state of the document cache from the index alone (docs/deploy.md "Scale")

(campaign_id, status, outcome, queued_at, started_at, finished_at, attempt) answers the state query of
backend/campaigns/cache.py without reading a row (13.7 ms -> 2.2 ms at 10,000 runs on PostgreSQL) and replaces
(campaign_id, status, outcome), its prefix, which the progress counts keep reading from the index alone.

Revision ID: 0010
Revises: 0009
"""

from collections.abc import Sequence

from alembic import op

revision: str = "0010"
down_revision: str | None = "0009"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

STATE = ["campaign_id", "status", "outcome", "queued_at", "started_at", "finished_at", "attempt"]


def upgrade() -> None:
    with op.batch_alter_table("runs", schema=None) as batch_op:
        batch_op.drop_index("ix_runs_campaign_status_outcome")
        batch_op.create_index("ix_runs_campaign_state", STATE, unique=False)


def downgrade() -> None:
    with op.batch_alter_table("runs", schema=None) as batch_op:
        batch_op.drop_index("ix_runs_campaign_state")
        batch_op.create_index("ix_runs_campaign_status_outcome", ["campaign_id", "status", "outcome"], unique=False)
