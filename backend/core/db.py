"""Engine, sessions and the declarative base. SQLite gets WAL and a busy timeout.

One owner commits a transaction: the request (`api.deps.get_session`), the task or the sweep that opened
it with `session_scope`. Services and flows never commit; what must happen only once their changes are
visible to others (sending a run to the queue, revoking tasks) is registered with `after_commit`.
"""

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from datetime import UTC, datetime
from functools import lru_cache
from pathlib import Path
from typing import Any

from sqlalchemy import MetaData, create_engine, event
from sqlalchemy.engine import Engine, make_url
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
    return create_engine(url, pool_pre_ping=True, pool_size=10, max_overflow=20, connect_args=connect_args)


@lru_cache
def get_engine(url: str | None = None) -> Engine:
    """The process-wide engine for the configured database URL."""
    return make_engine(url or get_settings().DATABASE_URL)


@lru_cache
def _sessionmaker(url: str) -> sessionmaker[Session]:
    return sessionmaker(bind=get_engine(url), expire_on_commit=False)


def new_session() -> Session:
    """A new session on the configured database."""
    return _sessionmaker(get_settings().DATABASE_URL)()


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
