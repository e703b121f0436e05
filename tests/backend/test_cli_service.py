"""The `uavsim` service commands against a real running service, on both deployments:

- SQLite embedded: `uavsim serve --workers 1` (SQLite database and broker, no Redis);
- PostgreSQL + Redis: `uavsim serve --workers 0` (API only) plus a separate `uavsim worker` process.

`uavsim campaign submit --wait [--fail-on]` and its exit codes, `uavsim users create`, and the issue's
"must show": a campaign created, started and finished through the REST API alone, then its report and
exports (csv, parquet, hdf5, mat) fetched and parsed.
"""

import contextlib
import csv
import io
import json
import os
import signal
import subprocess
import sys
import time
import uuid
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import h5py
import httpx
import pyarrow.parquet as pq
import pytest
import redis
from scipy.io import loadmat
from support.net import free_port
from support.services import (
    ADMIN_PASSWORD,
    REDIS_URL,
    create_pg_database,
    drop_pg_database,
    pg_available,
    redis_test_url,
    wait_campaign,
)

UAVSIM = str(Path(sys.executable).with_name("uavsim"))
# 2 runs (a baseline and one fault) of the short mission, at full speed: a few seconds on one worker.
# servo.damage at gain 0.7 degrades the flight (the aircraft still reaches its target).
DEGRADING_SPEC: dict[str, Any] = {
    "name": "cli",
    "mission": "short",
    "seed": 1,
    "phases": ["level"],
    "onset_offset_s": 5.0,
    "faults": [{"id": "servo.damage", "params": {"gain": 0.7}}],
    "execution": {"record_rate_hz": 25},
}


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

    def __init__(self, kind: str, tmp: Path) -> None:
        self.kind = kind
        self.tmp = tmp
        self.port = free_port()
        self.base = f"http://127.0.0.1:{self.port}"
        self.pg_url: str | None = None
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
        self.env = env
        self.procs: list[subprocess.Popen[bytes]] = []
        workers = "1" if kind == "sqlite" else "0"
        self.serve = self._spawn("serve", [UAVSIM, "serve", "--port", str(self.port), "--workers", workers])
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


