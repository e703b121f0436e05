"""A worker that starts before its database is migrated (docs/deploy.md: `uavsim worker` beside a starting
`uavsim serve`) registers as soon as it can, with its heartbeat, instead of running on unregistered and being
reaped as lost."""

from pathlib import Path

import pytest
from support.services import configure

from backend.core.db import session_scope
from backend.core.migrate import upgrade
from backend.taskqueue.celery_app import _register_row
from backend.workers import service as worker_service

ROW = {"name": "early@h", "kind": "sitl", "bench": None, "hostname": "h", "pid": 1, "concurrency": 2, "link": None}


def test_registration_waits_for_the_migrated_database(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    url = f"sqlite:///{tmp_path}/early.db"
    configure(monkeypatch, url, DATA_DIR=str(tmp_path))
    assert _register_row(ROW) is False  # no tables yet: refused, logged, retried by the heartbeat loop
    upgrade(url)
    with session_scope() as s:
        assert worker_service.heartbeat(session=s, name="early@h") is False  # no row: the loop registers again
    assert _register_row(ROW) is True
    with session_scope() as s:
        assert worker_service.heartbeat(session=s, name="early@h") is True
        (w,) = [w for w in worker_service.list_workers(session=s) if w.name == "early@h"]
        assert (w.status, w.concurrency) == ("idle", 2)
