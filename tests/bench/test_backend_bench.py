"""Backend benchmarks (figures printed, no timed assertions): time-series ingest into PostgreSQL, whole-run
read, 2000-point decimated query, live frame latency worker publish -> WebSocket client (10 viewers, 50 Hz)."""

import json
import os
import signal
import subprocess
import sys
import threading
import time
import uuid
from collections import Counter
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest
import redis
import uvicorn
from sqlalchemy import select
from support.net import free_port
from support.services import ADMIN_PASSWORD, configure
from support.services import REDIS_URL as REDIS
from websockets.sync.client import connect

from backend import flows
from backend.campaigns import service as cs
from backend.campaigns.models import FINAL_CAMPAIGN, Campaign
from backend.core.config import get_settings
from backend.core.db import session_scope
from backend.live.publisher import LivePublisher
from backend.main import create_app
from backend.runs.models import Run
from backend.timeseries import service as ts
from backend.workers.models import Worker, WorkerStatus
from sim_worker.specs.common import FlightMode, Phase
from sim_worker.specs.telemetry import TelemetryFrame

pytestmark = pytest.mark.bench
N_CH = 60
RATE = 50.0
DURATION = 300.0


def _columns(seed: int) -> dict[str, np.ndarray]:
    n = int(DURATION * RATE)
    rng = np.random.default_rng(seed)
    t = np.arange(n) / RATE
    cols = {"t_s": t}
    for i in range(N_CH - 1):
        cols[f"ch{i:02d}"] = np.cumsum(rng.normal(0, 0.01, n)) + np.sin(t / (5 + i))
    return cols


def _make_runs(n: int) -> list[int]:
    with session_scope() as s:
        c = Campaign(name="bench", spec={}, n_runs=n)
        s.add(c)
        s.flush()
        runs = [Run(campaign_id=c.id, key=f"r{i}", spec={}) for i in range(n)]
        s.add_all(runs)
        s.flush()
        return [r.id for r in runs]


def test_timeseries_ingest_read_decimate(pg_url: str, monkeypatch: pytest.MonkeyPatch) -> None:
    configure(monkeypatch, pg_url)
    n_runs = 8
    run_ids = _make_runs(n_runs)
    data = [_columns(i) for i in range(n_runs)]
    samples = sum(sum(len(v) for v in d.values()) for d in data)

    def ingest(i: int) -> None:
        with session_scope() as s:
            ts.store_columns(session=s, run_id=run_ids[i], columns=data[i])

    t0 = time.perf_counter()
    with ThreadPoolExecutor(4) as ex:  # several workers writing at once
        list(ex.map(ingest, range(n_runs)))
    dt = time.perf_counter() - t0
    rate = samples / dt
    print(
        f"\n[bench] ingest: {samples:,} channel samples in {dt * 1e3:.0f} ms = {rate:,.0f} samples/s "
        f"(target >= 1,000,000; ratio {rate / 1e6:.2f}x)"
    )
    reads = []
    for _ in range(10):
        t0 = time.perf_counter()
        with session_scope() as s:
            cols = ts.load_columns(session=s, run_id=run_ids[0])
        reads.append(time.perf_counter() - t0)
    assert len(cols) == N_CH and np.array_equal(cols["ch00"], data[0]["ch00"])
    med = float(np.median(reads)) * 1e3
    print(
        f"[bench] whole 300 s run read ({N_CH} channels, 50 Hz): median {med:.1f} ms (target <= 50 ms; "
        f"ratio {50 / med:.1f}x under)"
    )
    dec = []
    for _ in range(10):
        t0 = time.perf_counter()
        with session_scope() as s:
            c = ts.load_columns(session=s, run_id=run_ids[1], channels=["ch05"])
        idx = ts.downsample(c["t_s"], c["ch05"], n_out=2000, method="lttb")
        dec.append(time.perf_counter() - t0)
    assert len(idx) == 2000
    med = float(np.median(dec)) * 1e3
    print(
        f"[bench] 2000-point LTTB query (one channel): median {med:.2f} ms (target <= 20 ms; "
        f"ratio {20 / med:.1f}x under)"
    )