@pytest.fixture(scope="module", params=["sqlite", "postgresql"])
def svc(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> Iterator[Service]:
    if request.param == "postgresql":
        if not pg_available():
            pytest.fail("PostgreSQL not running: the tests need the real service (scripts/services.sh starts it)")
        try:
            redis.Redis.from_url(REDIS_URL).ping()
        except Exception:
            pytest.fail("Redis not running: the tests need the real service (scripts/services.sh starts it)")
    s = Service(request.param, tmp_path_factory.mktemp(f"svc-{request.param}"))
    try:
        yield s
    finally:
        s.close()


def _one_line(stderr: str) -> str:
    lines = [ln for ln in stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, stderr
    assert "Traceback" not in stderr
    return lines[0]


def test_submit_wait_completes_with_progress(svc: Service) -> None:
    spec = svc.spec_file(DEGRADING_SPEC, "ok.json")
    r = svc.cli("campaign", "submit", spec, "--server", svc.base, "--token", svc.token, "--wait")
    assert r.returncode == 0, (r.stdout, r.stderr, svc.logs())
    assert "submitted (2 runs)" in r.stdout, r.stdout
    assert "2/2" in r.stdout and "completed" in r.stdout, r.stdout  # the progress bar's last state
    tail = json.loads(r.stdout[r.stdout.index("{") :])  # then the matrix
    assert tail == {"status": "completed", "matrix": {"servo.damage": {"level": "degraded"}}}, tail
    cid = int(r.stdout.split("campaign ", 1)[1].split()[0])
    c = svc.http.get(f"/api/v1/campaigns/{cid}", headers=svc.admin).json()
    assert c["status"] == "completed" and c["progress"]["completed"] == 2, c
    # a looser --fail-on does not trip on a degraded run
    r = svc.cli(
        "campaign", "submit", spec, "--server", svc.base, "--token", svc.token, "--wait", "-q",
        "--fail-on", "mission_failed",
    )  # fmt: skip
    assert r.returncode == 0, (r.stdout, r.stderr)


def test_submit_fail_on_degraded_exits_3(svc: Service) -> None:
    spec = svc.spec_file(DEGRADING_SPEC, "degrade.json")
    r = svc.cli(
        "campaign", "submit", spec, "--server", svc.base, "--username", "admin", "--password", ADMIN_PASSWORD,
        "--wait", "--fail-on", "degraded",
    )  # fmt: skip
    assert r.returncode == 3, (r.stdout, r.stderr, svc.logs())
    line = _one_line(r.stderr)
    assert "--fail-on degraded" in line and "degraded" in line.split(":", 2)[-1], line
    # the campaign itself completed, with the degraded run the exit code reports
    cid = int(r.stdout.split("campaign ", 1)[1].split()[0])
    c = svc.http.get(f"/api/v1/campaigns/{cid}", headers=svc.admin).json()
    assert c["status"] == "completed" and c["progress"]["outcomes"].get("degraded") == 1, c


@pytest.mark.parametrize(
    ("spec", "field"),
    [
        ({**DEGRADING_SPEC, "faults": [{"id": "gps.nope"}]}, "faults[0].id"),
        ({**DEGRADING_SPEC, "repetitions": 0}, "repetitions"),
        ({**DEGRADING_SPEC, "faults": [{"id": "servo.damage", "params": {"gain": 7.0}}]}, "faults[0].params.gain"),
    ],
)
def test_submit_bad_spec_exits_2_with_one_line(svc: Service, spec: dict[str, Any], field: str) -> None:
    before = svc.http.get("/api/v1/campaigns", headers=svc.admin).json()["total"]
    path = svc.spec_file(spec, "bad.json")
    r = svc.cli("campaign", "submit", path, "--server", svc.base, "--token", svc.token, "--wait")
    assert r.returncode == 2, (r.stdout, r.stderr)
    line = _one_line(r.stderr)
    assert line.startswith("error: ") and f"{field}:" in line and path in line, line
    assert svc.http.get("/api/v1/campaigns", headers=svc.admin).json()["total"] == before  # nothing submitted


def test_submit_unreachable_or_refused_exits_4(svc: Service) -> None:
    spec = svc.spec_file(DEGRADING_SPEC, "ok.json")
    dead = f"http://127.0.0.1:{free_port()}"  # nothing listens there
    t0 = time.monotonic()
    r = svc.cli("campaign", "submit", spec, "--server", dead, "--token", svc.token, "--wait")
    assert r.returncode == 4, (r.stdout, r.stderr)
    line = _one_line(r.stderr)
    assert dead in line, line
    assert time.monotonic() - t0 < 30
    # a reachable server that refuses the token: also 4, one line
    r = svc.cli("campaign", "submit", spec, "--server", svc.base, "--token", "uvs_not-a-token")
    assert r.returncode == 4, (r.stdout, r.stderr)
    assert "authoriz" in _one_line(r.stderr).lower()


def test_users_create_viewer_reads_but_cannot_write(svc: Service) -> None:
    name = f"viewer-{uuid.uuid4().hex[:6]}"
    r = svc.cli("users", "create", name, "--role", "viewer", "--password", "viewer-pass-123")
    assert r.returncode == 0, (r.stdout, r.stderr)
    assert f"created viewer {name}" in r.stdout
    again = svc.cli("users", "create", name, "--role", "viewer", "--password", "viewer-pass-123")
    assert again.returncode == 2 and "already exists" in _one_line(again.stderr)
    h = svc.login(name, "viewer-pass-123")
    me = svc.http.get("/api/v1/auth/me", headers=h).json()
    assert me["username"] == name and me["role"] == "viewer", me
    assert svc.http.get("/api/v1/campaigns", headers=h).status_code == 200
    assert svc.http.get("/api/v1/faults", headers=h).status_code == 200
    r2 = svc.http.post("/api/v1/campaigns", json=DEGRADING_SPEC, headers=h)
    assert r2.status_code == 403, r2.text
    # and the CLI as that viewer is refused by the server: exit 4, one line
    spec = svc.spec_file(DEGRADING_SPEC, "ok.json")
    r = svc.cli(
        "campaign", "submit", spec, "--server", svc.base, "--username", name, "--password", "viewer-pass-123",
    )  # fmt: skip
    assert r.returncode == 4, (r.stdout, r.stderr)
    _one_line(r.stderr)


def test_rest_only_campaign_report_and_exports(svc: Service) -> None:
    """The issue's "must show": create, start, finish through REST alone; fetch report and exports."""
    http, h = svc.http, svc.admin
    spec = {**DEGRADING_SPEC, "name": "rest-only", "faults": [*DEGRADING_SPEC["faults"], {"id": "imu.bias"}]}
    r = http.post("/api/v1/campaigns", json=spec, headers=h)
    assert r.status_code == 201, r.text
    c = r.json()
    assert c["status"] == "draft" and c["n_runs"] == 3, c
    r = http.post(f"/api/v1/campaigns/{c['id']}/start", headers=h)
    assert r.status_code == 200, r.text
    assert r.json()["status"] in ("queued", "running")
    done = svc.wait_campaign(c["id"])
    assert done["status"] == "completed", done
    assert done["progress"]["completed"] == 3 and done["progress"]["done"] == 3, done
    runs = http.get("/api/v1/runs", params={"campaign_id": c["id"]}, headers=h).json()["items"]
    assert len(runs) == 3
    for run in runs:
        assert run["status"] == "completed" and run["n_samples"] > 100 and run["worker_name"], run
        assert run["outcome"] in ("nominal", "degraded", "mission_failed", "lost_control"), run
    if svc.kind != "sqlite":  # flown by the separate `uavsim worker` process
        assert all(run["worker_name"].startswith("cli-") for run in runs), runs
    n_total = sum(run["n_samples"] for run in runs)
    report = http.get(f"/api/v1/campaigns/{c['id']}/report", headers=h).json()
    assert set(report["matrix"]) == {"servo.damage", "imu.bias"}, report["matrix"]
    assert report["matrix"]["servo.damage"]["level"] == "degraded"
    assert len(report["baselines"]) == 1 and report["baselines"][0]["outcome"] == "nominal"
    cell = report["cells"]["servo.damage"]["level"]
    assert cell["runs"][0]["status"] == "completed" and "miss_distance_m" in cell["figures"], cell
    fault = next(run for run in runs if run["fault_id"] == "servo.damage")
    rrep = http.get(f"/api/v1/runs/{fault['id']}/report", headers=h).json()
    assert rrep["outcome"] == "degraded" and rrep["baseline"]["outcome"] == "nominal", rrep
    detail = http.get(f"/api/v1/runs/{fault['id']}", headers=h).json()
    channels = detail["channels"]
    assert "t_s" in channels and "alt_m" in channels

    # campaign exports: every run, every format, parsed
    def get(path: str, fmt: str) -> bytes:
        r = http.get(path, params={"format": fmt}, headers=h)
        assert r.status_code == 200, (path, fmt, r.text[:300])
        return r.content

    base = f"/api/v1/campaigns/{c['id']}/export"
    rows = list(csv.reader(io.StringIO(get(base, "csv").decode())))
    assert rows[0][:2] == ["run_id", "t_s"] and len(rows) == 1 + n_total
    assert {int(row[0]) for row in rows[1:]} == {run["id"] for run in runs}
    # the coded labels are written as names (docs/api.md, exports)
    i_phase, i_mode = rows[0].index("phase"), rows[0].index("mode")
    assert {row[i_phase] for row in rows[1:]} >= {"launch", "climb", "level"}
    assert all(row[i_mode].isidentifier() for row in rows[1:])
    table = pq.read_table(io.BytesIO(get(base, "parquet")))
    assert table.num_rows == n_total and "alt_m" in table.column_names
    assert set(table.column("run_id").to_pylist()) == {run["id"] for run in runs}
    with h5py.File(io.BytesIO(get(base, "hdf5")), "r") as f:
        assert sorted(k for k in f if k.startswith("run_")) == sorted(f"run_{run['id']}" for run in runs)
        assert f[f"run_{fault['id']}"]["alt_m"].shape == (fault["n_samples"],)
        assert json.loads(f.attrs["campaign"])
    m = loadmat(io.BytesIO(get(base, "mat")))
    assert sorted(k for k in m if k.startswith("run_")) == sorted(f"run_{run['id']}" for run in runs)
    assert m[f"run_{fault['id']}"]["alt_m"][0, 0].size == fault["n_samples"]
    # one run's exports
    rbase = f"/api/v1/runs/{fault['id']}/export"
    lines = get(rbase, "csv").decode().splitlines()
    assert lines[0].split(",")[0] == "t_s" and len(lines) == 1 + fault["n_samples"]
    assert pq.read_table(io.BytesIO(get(rbase, "parquet"))).num_rows == fault["n_samples"]
    with h5py.File(io.BytesIO(get(rbase, "hdf5")), "r") as f:
        assert set(channels) <= set(f) and f["alt_m"].shape == (fault["n_samples"],)
    assert loadmat(io.BytesIO(get(rbase, "mat")))["alt_m"].size == fault["n_samples"]


def test_serve_sigterm_stops_its_local_workers(tmp_path: Path) -> None:
    """`uavsim serve` stopped with SIGTERM (docker stop, systemd) takes its local worker pool down with it."""
    s = Service("sqlite", tmp_path)
    try:
        deadline = time.monotonic() + 60
        while not any(w["alive"] for w in s.http.get("/api/v1/workers", headers=s.admin).json()):
            assert time.monotonic() < deadline, s.logs()
            time.sleep(0.3)
        s.serve.send_signal(signal.SIGTERM)
        s.serve.wait(timeout=40)
        # the serve process and every process it started (its group) are gone
        deadline = time.monotonic() + 10
        while True:
            try:
                os.killpg(s.serve.pid, 0)
            except ProcessLookupError:
                break
            assert time.monotonic() < deadline, f"processes of `uavsim serve` survived it\n{s.logs()}"
            time.sleep(0.2)
    finally:
        s.close()
