"""The `uavsim` service commands against a real running service, on both deployments:

- SQLite embedded: `uavsim serve --workers 1` (SQLite database and broker, no Redis);
- PostgreSQL + Redis: `uavsim serve --workers 0` (API only) plus a separate `uavsim worker` process.

`uavsim campaign submit --wait [--fail-on]` and its exit codes, `uavsim users create`, and the issue's
"must show": a campaign created, started and finished through the REST API alone, then its report and
exports (csv, parquet, hdf5, mat) fetched and parsed.
"""

import csv
import io
import json
import os
import signal
import time
import uuid
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import h5py
import pyarrow.parquet as pq
import pytest
import redis
from scipy.io import loadmat
from support.net import free_port
from support.serve import Service
from support.services import (
    ADMIN_PASSWORD,
    REDIS_URL,
    pg_available,
)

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
