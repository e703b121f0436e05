"""Models and migrations agree; upgrade and downgrade work, on SQLite and PostgreSQL."""

from datetime import UTC, datetime
from pathlib import Path

import pytest
from alembic.autogenerate import compare_metadata
from alembic.migration import MigrationContext
from sqlalchemy import inspect, text
from sqlalchemy.exc import IntegrityError
from support.services import create_pg_database, drop_pg_database, pg_available

from backend.core.db import make_engine
from backend.core.migrate import downgrade, upgrade
from backend.models import Base


@pytest.fixture(params=["sqlite", "postgresql"])
def empty_url(request: pytest.FixtureRequest, tmp_path: Path):  # type: ignore[no-untyped-def]
    if request.param == "sqlite":
        yield f"sqlite:///{tmp_path}/m.db"
        return
    if not pg_available():
        pytest.fail("PostgreSQL not running: the tests need the real service (scripts/services.sh starts it)")
    url = create_pg_database()
    yield url
    drop_pg_database(url)


def test_models_match_migrations_and_round_trip(empty_url: str) -> None:
    upgrade(empty_url)
    engine = make_engine(empty_url)
    with engine.connect() as conn:
        ctx = MigrationContext.configure(conn, opts={"compare_type": True})
        diff = compare_metadata(ctx, Base.metadata)
    assert diff == [], diff
    tables = set(inspect(engine).get_table_names())
    assert {"users", "api_tokens", "campaigns", "runs", "run_events", "run_series", "workers"} <= tables
    engine.dispose()
    downgrade(empty_url)
    engine = make_engine(empty_url)
    assert set(inspect(engine).get_table_names()) <= {"alembic_version"}
    engine.dispose()
    upgrade(empty_url)


def test_sqlite_uses_wal(tmp_path: Path) -> None:
    url = f"sqlite:///{tmp_path}/w.db"
    upgrade(url)
    engine = make_engine(url)
    with engine.connect() as conn:
        assert conn.exec_driver_sql("PRAGMA journal_mode").scalar() == "wal"
    engine.dispose()


def test_event_sequence_numbers_are_unique_per_run(empty_url: str) -> None:
    """Sequence numbers used to come from count() and could repeat: the migration renumbers a run's events
    in their order, and from then on the database refuses a repeated (run, seq)."""
    upgrade(empty_url, "0002")
    engine = make_engine(empty_url)
    now = datetime.now(UTC)
    with engine.begin() as conn:
        conn.execute(
            text(
                "INSERT INTO campaigns (id, name, description, spec, queue, status, n_runs, created_at)"
                " VALUES (1, 'c', '', '{}', 'sitl', 'running', 2, :now)"
            ),
            {"now": now},
        )
        for run_id in (1, 2):
            conn.execute(
                text(
                    "INSERT INTO runs (id, campaign_id, key, is_baseline, repetition, seed, spec, status, attempt,"
                    " n_samples) VALUES (:id, 1, :key, false, 0, 0, '{}', 'running', 1, 0)"
                ),
                {"id": run_id, "key": f"r{run_id}"},
            )
        events = [(1, 0, "retry"), (1, 0, "cancel"), (1, 1000, "phase"), (1, 1000, "end"), (2, 5, "phase")]
        for i, (run_id, seq, kind) in enumerate(events, start=1):
            conn.execute(
                text(
                    "INSERT INTO run_events (id, run_id, seq, t_s, kind, name, reason, data)"
                    " VALUES (:id, :run_id, :seq, 0.0, :kind, :kind, '', '{}')"
                ),
                {"id": i, "run_id": run_id, "seq": seq, "kind": kind},
            )
    engine.dispose()
    upgrade(empty_url)
    engine = make_engine(empty_url)
    with engine.connect() as conn:
        rows = conn.execute(text("SELECT run_id, seq, kind FROM run_events ORDER BY run_id, seq")).all()
        renumbered = [(1, 0, "retry"), (1, 1, "cancel"), (1, 2, "phase"), (1, 3, "end"), (2, 0, "phase")]
        assert [tuple(r) for r in rows] == renumbered
        counters = dict(conn.execute(text("SELECT id, event_seq FROM runs")).all())
        assert counters == {1: 4, 2: 1}
    with pytest.raises(IntegrityError), engine.begin() as conn:
        conn.execute(
            text(
                "INSERT INTO run_events (run_id, seq, t_s, kind, name, reason, data)"
                " VALUES (1, 2, 0.0, 'mode', 'x', '', '{}')"
            )
        )
    engine.dispose()
