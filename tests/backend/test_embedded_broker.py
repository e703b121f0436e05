"""The embedded SQLite broker (docs/deploy.md "Embedded"): its queue row exists before the pool starts, and
its workers poll it at the platform's interval, not kombu's 1 s."""

import sqlite3
from pathlib import Path

import pytest
from kombu.transport import sqlalchemy as kombu_sqla
from support.services import configure

from backend.cli import _declare_embedded_queue
from backend.taskqueue.celery_app import make_celery


def test_the_queue_is_declared_once_whoever_comes_second(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    configure(monkeypatch, f"sqlite:///{tmp_path}/uavsim.db", DATA_DIR=str(tmp_path))
    _declare_embedded_queue("sitl")
    _declare_embedded_queue("sitl")  # the API's first dispatch, or the pool, declaring it again
    rows = sqlite3.connect(tmp_path / "broker.sqlite").execute("select name from kombu_queue").fetchall()
    assert rows == [("sitl",)]


def test_workers_poll_the_embedded_broker_at_the_setting(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    configure(monkeypatch, f"sqlite:///{tmp_path}/uavsim.db", DATA_DIR=str(tmp_path), BROKER_POLL_INTERVAL_S="0.2")
    app = make_celery()
    assert app.conf.broker_url.startswith("sqla+sqlite")
    with app.connection_for_read() as conn:
        assert conn.transport.polling_interval == 0.2
    monkeypatch.setenv("UAVSIM_BROKER_POLL_INTERVAL_S", "0")
    from backend.core.config import Settings

    with pytest.raises(ValueError, match="BROKER_POLL_INTERVAL_S"):
        Settings()
    assert kombu_sqla.Transport.polling_interval == 0.2
