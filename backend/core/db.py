"""Engine, sessions and the declarative base. SQLite gets WAL and a busy timeout.

One owner commits a transaction: the request (`api.deps.get_session`), the task or the sweep that opened
it with `session_scope`. Services and flows never commit; what must happen only once their changes are
visible to others (sending a run to the queue, revoking tasks) is registered with `after_commit`.
"""

import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from datetime import UTC, datetime
from functools import lru_cache
from pathlib import Path
from typing import Any

from sqlalchemy import MetaData, create_engine, event
from sqlalchemy.engine import Engine, make_url
from sqlalchemy.exc import DisconnectionError
from sqlalchemy.orm import DeclarativeBase, Session, sessionmaker

from backend.core.config import get_settings

NAMING = {
    "ix": "ix_%(column_0_label)s",
    "uq": "uq_%(table_name)s_%(column_0_name)s",
    "ck": "ck_%(table_name)s_%(constraint_name)s",
    "fk": "fk_%(table_name)s_%(column_0_name)s_%(referred_table_name)s",
    "pk": "pk_%(table_name)s",
}


class Base(DeclarativeBase):
    """Declarative base of every table."""

    metadata = MetaData(naming_convention=NAMING)


_AFTER_COMMIT = "uavsim.after_commit"


def after_commit(session: Session, fn: Callable[[], None]) -> None:
    """Call `fn` once the session's current transaction has committed (never, if it rolls back)."""
    session.info.setdefault(_AFTER_COMMIT, []).append(fn)


@event.listens_for(Session, "after_commit")
def _run_after_commit(session: Session) -> None:
    pending: list[Callable[[], None]] = session.info.pop(_AFTER_COMMIT, [])
    failure: Exception | None = None
    for fn in pending:  # every callback runs; the first failure is raised once all have had their turn
        try:
            fn()
        except Exception as exc:
            failure = failure or exc
    if failure is not None:
        raise failure


@event.listens_for(Session, "after_rollback")
def _drop_after_commit(session: Session) -> None:
    session.info.pop(_AFTER_COMMIT, None)


def utcnow() -> datetime:
    """Now, timezone-aware UTC."""
    return datetime.now(UTC)


def _sqlite_pragmas(dbapi_conn: Any, _record: Any) -> None:
    cur = dbapi_conn.cursor()
    cur.execute("PRAGMA journal_mode=WAL")
    cur.execute("PRAGMA synchronous=NORMAL")
    cur.execute("PRAGMA busy_timeout=30000")
    cur.execute("PRAGMA foreign_keys=ON")
    cur.close()


# A pooled connection idle longer than this is pinged before use (docs/deploy.md "Outages"). A ping on every
# checkout (SQLAlchemy's pool_pre_ping) was one of each request's six to eight round trips; one reused within the
# second is not pinged, and should the database have gone away meanwhile its first statement fails as a
# disconnect, which invalidates the whole pool (that request answers 503, the next connects afresh).
PING_IDLE_S = 1.0
_LAST_USED = "uavsim.last_used"


def _ping_when_idle(engine: Engine) -> None:
    """Ping a connection at checkout only when it sat in the pool longer than PING_IDLE_S."""

    @event.listens_for(engine, "connect")
    def _fresh(_dbapi_conn: Any, record: Any) -> None:
        record.info[_LAST_USED] = time.monotonic()

    @event.listens_for(engine, "checkin")
    def _back(_dbapi_conn: Any, record: Any) -> None:
        if record is not None:
            record.info[_LAST_USED] = time.monotonic()

    @event.listens_for(engine, "checkout")
    def _check(dbapi_conn: Any, record: Any, _proxy: Any) -> None:
        if time.monotonic() - record.info.get(_LAST_USED, float("-inf")) <= PING_IDLE_S:
            return
        try:
            engine.dialect.do_ping(dbapi_conn)
        except engine.dialect.loaded_dbapi.Error as exc:
            if engine.dialect.is_disconnect(exc, dbapi_conn, None):
                raise DisconnectionError(str(exc)) from exc  # the pool replaces the connection and tries again
            raise


