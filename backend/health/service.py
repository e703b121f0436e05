"""Checking a dependency: how long it took, why it failed. Database work only."""

import time
from collections.abc import Callable

from sqlalchemy import text

from backend.core.db import new_session
from backend.health.schemas import DependencyCheck


def check(*, probe: Callable[[], object]) -> DependencyCheck:
    """Run `probe`; its time and, when it raised, the error in one line."""
    t0 = time.perf_counter()
    try:
        probe()
    except Exception as exc:
        reason = " ".join(str(exc).split())[:300]
        return DependencyCheck(ok=False, latency_s=time.perf_counter() - t0, error=f"{type(exc).__name__}: {reason}")
    return DependencyCheck(ok=True, latency_s=time.perf_counter() - t0, error=None)


def ping_database() -> None:
    """One round trip to the database (raises when it cannot be reached)."""
    with new_session() as s:
        s.execute(text("SELECT 1"))