def _frame(t_s: float) -> TelemetryFrame:
    """A level-flight frame (the latency measured does not depend on what it holds)."""
    z = 0.0
    return TelemetryFrame(
        run_id="bench", t_s=t_s, phase=Phase.level, mode=FlightMode.nominal, lat_deg=47.0, lon_deg=8.0,
        north_m=40.0 * t_s, east_m=z, alt_m=100.0, alt_agl_m=100.0, roll_rad=z, pitch_rad=0.03, yaw_rad=z,
        p_radps=z, q_radps=z, r_radps=z, airspeed_mps=40.0, groundspeed_mps=40.0, climb_rate_mps=z,
        throttle_norm=0.4,
    )  # fmt: skip


def test_live_frame_latency(pg_url: str, monkeypatch: pytest.MonkeyPatch) -> None:
    try:
        redis.Redis.from_url(REDIS).ping()
    except Exception:
        pytest.fail("Redis not running: the tests need the real service (scripts/services.sh starts it)")
    port = free_port()
    configure(monkeypatch, pg_url, REDIS_URL=f"{REDIS}/14", API_URL=f"http://127.0.0.1:{port}")
    redis.Redis.from_url(f"{REDIS}/14").flushdb()
    run_id = _make_runs(1)[0]
    server = uvicorn.Server(uvicorn.Config(create_app(), host="127.0.0.1", port=port, log_level="warning"))
    th = threading.Thread(target=server.run, daemon=True)
    th.start()
    while not server.started:
        time.sleep(0.05)
    tok = httpx.post(
        f"http://127.0.0.1:{port}/api/v1/auth/token", data={"username": "admin", "password": ADMIN_PASSWORD}
    ).json()["access_token"]
    lat: list[list[float]] = [[] for _ in range(10)]
    ready = threading.Barrier(11)

    def viewer(k: int) -> None:
        with connect(f"ws://127.0.0.1:{port}/api/v1/ws/runs/{run_id}?token={tok}") as ws:
            ws.recv()
            ready.wait()
            while True:
                m = json.loads(ws.recv(timeout=30))
                if m.get("type") == "frame":
                    lat[k].append(time.time() - m["sent_at"])
                if m.get("type") == "end":
                    return

    threads = [threading.Thread(target=viewer, args=(k,), daemon=True) for k in range(10)]
    for t in threads:
        t.start()
    ready.wait()
    pub = LivePublisher(settings=get_settings(), run_id=run_id, max_rate_hz=1000)
    t0 = time.perf_counter()
    for i in range(250):  # 5 s at 50 Hz
        pub.frame(_frame(i / 50))
        time.sleep(max(0.0, t0 + (i + 1) / 50 - time.perf_counter()))
    pub.close("completed")
    for t in threads:
        t.join(30)
    server.should_exit = True
    th.join(10)
    allv = np.array([x for v in lat for x in v]) * 1e3
    p50, p99 = np.percentile(allv, 50), np.percentile(allv, 99)
    print(
        f"\n[bench] live frames worker->Redis->backend->WS, 10 viewers at 50 Hz: {allv.size} frames, "
        f"p50 {p50:.1f} ms, p99 {p99:.1f} ms (target p99 <= 100 ms; ratio {100 / p99:.1f}x under)"
    )


THROUGHPUT_SPEC: dict[str, Any] = {
    "name": "throughput",
    "mission": "short",
    "seed": 2,
    "phases": ["level"],
    "onset_offset_s": 5.0,
    "baselines": False,  # 6 independent runs, all queued at once
    "repetitions": 6,
    "faults": [{"id": "servo.damage", "params": {"gain": 0.7}}],
    "execution": {"record_rate_hz": 25},
}
UAVSIM = str(Path(sys.executable).with_name("uavsim"))


def _worker_proc(env: dict[str, str], name: str, log: Path) -> Any:
    return subprocess.Popen(
        [UAVSIM, "worker", "--concurrency", "1", "--name", f"{name}@%h", "--loglevel", "WARNING"],
        env=env,
        stdout=log.open("wb"),
        stderr=subprocess.STDOUT,
        start_new_session=True,
    )


