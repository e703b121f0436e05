"""run events: sequence numbers unique per run, taken from a per-run counter

Revision ID: 0004
Revises: 0003
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0004"
down_revision: str | None = "0003"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    conn = op.get_bind()
    # sequence numbers used to come from count(): renumber each run's events 0..n-1 in their order
    rows = conn.execute(sa.text("SELECT id, run_id FROM run_events ORDER BY run_id, seq, id")).all()
    renumbered: list[dict[str, int]] = []
    last_run, n = None, 0
    for event_id, run_id in rows:
        n = n + 1 if run_id == last_run else 0
        last_run = run_id
        renumbered.append({"id": event_id, "seq": n})
    if renumbered:
        conn.execute(sa.text("UPDATE run_events SET seq = :seq WHERE id = :id"), renumbered)
    with op.batch_alter_table("runs", schema=None) as batch_op:
        batch_op.add_column(sa.Column("event_seq", sa.Integer(), server_default="0", nullable=False))
    conn.execute(
        sa.text("UPDATE runs SET event_seq = (SELECT COUNT(*) FROM run_events AS e WHERE e.run_id = runs.id)")
    )
    with op.batch_alter_table("run_events", schema=None) as batch_op:
        batch_op.create_index("uq_run_events_run_id_seq", ["run_id", "seq"], unique=True)


def downgrade() -> None:
    with op.batch_alter_table("run_events", schema=None) as batch_op:
        batch_op.drop_index("uq_run_events_run_id_seq")
    with op.batch_alter_table("runs", schema=None) as batch_op:
        batch_op.drop_column("event_seq")
