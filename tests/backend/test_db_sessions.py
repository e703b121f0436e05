"""Sessions and the pool (backend/core/db.py).

A GET request's session is read-only: on PostgreSQL it sends no BEGIN and no COMMIT, and on every database it
refuses to change anything but an API token's last use (kept to the minute: uses within it write nothing).

The pool pings a PostgreSQL connection only after it sat idle (docs/deploy.md "Outages"): a connection reused
within PING_IDLE_S costs no ping; one idle longer whose server process has gone is replaced at checkout,
unseen by the caller; one reused within the second whose server process has gone fails its first statement as
a disconnect, and the pool then connects afresh."""

from collections.abc import Iterator
from typing import Any

import psycopg
import pytest
from sqlalchemy import event, text
from sqlalchemy.engine import Engine
from sqlalchemy.exc import OperationalError
from support.services import create_pg_database, drop_pg_database, pg_available

from backend.auth import service as auth_service
from backend.auth.models import ApiToken, User
from backend.core import db
from backend.core.config import get_settings


@pytest.fixture
def engine(monkeypatch: pytest.MonkeyPatch) -> Iterator[Engine]:
    if not pg_available():
        pytest.fail("PostgreSQL not running: the tests need the real service (scripts/services.sh starts it)")
    url = create_pg_database()
    eng = db.make_engine(url)
    try:
        yield eng
    finally:
        eng.dispose()
        drop_pg_database(url)


def _statements(engine: Engine) -> list[str]:
    seen: list[str] = []
    event.listen(engine, "before_cursor_execute", lambda *a: seen.append(a[2]))
    return seen


def _backend_pid(engine: Engine) -> int:
    with engine.connect() as c:
        return int(c.execute(text("SELECT pg_backend_pid()")).scalar_one())


def _terminate(engine: Engine, pid: int) -> None:
    """End server process `pid` from another connection (not from the pool)."""
    dsn = engine.url.set(drivername="postgresql").render_as_string(hide_password=False)
    with psycopg.connect(dsn, autocommit=True) as other:
        assert other.execute("SELECT pg_terminate_backend(%s)", (pid,)).fetchone() == (True,)


def test_a_connection_reused_at_once_is_not_pinged_an_idle_one_is(
    engine: Engine, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(db, "PING_IDLE_S", 3600.0)
    pings: list[object] = []
    monkeypatch.setattr(engine.dialect, "do_ping", lambda conn: pings.append(conn) or True)
    first = _backend_pid(engine)
    assert _backend_pid(engine) == first  # the same pooled connection
    assert pings == []
    monkeypatch.setattr(db, "PING_IDLE_S", -1.0)  # every checkout counts as idle
    assert _backend_pid(engine) == first
    assert len(pings) == 1


def test_an_idle_connection_is_pinged_and_a_dead_one_replaced_unseen(
    engine: Engine, monkeypatch: pytest.MonkeyPatch
) -> None:
    first = _backend_pid(engine)
    _terminate(engine, first)
    monkeypatch.setattr(db, "PING_IDLE_S", -1.0)  # every checkout counts as idle
    seen = _statements(engine)
    second = _backend_pid(engine)  # no error: the ping found the connection dead and the pool replaced it
    assert second != first
    assert seen == ["SELECT pg_backend_pid()"]  # the ping runs on the raw connection, not as a statement


def test_a_dead_connection_reused_at_once_fails_once_then_the_pool_connects_afresh(
    engine: Engine, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(db, "PING_IDLE_S", 3600.0)
    first = _backend_pid(engine)
    _terminate(engine, first)
    with pytest.raises(OperationalError) as err:
        _backend_pid(engine)
    assert err.value.connection_invalidated
    assert _backend_pid(engine) != first


def test_a_get_request_reads_outside_a_transaction_and_may_change_only_a_tokens_last_use(
    client: Any, admin: dict[str, str], operator: dict[str, str], db_url: str
) -> None:
    engine = db.get_engine(get_settings().DATABASE_URL)
    autocommit: list[bool] = []

    def seen(conn: Any, *_: Any) -> None:
        autocommit.append(bool(getattr(conn.connection.dbapi_connection, "autocommit", False)))

    event.listen(engine, "before_cursor_execute", seen)
    try:
        assert client.get("/api/v1/campaigns", headers=admin).status_code == 200
        reads, autocommit[:] = list(autocommit), []
        r = client.post("/api/v1/auth/tokens", json={"name": "sessions"}, headers=operator)
        writes = list(autocommit)
    finally:
        event.remove(engine, "before_cursor_execute", seen)
    assert r.status_code == 201 and reads and writes
    # on PostgreSQL each of the GET's statements runs on its own; a POST's run in one transaction
    assert all(reads) == db_url.startswith("postgresql") and not any(writes)

    # an API token's use is recorded by a GET, to the minute: uses within it write nothing
    tok = r.json()
    bearer = {"Authorization": f"Bearer {tok['token']}"}
    assert client.get("/api/v1/auth/me", headers=bearer).status_code == 200
    listed = {t["id"]: t for t in client.get("/api/v1/auth/tokens", headers=operator).json()}
    first = listed[tok["id"]]["last_used_at"]
    assert first is not None
    sent: list[str] = []

    def statement(_conn: Any, _cursor: Any, sql: str, *_: Any) -> None:
        sent.append(sql)

    event.listen(engine, "before_cursor_execute", statement)
    try:
        assert client.get("/api/v1/auth/me", headers=bearer).status_code == 200
    finally:
        event.remove(engine, "before_cursor_execute", statement)
    assert sent and not [q for q in sent if q.lstrip().upper().startswith("UPDATE")]
    with db.new_session() as s:
        row = s.get(ApiToken, tok["id"])
        assert row is not None
        row.last_used_at = row.last_used_at - auth_service.LAST_USE_RESOLUTION  # a minute ago
        s.commit()
    assert client.get("/api/v1/auth/me", headers=bearer).status_code == 200
    listed = {t["id"]: t for t in client.get("/api/v1/auth/tokens", headers=operator).json()}
    assert listed[tok["id"]]["last_used_at"] > first

    # anything else is refused before it reaches the database
    with db.new_session(read_only=True) as s:
        user = s.get(User, 1)
        assert user is not None
        user.full_name = "changed by a GET"
        with pytest.raises(RuntimeError, match="users"):
            s.flush()
    with db.new_session(read_only=True) as s:
        s.add(ApiToken(user_id=1, name="x", prefix="uvs_x", token_hash="0" * 64))
        with pytest.raises(RuntimeError, match="read-only"):
            s.flush()
    with db.new_session() as s:
        user = s.get(User, 1)
        assert user is not None and user.full_name != "changed by a GET"
