"""Fixtures: a fresh database per session on SQLite AND PostgreSQL, an app client, users of each role, and a
running platform stack (API thread + Celery worker processes)."""

import uuid
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient
from support.services import (
    ADMIN_PASSWORD,
    configure,
    create_pg_database,
    drop_pg_database,
    forget_login_failures,
    login,
    pg_available,
)
from support.stack import Stack

from backend.core.db import get_engine, reset_caches
from backend.core.migrate import upgrade
from backend.main import create_app
from backend.taskqueue import dispatch


@pytest.fixture(scope="session", params=["sqlite", "postgresql"])
def db_url(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    """A migrated database of each kind, fresh for the session."""
    if request.param == "sqlite":
        url = f"sqlite:///{tmp_path_factory.mktemp('db')}/uavsim.db"
        upgrade(url)
        yield url
        return
    if not pg_available():
        pytest.fail("PostgreSQL not running: the tests need the real service (scripts/services.sh starts it)")
    url = create_pg_database()
    try:
        upgrade(url)
        yield url
    finally:
        get_engine.cache_clear()
        drop_pg_database(url)


class Dispatched:
    """Records the run tasks the API sends (no broker in API tests)."""

    def __init__(self) -> None:
        self.sent: list[Any] = []
        self.revoked: list[str] = []


@pytest.fixture
def dispatched() -> Iterator[Dispatched]:
    """Capture dispatch/revoke."""
    d = Dispatched()
    dispatch.set_dispatcher(d.sent.append, d.revoked.extend)
    yield d
    dispatch.set_dispatcher(None)


@pytest.fixture
def client(db_url: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, dispatched: Dispatched) -> Iterator[Any]:
    """A TestClient on a fresh app bound to `db_url` (its data folder, e.g. the embedded broker's file, in tmp)."""
    configure(monkeypatch, db_url, DATA_DIR=str(tmp_path))
    with TestClient(create_app()) as c:
        forget_login_failures()  # the database lives for the session; sign-in throttling per test
        yield c
    reset_caches()


@pytest.fixture
def stack(db_url: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[Stack]:
    """The platform running on `db_url`: start workers with `stack.start_worker(name)`."""
    s = Stack(db_url, tmp_path, monkeypatch)
    try:
        yield s
    finally:
        s.close()
        reset_caches()


@pytest.fixture
def admin(client: Any) -> dict[str, str]:
    """Admin auth header."""
    return login(client, "admin", ADMIN_PASSWORD)


def _user(client: Any, admin: dict[str, str], role: str) -> dict[str, str]:
    name = f"{role}-{uuid.uuid4().hex[:6]}"
    r = client.post("/api/v1/users", json={"username": name, "password": "password-123", "role": role}, headers=admin)
    assert r.status_code == 201, r.text
    return login(client, name, "password-123")


@pytest.fixture
def operator(client: Any, admin: dict[str, str]) -> dict[str, str]:
    """Operator auth header."""
    return _user(client, admin, "operator")


@pytest.fixture
def viewer(client: Any, admin: dict[str, str]) -> dict[str, str]:
    """Viewer auth header."""
    return _user(client, admin, "viewer")
