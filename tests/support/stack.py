"""A running platform for the service tests: the API server in a thread of the test process, real Celery
worker processes beside it, one database and broker (SQLite embedded, or PostgreSQL + Redis)."""

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import httpx
import pytest
import uvicorn

from backend.main import create_app
from support.net import free_port
from support.services import ADMIN_PASSWORD, configure, redis_test_url, wait_campaign

ROOT = Path(__file__).resolve().parents[2]


class Stack:
    """API server thread + worker subprocesses sharing one database and broker."""

    def __init__(
        self,
        db_url: str,
        tmp: Path,
        monkeypatch: pytest.MonkeyPatch,
        *,
        redis_url: str | None = None,
        settings: dict[str, str] | None = None,
    ) -> None:
        """`redis_url`: the broker and live streams (default: the test Redis on PostgreSQL, none on SQLite);
        `settings`: more `UAVSIM_*` settings (without the prefix) for the API and the workers."""
        self.port = free_port()
        self.base = f"http://127.0.0.1:{self.port}"
        extra = {
            "API_URL": self.base,
            "DATA_DIR": str(tmp),
            "REAPER_INTERVAL_S": "1",
            "HEARTBEAT_INTERVAL_S": "0.5",
            "WORKER_STALE_AFTER_S": "4",
            "RUN_TIME_LIMIT_S": "300",
        }
        if redis_url is not None:
            extra["REDIS_URL"] = redis_url
        elif db_url.startswith("postgresql"):
            extra["REDIS_URL"] = redis_test_url()
        extra.update(settings or {})
        configure(monkeypatch, db_url, **extra)
        self.env = dict(os.environ)
        config = uvicorn.Config(create_app(), host="127.0.0.1", port=self.port, log_level="warning")
        self.server = uvicorn.Server(config)
        self.thread = threading.Thread(target=self.server.run, daemon=True)
        self.thread.start()
        for _ in range(100):
            if self.server.started:
                break
            time.sleep(0.05)
        self.http = httpx.Client(base_url=self.base, timeout=30)
        r = self.http.post("/api/v1/auth/token", data={"username": "admin", "password": ADMIN_PASSWORD})
        self.token = r.json()["access_token"]
        self.http.headers["Authorization"] = f"Bearer {self.token}"
        self.workers: list[subprocess.Popen[bytes]] = []

    def start_worker(self, name: str, concurrency: int = 1) -> subprocess.Popen[bytes]:
        """A `sitl` Celery worker process (its own process group, so it can be killed whole)."""
        argv = [sys.executable, "-m", "celery", "-A", "backend.taskqueue.celery_app:celery_app", "worker"]
        argv += ["-Q", "sitl", "--concurrency", str(concurrency), "--pool", "prefork", "-n", f"{name}@%h"]
        argv += ["--loglevel", "WARNING", "--without-gossip", "--without-mingle"]
        p = subprocess.Popen(argv, env=self.env, cwd=str(ROOT), start_new_session=True)
        self.workers.append(p)
        return p

    def wait_campaign(self, cid: int, timeout: float = 180) -> dict[str, Any]:
        """The campaign once it has ended."""
        return wait_campaign(self.http.get, cid, timeout=timeout)

    def wait_run_status(self, cid: int, status: str, timeout: float = 60) -> dict[str, Any]:
        """The first run of the campaign seen in `status`."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            runs = self.http.get("/api/v1/runs", params={"campaign_id": cid}).json()["items"]
            for r in runs:
                if r["status"] == status:
                    return r  # type: ignore[no-any-return]
            time.sleep(0.1)
        raise AssertionError(f"no run of campaign {cid} reached {status}")

    def close(self) -> None:
        """Stop the workers (SIGTERM, then SIGKILL) and the server."""
        for p in self.workers:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGTERM)
        for p in self.workers:
            try:
                p.wait(timeout=15)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
        self.server.should_exit = True
        self.thread.join(timeout=10)
