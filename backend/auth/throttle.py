"""Sign-in throttling per user name and per client address, kept in the database (any API process agrees).

After `limit` failures within the window, every further attempt must wait 2^(failures - limit + 1) s since the
last failure (capped): such an attempt is refused with 429 and Retry-After before any password is hashed, so a
flood costs neither CPU nor guesses. A success clears the user's count (an address's count only ages out:
signing in to one's own account must not reset the counter of an address that guesses others').
"""

import math
from datetime import datetime, timedelta

from sqlalchemy import delete, select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from backend.auth.models import LoginFailure
from backend.core.config import get_settings
from backend.core.db import utcnow


def user_key(username: str) -> str:
    """The throttle key of a user name (case-folded, bounded)."""
    return "user:" + username.strip().lower()[:200]


def address_key(address: str | None) -> str:
    """The throttle key of a client address."""
    return "addr:" + (address or "unknown")[:200]


def _delay_s(count: int, limit: int) -> float:
    if count < limit:
        return 0.0
    return float(min(get_settings().LOGIN_MAX_DELAY_S, 2.0 ** min(count - limit + 1, 30)))


def _limits() -> dict[str, int]:
    s = get_settings()
    return {"user": s.LOGIN_MAX_FAILURES_PER_USER, "addr": s.LOGIN_MAX_FAILURES_PER_ADDRESS}


def _fresh(row: LoginFailure, now: datetime) -> bool:
    return (now - row.first_at).total_seconds() <= get_settings().LOGIN_WINDOW_S


def retry_after(*, session: Session, keys: list[str]) -> int | None:
    """Seconds until one of `keys` may try again (None: it may try now)."""
    now = utcnow()
    limits = _limits()
    wait = 0.0
    for row in session.scalars(select(LoginFailure).where(LoginFailure.key.in_(keys))):
        if not _fresh(row, now):
            continue
        delay = _delay_s(row.count, limits[row.key.split(":", 1)[0]])
        wait = max(wait, delay - (now - row.last_at).total_seconds())
    return math.ceil(wait) if wait > 0 else None


def record_failure(*, session: Session, keys: list[str]) -> None:
    """Count one failed sign-in against every key (a stale count restarts)."""
    now = utcnow()
    for key in keys:
        stmt = select(LoginFailure).where(LoginFailure.key == key)
        if session.get_bind().dialect.name == "postgresql":
            stmt = stmt.with_for_update()
        row = session.scalar(stmt)
        if row is None:
            try:
                with session.begin_nested():
                    session.add(LoginFailure(key=key, count=1, first_at=now, last_at=now))
            except IntegrityError:  # another process inserted it meanwhile: count on its row
                row = session.scalar(stmt)
        if row is None:
            continue
        if not _fresh(row, now):
            row.count, row.first_at = 0, now
        row.count += 1
        row.last_at = now


def record_success(*, session: Session, username: str) -> None:
    """A successful sign-in clears the user's failures."""
    session.execute(delete(LoginFailure).where(LoginFailure.key == user_key(username)))


def forget_stale(*, session: Session) -> int:
    """Drop counts older than the window (called now and then; returns how many)."""
    cutoff = utcnow() - timedelta(seconds=get_settings().LOGIN_WINDOW_S)
    res = session.execute(delete(LoginFailure).where(LoginFailure.last_at < cutoff))
    return int(getattr(res, "rowcount", 0) or 0)
