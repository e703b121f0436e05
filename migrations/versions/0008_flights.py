"""flights: imported real flight logs and their series (the run_series layout, keyed by flight)

Revision ID: 0008
Revises: 0007
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op
from sqlalchemy.dialects import postgresql

revision: str = "0008"
down_revision: str | None = "0007"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

JSON = sa.JSON().with_variant(postgresql.JSONB(astext_type=sa.Text()), "postgresql")


def upgrade() -> None:
    op.create_table(
        "flights",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("name", sa.String(length=200), nullable=False),
        sa.Column("source_format", sa.String(length=20), nullable=False),
        sa.Column("sha256", sa.String(length=64), nullable=False),
        sa.Column("size_bytes", sa.Integer(), nullable=False),
        sa.Column("duration_s", sa.Float(), nullable=False),
        sa.Column("start_time_utc", sa.DateTime(timezone=True), nullable=True),
        sa.Column("n_samples", sa.Integer(), nullable=False),
        sa.Column("rate_hz", sa.Float(), nullable=False),
        sa.Column("channels", JSON, nullable=False),
        sa.Column("meta", JSON, nullable=False),
        sa.Column("events", JSON, nullable=False),
        sa.Column("created_by_id", sa.Integer(), nullable=True),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.ForeignKeyConstraint(
            ["created_by_id"], ["users.id"], name=op.f("fk_flights_created_by_id_users"), ondelete="SET NULL"
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_flights")),
    )
    with op.batch_alter_table("flights", schema=None) as batch_op:
        batch_op.create_index(batch_op.f("ix_flights_created_at"), ["created_at"], unique=False)
        batch_op.create_index(batch_op.f("ix_flights_name"), ["name"], unique=False)
        batch_op.create_index(batch_op.f("ix_flights_sha256"), ["sha256"], unique=False)
        batch_op.create_index(batch_op.f("ix_flights_source_format"), ["source_format"], unique=False)
    op.create_table(
        "flight_series",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("flight_id", sa.Integer(), nullable=False),
        sa.Column("channel", sa.String(length=100), nullable=False),
        sa.Column("dtype", sa.String(length=8), nullable=False),
        sa.Column("codec", sa.String(length=20), nullable=False),
        sa.Column("n", sa.Integer(), nullable=False),
        sa.Column("vmin", sa.Float(), nullable=True),
        sa.Column("vmax", sa.Float(), nullable=True),
        sa.Column("data", sa.LargeBinary(), nullable=False),
        sa.ForeignKeyConstraint(
            ["flight_id"], ["flights.id"], name=op.f("fk_flight_series_flight_id_flights"), ondelete="CASCADE"
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_flight_series")),
        sa.UniqueConstraint("flight_id", "channel", name="uq_flight_series_flight_channel"),
    )
    with op.batch_alter_table("flight_series", schema=None) as batch_op:
        batch_op.create_index(batch_op.f("ix_flight_series_flight_id"), ["flight_id"], unique=False)


def downgrade() -> None:
    with op.batch_alter_table("flight_series", schema=None) as batch_op:
        batch_op.drop_index(batch_op.f("ix_flight_series_flight_id"))
    op.drop_table("flight_series")
    with op.batch_alter_table("flights", schema=None) as batch_op:
        batch_op.drop_index(batch_op.f("ix_flights_source_format"))
        batch_op.drop_index(batch_op.f("ix_flights_sha256"))
        batch_op.drop_index(batch_op.f("ix_flights_name"))
        batch_op.drop_index(batch_op.f("ix_flights_created_at"))
    op.drop_table("flights")