def make_engine(url: str) -> Engine:
    """An engine for `url`; SQLite files get their folder created and WAL mode."""
    u = make_url(url)
    if u.get_backend_name() == "sqlite":
        if u.database and u.database != ":memory:":
            Path(u.database).parent.mkdir(parents=True, exist_ok=True)
        engine = create_engine(url, connect_args={"check_same_thread": False, "timeout": 30})
        event.listen(engine, "connect", _sqlite_pragmas)
        return engine
    if u.drivername == "postgresql":
        url = u.set(drivername="postgresql+psycopg").render_as_string(hide_password=False)
    # a database that is down answers within seconds, so a request or a sweep fails fast instead of hanging
    connect_args = {"connect_timeout": 5} if u.get_backend_name() == "postgresql" else {}
    engine = create_engine(url, pool_size=10, max_overflow=20, connect_args=connect_args)
    _ping_when_idle(engine)
    return engine


@lru_cache
def get_engine(url: str | None = None) -> Engine:
    """The process-wide engine for the configured database URL."""
    return make_engine(url or get_settings().DATABASE_URL)


# A read-only session (a GET request's, the series reader's) runs each statement on its own on PostgreSQL: no
# BEGIN and no COMMIT around the three to five statements of a usual GET. Its statements see what they saw inside a
# transaction, as PostgreSQL's default isolation (READ COMMITTED) takes a fresh snapshot per statement anyway.
# It may change nothing but an API token's last use (one UPDATE, atomic on its own): anything else is refused
# at flush, so a route that writes must not be a GET.
READ_ONLY = "uavsim.read_only"
_WRITABLE_IN_READ_ONLY = frozenset({"api_tokens"})


@event.listens_for(Session, "before_flush")
def _refuse_writes_when_read_only(session: Session, _context: Any, _instances: Any) -> None:
    if not session.info.get(READ_ONLY):
        return
    changed = [*session.new, *session.deleted, *session.dirty]
    tables = {getattr(obj, "__tablename__", type(obj).__name__) for obj in changed}
    if session.new or session.deleted or not tables <= _WRITABLE_IN_READ_ONLY:
        raise RuntimeError(f"a read-only session (a GET request) may not change {sorted(tables)}")


@lru_cache
def _sessionmaker(url: str, read_only: bool = False) -> sessionmaker[Session]:
    engine = get_engine(url)
    if not read_only:
        return sessionmaker(bind=engine, expire_on_commit=False)
    if engine.dialect.name == "postgresql":
        engine = engine.execution_options(isolation_level="AUTOCOMMIT")  # the same pool
    return sessionmaker(bind=engine, expire_on_commit=False, info={READ_ONLY: True})


def ends_locally(session: Session) -> bool:
    """Whether committing, rolling back or closing `session` sends nothing to the database: a read-only session
    outside a transaction (PostgreSQL) with nothing to write. A request's session is then ended on the event
    loop, without the hop to a thread that costs more than the ending itself."""
    outside = bool(session.info.get(READ_ONLY)) and session.get_bind().dialect.name == "postgresql"
    return outside and not (session.new or session.dirty or session.deleted)


def new_session(*, read_only: bool = False) -> Session:
    """A new session on the configured database (`read_only`: see READ_ONLY)."""
    return _sessionmaker(get_settings().DATABASE_URL, read_only)()


@contextmanager
def session_scope() -> Iterator[Session]:
    """A session committed on success, rolled back on error."""
    session = new_session()
    try:
        yield session
        session.commit()
    except BaseException:
        session.rollback()
        raise
    finally:
        session.close()


def reset_caches() -> None:
    """Forget cached settings, engines and sessionmakers (tests switch databases)."""
    get_settings.cache_clear()
    get_engine.cache_clear()
    _sessionmaker.cache_clear()