def _wait_workers(names: list[str], timeout: float = 60) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        with session_scope() as s:
            got = set(s.scalars(select(Worker.name).where(Worker.status != WorkerStatus.offline.value)))
        if all(any(g.startswith(f"{n}@") for g in got) for n in names):
            return
        time.sleep(0.2)
    raise AssertionError(f"workers {names} did not register")


def _run_campaign(spec: dict[str, Any], timeout: float = 300) -> tuple[float, float, dict[str, Any]]:
    """Create and start a campaign; returns (seconds start -> completed from its timestamps, wall, progress)."""
    with session_scope() as s:
        cid = flows.create_campaign(session=s, data=spec, queue="sitl", user=None).id
    t0 = time.perf_counter()
    with session_scope() as s:
        flows.start_campaign(session=s, campaign=cs.get_campaign(session=s, campaign_id=cid))
    deadline = time.monotonic() + timeout
    while True:
        with session_scope() as s:
            c = s.get(Campaign, cid)
            assert c is not None
            if c.status in FINAL_CAMPAIGN:
                wall = time.perf_counter() - t0
                assert c.started_at is not None and c.finished_at is not None
                span = (c.finished_at - c.started_at).total_seconds()
                prog = cs.progress(session=s, campaign_id=cid).model_dump()
                names = s.scalars(select(Run.worker_name).where(Run.campaign_id == cid))
                prog["per_worker"] = sorted(Counter(str(n).split("-")[0] for n in names).values())
                return span, wall, prog
        assert time.monotonic() < deadline, f"campaign {cid} did not finish"
        time.sleep(0.05)


def test_platform_campaign_throughput_1_vs_2_workers(
    pg_url: str, monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    """The same 6-run campaign through the platform (PostgreSQL + Redis + `uavsim worker` processes)."""
    try:
        redis.Redis.from_url(REDIS).ping()
    except Exception:
        pytest.fail("Redis not running: the tests need the real service (scripts/services.sh starts it)")
    configure(monkeypatch, pg_url, REDIS_URL=f"{REDIS}/13", HEARTBEAT_INTERVAL_S="1")
    env = {k: v for k, v in os.environ.items()}
    tag = uuid.uuid4().hex[:6]
    procs: list[subprocess.Popen[bytes]] = []
    results: dict[int, tuple[float, float, list[int]]] = {}
    try:
        procs.append(_worker_proc(env, f"tp1-{tag}", tmp_path / "w1.log"))
        _wait_workers([f"tp1-{tag}"])
        _run_campaign({**THROUGHPUT_SPEC, "name": "warm-1", "repetitions": 1})  # first run imports the engine
        for n_workers in (1, 2):
            if n_workers == 2:
                procs.append(_worker_proc(env, f"tp2-{tag}", tmp_path / "w2.log"))
                _wait_workers([f"tp2-{tag}"])
                _run_campaign({**THROUGHPUT_SPEC, "name": "warm-2", "repetitions": 2})
            span, wall, prog = _run_campaign({**THROUGHPUT_SPEC, "name": f"throughput-{n_workers}"})
            assert prog["completed"] == 6 and not prog["outcomes"].get("error"), prog
            results[n_workers] = (span, wall, prog["per_worker"])
    finally:
        for p in procs:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGTERM)
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait(timeout=10)
    (s1, w1, _), (s2, w2, split) = results[1], results[2]
    print(
        f"\n[bench] platform campaign throughput, 6 runs of the short mission (PostgreSQL + Redis, "
        f"`uavsim worker -c 1` processes): 1 worker {s1:.2f} s = {6 / s1:.2f} runs/s, 2 workers {s2:.2f} s = "
        f"{6 / s2:.2f} runs/s, ratio {s1 / s2:.2f}x (start -> completed by the campaign's timestamps; wall "
        f"{w1:.2f} s / {w2:.2f} s; runs per worker with 2: {split})"
    )
