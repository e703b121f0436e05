"""The services the tests need (PostgreSQL, Redis), the settings pointing at them, logins, specs, waits."""

import os
import time
import uuid
from collections.abc import Callable
from typing import Any

import numpy as np
import psycopg
import pytest
import redis

from backend.campaigns.models import FinalCampaignStatus
from backend.core.db import reset_caches
from backend.live.hub import reset_hub

PG_ADMIN = os.environ.get("UAVSIM_TEST_PG", "postgresql://postgres@127.0.0.1:5432/postgres")
REDIS_URL = os.environ.get("UAVSIM_TEST_REDIS", "redis://127.0.0.1:6379")
ADMIN_PASSWORD = "admin-pass-123"
SMALL_SPEC: dict[str, Any] = {
    "name": "small",
    "mission": "short",
    "seed": 3,
    "phases": ["level"],
    "onset_offset_s": 5.0,
    "faults": [{"id": "servo.stuck"}],
    "execution": {"record_rate_hz": 25},
}
# What the worker tests fly: paced to real time so a run lasts long enough to be watched and killed.
LIVE_SPEC: dict[str, Any] = {
    "name": "live",
    "mission": {"name": "tiny", "max_duration_s": 8.0},
    "seed": 3,
    "faults": [{"id": "servo.stuck", "onset_time_s": 4.0}],
    "execution": {"record_rate_hz": 25, "pacing": "realtime"},
}


def redis_test_url() -> str:
    """A Redis database of this test process alone, emptied (xdist workers never share one)."""
    worker = os.environ.get("PYTEST_XDIST_WORKER", "gw0")
    db = 1 + int(worker[2:] or 0) % 12
    url = f"{REDIS_URL}/{db}"
    redis.Redis.from_url(url).flushdb()
    return url


def pg_available() -> bool:
    """True when the test PostgreSQL answers."""
    try:
        with psycopg.connect(PG_ADMIN, connect_timeout=2):
            return True
    except Exception:
        return False


def create_pg_database() -> str:
    """Create an empty PostgreSQL database; returns its URL."""
    name = f"uavsim_test_{uuid.uuid4().hex[:10]}"
    with psycopg.connect(PG_ADMIN, autocommit=True) as conn:
        conn.execute(f'CREATE DATABASE "{name}"')
    return PG_ADMIN.rsplit("/", 1)[0] + f"/{name}"


def drop_pg_database(url: str) -> None:
    """Drop a database created by `create_pg_database`."""
    name = url.rsplit("/", 1)[1]
    with psycopg.connect(PG_ADMIN, autocommit=True) as conn:
        conn.execute(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)')


def configure(monkeypatch: pytest.MonkeyPatch, db_url: str, **extra: str) -> None:
    """Point the settings at `db_url` and forget cached engines."""
    monkeypatch.setenv("UAVSIM_DATABASE_URL", db_url)
    monkeypatch.setenv("UAVSIM_ADMIN_PASSWORD", ADMIN_PASSWORD)
    monkeypatch.setenv("UAVSIM_SECRET_KEY", "test-secret-key-that-is-long-enough-0123")
    monkeypatch.setenv("UAVSIM_WORKER_TOKEN", "test-worker-token")
    monkeypatch.setenv("UAVSIM_REAPER_INTERVAL_S", "0")
    monkeypatch.setenv("UAVSIM_REDIS_URL", "")
    monkeypatch.setenv("UAVSIM_VISER_PORT", "0")
    for k, v in extra.items():
        monkeypatch.setenv(f"UAVSIM_{k}", v)
    reset_caches()
    reset_hub()


def forget_login_failures() -> None:
    """Clear the sign-in throttling counts (the test database lives for the whole session)."""
    from sqlalchemy import delete

    from backend.auth.models import LoginFailure
    from backend.core.db import session_scope

    with session_scope() as s:
        s.execute(delete(LoginFailure))


def login(client: Any, username: str, password: str) -> dict[str, str]:
    """Authorization header for a user."""
    r = client.post("/api/v1/auth/token", data={"username": username, "password": password})
    assert r.status_code == 200, r.text
    return {"Authorization": f"Bearer {r.json()['access_token']}"}


def fake_columns(n: int = 1500, rate_hz: float = 50.0) -> dict[str, np.ndarray]:
    """Realistic-looking recorded columns (t_s first)."""
    t = np.arange(n) / rate_hz
    rng = np.random.default_rng(0)
    return {
        "t_s": t,
        "alt_m": 250 + 10 * np.sin(t / 5) + rng.normal(0, 0.1, n),
        "airspeed_mps": 40 + rng.normal(0, 0.5, n),
        "roll_rad": 0.1 * np.sin(t) + rng.normal(0, 0.01, n),
        "gps_satellites": np.full(n, 15, dtype=np.int32).astype(np.float64),
        "phase_code": (t > n / rate_hz / 2).astype(np.float32),
    }


FINAL_CAMPAIGN = {s.value for s in FinalCampaignStatus}


def wait_campaign(
    get: Callable[[str], Any], cid: int, *, timeout: float = 180, logs: Callable[[], str] = lambda: ""
) -> dict[str, Any]:
    """Poll `GET /api/v1/campaigns/{cid}` (through `get`, an authorised client's get) until it has ended."""
    deadline = time.monotonic() + timeout
    c: dict[str, Any] = {}
    while time.monotonic() < deadline:
        c = get(f"/api/v1/campaigns/{cid}").json()
        if c["status"] in FINAL_CAMPAIGN:
            return c
        time.sleep(0.3)
    raise AssertionError(f"campaign {cid} did not finish: {c}\n{logs()}")
