"""A real `uavsim serve` subprocess (and, on PostgreSQL + Redis, a separate `uavsim worker`) for the tests
and benchmarks that need the service as its users run it."""

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
import uuid
from pathlib import Path
from typing import Any

import httpx

from support.net import free_port
from support.services import ADMIN_PASSWORD, create_pg_database, drop_pg_database, redis_test_url, wait_campaign

UAVSIM = str(Path(sys.executable).with_name("uavsim"))


def _stop(p: subprocess.Popen[bytes], timeout: float = 30) -> None:
    """SIGTERM the process, then SIGKILL whatever is left of its process group."""
    if p.poll() is None:
        p.send_signal(signal.SIGTERM)
        with contextlib.suppress(subprocess.TimeoutExpired):
            p.wait(timeout=timeout)
    with contextlib.suppress(ProcessLookupError):
        os.killpg(p.pid, signal.SIGKILL)
    p.wait(timeout=10)


class Service:
    """A real `uavsim serve` subprocess (and, on PostgreSQL, a separate `uavsim worker` subprocess)."""

    def __init__(
        self, kind: str, tmp: Path, *, serve_args: tuple[str, ...] = (), env: dict[str, str] | None = None
    ) -> None:
        self.kind = kind
        self.tmp = tmp
        self.port = free_port()
        self.base = f"http://127.0.0.1:{self.port}"
        self.pg_url: str | None = None
        extra = env
        env = {k: v for k, v in os.environ.items() if not k.startswith("UAVSIM_")}
        env.update(
            {
                "UAVSIM_DATA_DIR": str(tmp / "data"),
                "UAVSIM_ADMIN_PASSWORD": ADMIN_PASSWORD,
                "UAVSIM_SECRET_KEY": "cli-test-secret-key-long-enough-0123456789",
                "UAVSIM_WORKER_TOKEN": "cli-test-worker-token",
                "UAVSIM_HEARTBEAT_INTERVAL_S": "1",
                "UAVSIM_REAPER_INTERVAL_S": "2",
                "UAVSIM_RUN_TIME_LIMIT_S": "300",
            }
        )
        if kind == "sqlite":
            env["UAVSIM_DATABASE_URL"] = f"sqlite:///{tmp}/data/uavsim.db"
            env["UAVSIM_REDIS_URL"] = ""
        else:
            self.pg_url = create_pg_database()  # empty: `uavsim serve` migrates it at start
            env["UAVSIM_DATABASE_URL"] = self.pg_url
            env["UAVSIM_REDIS_URL"] = redis_test_url()
        self.env = {**env, **(extra or {})}
        self.procs: list[subprocess.Popen[bytes]] = []
        workers = "1" if kind == "sqlite" else "0"
        self.serve = self._spawn(
            "serve", [UAVSIM, "serve", "--port", str(self.port), "--workers", workers, *serve_args]
        )
        if kind != "sqlite":
            self._spawn("worker", [UAVSIM, "worker", "--concurrency", "1", "--name", f"cli-{uuid.uuid4().hex[:6]}@%h"])
        self._wait_ready()
        self.http = httpx.Client(base_url=self.base, timeout=30)
        self.admin = self.login("admin", ADMIN_PASSWORD)
        self.token = self.admin["Authorization"].split()[1]

    def _spawn(self, name: str, argv: list[str]) -> subprocess.Popen[bytes]:
        log = open(self.tmp / f"{name}.log", "wb")  # noqa: SIM115 (kept open for the process's life)
        p = subprocess.Popen(
            argv, env=self.env, cwd=self.tmp, stdout=log, stderr=subprocess.STDOUT, start_new_session=True
        )
        self.procs.append(p)
        return p

    def logs(self) -> str:
        return "\n".join(f"--- {f.name}\n{f.read_text(errors='replace')[-3000:]}" for f in self.tmp.glob("*.log"))

    def _wait_ready(self, timeout: float = 90) -> None:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            for p in self.procs:
                assert p.poll() is None, f"{p.args} exited {p.returncode}\n{self.logs()}"
            try:
                if httpx.get(f"{self.base}/healthz", timeout=2).status_code == 200:
                    return
            except httpx.HTTPError:
                pass
            time.sleep(0.2)
        raise AssertionError(f"service did not come up\n{self.logs()}")

    def login(self, username: str, password: str) -> dict[str, str]:
        r = httpx.post(f"{self.base}/api/v1/auth/token", data={"username": username, "password": password})
        assert r.status_code == 200, r.text
        return {"Authorization": f"Bearer {r.json()['access_token']}"}

    def cli(self, *args: str, timeout: float = 180) -> subprocess.CompletedProcess[str]:
        return subprocess.run(
            [UAVSIM, *args], env=self.env, cwd=self.tmp, capture_output=True, text=True, timeout=timeout
        )

    def spec_file(self, spec: dict[str, Any], name: str = "spec.json") -> str:
        path = self.tmp / f"{uuid.uuid4().hex[:6]}-{name}"
        path.write_text(json.dumps(spec))
        return str(path)

    def wait_campaign(self, cid: int, timeout: float = 180) -> dict[str, Any]:
        get = lambda path: self.http.get(path, headers=self.admin)  # noqa: E731
        return wait_campaign(get, cid, timeout=timeout, logs=self.logs)

    def close(self) -> None:
        for p in reversed(self.procs):
            _stop(p)
        if self.pg_url:
            drop_pg_database(self.pg_url)
