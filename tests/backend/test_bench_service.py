"""HIL benches in the service: a `uavsim worker --bench` worker flies the campaigns that name its bench.

The bench is the virtual one (the built-in flight computer as `uavsim fcc`, over TCP in lockstep, paced to
real time so a run lasts long enough to be killed); a software (sitl) worker runs beside it and must not get
the bench's runs. On SQLite (embedded broker) and PostgreSQL + Redis.
"""

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from support.services import LIVE_SPEC
from support.stack import ROOT, Stack

from sim_worker.hil.bench import spawn_virtual_fc


def _bench_file(tmp: Path, name: str, gcs_port: int) -> Path:
    path = tmp / f"{name}.yaml"
    path.write_text(
        f"""
name: {name}
link:
  protocol: px4
  endpoint: tcp:127.0.0.1:0
  link_timeout_s: 0.5
  connect_timeout_s: 30
execution: {{fdm_rate_hz: 150, fc_rate_hz: 50, record_rate_hz: 25, pacing: realtime}}
mavlink_out: [udp:127.0.0.1:{gcs_port}]
mavlink_out_bind: udp:127.0.0.1:0
tlog: true
"""
    )
    return path


class Bench:
    """A HIL worker process on a bench, plus a fake ground station on its MAVLink-out target."""

    def __init__(self, stack: Stack, tmp: Path, name: str, *, spawn_fcc: bool = False) -> None:
        self.stack = stack
        self.name = name
        self.gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.gcs.bind(("127.0.0.1", 0))
        self.gcs.settimeout(0.0)
        path = _bench_file(tmp, name, self.gcs.getsockname()[1])
        argv = [sys.executable, "-m", "backend.cli", "worker", "--bench", str(path), "--name", f"{name}@%h"]
        argv += ["--loglevel", "WARNING"] + (["--spawn-fcc"] if spawn_fcc else [])
        self.proc = subprocess.Popen(argv, env=stack.env, cwd=str(ROOT), start_new_session=True)
        stack.workers.append(self.proc)
        self.fccs: list[subprocess.Popen[bytes]] = []

    def worker(self) -> dict[str, Any] | None:
        for w in self.stack.http.get("/api/v1/workers").json():
            if w["name"].startswith(f"{self.name}@"):
                return w  # type: ignore[no-any-return]
        return None

    def wait_worker(self, link_state: str | None = None, timeout: float = 30) -> dict[str, Any]:
        deadline = time.monotonic() + timeout
        w = None
        while time.monotonic() < deadline:
            w = self.worker()
            if w is not None and w["alive"] and (link_state is None or w["link_state"] == link_state):
                return w
            time.sleep(0.1)
        raise AssertionError(f"bench worker {self.name} not {link_state or 'up'}: {w}")

    def port(self) -> int:
        return int(self.wait_worker()["endpoint"].rsplit(":", 1)[1])

    def spawn_fcc(self) -> subprocess.Popen[bytes]:
        p = spawn_virtual_fc(self.port())
        self.fccs.append(p)
        return p

    def gcs_datagrams(self) -> int:
        n = 0
        while True:
            try:
                self.gcs.recv(4096)
            except BlockingIOError:
                return n
            n += 1

    def close(self) -> None:
        for p in self.fccs:
            if p.poll() is None:
                p.terminate()
                p.wait(timeout=10)
        self.gcs.close()


def _runs(stack: Stack, cid: int) -> list[dict[str, Any]]:
    return stack.http.get("/api/v1/runs", params={"campaign_id": cid}).json()["items"]  # type: ignore[no-any-return]


def _children(pid: int) -> list[int]:
    out = []
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                stat = Path(f"/proc/{d}/stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                out.append(int(d))
    return out


def test_bench_campaign_flies_on_its_bench(stack: Stack, tmp_path: Path) -> None:
    from pymavlink import mavutil

    stack.start_worker("soft")
    bench = Bench(stack, tmp_path, "virt")
    try:
        w = bench.wait_worker("listening")
        assert w["kind"] == "hil" and w["bench"] == "virt" and w["queue"] == "hil.virt" and w["concurrency"] == 1
        assert w["protocol"] == "px4" and w["endpoint"].startswith("tcp:127.0.0.1:")
        assert w["mavlink_out"].startswith("udp:127.0.0.1:")
        # a bench nobody serves is refused, naming the field
        r = stack.http.post("/api/v1/campaigns", json={**LIVE_SPEC, "name": "x", "bench": "nobody"})
        assert r.status_code == 422 and r.json()["field"] == "bench", r.text
        r = stack.http.post("/api/v1/campaigns", json={**LIVE_SPEC, "bench": "virt"}, params={"queue": "hil.other"})
        assert r.status_code == 422 and r.json()["field"] == "bench", r.text
        bench.spawn_fcc()  # `uavsim fcc --connect tcp:127.0.0.1:PORT`, as an operator would start it
        r = stack.http.post(
            "/api/v1/campaigns", json={**LIVE_SPEC, "name": "hil", "bench": "virt"}, params={"start": True}
        )
        assert r.status_code == 201, r.text
        hil = r.json()
        assert hil["queue"] == "hil.virt"
        soft = stack.http.post(
            "/api/v1/campaigns",
            json={**LIVE_SPEC, "name": "soft", "execution": {"record_rate_hz": 25}},
            params={"start": True},
        ).json()
        done = stack.wait_campaign(hil["id"], timeout=90)
        assert done["status"] == "completed", done
        assert stack.wait_campaign(soft["id"])["status"] == "completed"
        for r in _runs(stack, hil["id"]):
            assert r["worker_name"].startswith("virt@"), r
            assert r["outcome"] in ("nominal", "degraded", "mission_failed", "lost_control"), r
            assert r["end_reason"] != "link_lost" and r["n_samples"] > 0
            d = stack.http.get(f"/api/v1/runs/{r['id']}").json()
            assert d["spec"]["execution"]["fc_rate_hz"] == 50 and d["spec"]["execution"]["pacing"] == "realtime"
            assert {"jitter_p50_s", "jitter_p99_s", "jitter_max_s", "overruns", "overrun_flag"} <= set(d["extra"])
            assert d["tlog_bytes"] > 1000
            # a bench run is judged and stored like any other (the online detector flew with it)
            dx = stack.http.get(f"/api/v1/runs/{r['id']}/diagnosis")
            assert dx.status_code == 200 and dx.json()["diagnosis"] is not None, dx.text
            t = stack.http.get(f"/api/v1/runs/{r['id']}/tlog")
            assert t.status_code == 200 and len(t.content) == d["tlog_bytes"]
            path = tmp_path / f"run{r['id']}.tlog"
            path.write_bytes(t.content)
            log = mavutil.mavlink_connection(str(path))
            kinds: dict[str, int] = {}
            while (m := log.recv_match()) is not None:
                kinds[m.get_type()] = kinds.get(m.get_type(), 0) + 1
            assert kinds.get("HIL_SENSOR", 0) > 100 and kinds.get("HIL_ACTUATOR_CONTROLS", 0) > 100, kinds
        for r in _runs(stack, soft["id"]):
            assert r["worker_name"].startswith("soft@"), r
            t = stack.http.get(f"/api/v1/runs/{r['id']}/tlog")
            assert t.status_code == 404 and t.json()["field"] == "tlog"
            assert stack.http.get(f"/api/v1/runs/{r['id']}").json()["tlog_bytes"] is None
        assert bench.wait_worker("connected")["link_state"] == "connected"
        assert bench.gcs_datagrams() > 50  # MAVLink out reached the ground station
    finally:
        bench.close()


def test_link_lost_mid_run_is_kept_and_the_next_run_is_fine(stack: Stack, tmp_path: Path) -> None:
    bench = Bench(stack, tmp_path, "flaky", spawn_fcc=True)  # the worker (re)starts `uavsim fcc` itself
    try:
        bench.wait_worker()
        r = stack.http.post(
            "/api/v1/campaigns", json={**LIVE_SPEC, "name": "lost", "bench": "flaky"}, params={"start": True}
        )
        assert r.status_code == 201, r.text
        cid = r.json()["id"]
        victim = stack.wait_run_status(cid, "running")
        assert victim["is_baseline"]
        bench.wait_worker("connected")
        time.sleep(1.5)
        fccs = [p for p in _children(bench.proc.pid) if b"fcc" in Path(f"/proc/{p}/cmdline").read_bytes()]
        assert len(fccs) == 1, fccs
        os.kill(fccs[0], signal.SIGKILL)
        done = stack.wait_campaign(cid, timeout=60)
        assert done["status"] == "failed", done  # a run lost its flight computer
        runs = {r["is_baseline"]: r for r in _runs(stack, cid)}
        lost = stack.http.get(f"/api/v1/runs/{runs[True]['id']}").json()
        assert lost["status"] == "failed" and lost["outcome"] == "error" and lost["end_reason"] == "link_lost"
        assert "link lost at t=" in lost["error"]
        assert 0 < lost["n_samples"] < 8 * 25  # the data up to the loss
        ev = [e for e in lost["events"] if e["kind"] == "link"]
        assert ev and ev[0]["name"] == "link_lost" and 0 < ev[0]["t_s"] < 8.0 and "wall_time" in ev[0]["data"]
        assert lost["tlog_bytes"] > 0
        # the next run on the bench: a new flight computer, flown to the end
        nxt = runs[False]
        assert nxt["status"] == "completed" and nxt["end_reason"] != "link_lost", nxt
        assert nxt["outcome"] in ("nominal", "degraded", "mission_failed", "lost_control"), nxt
        assert bench.wait_worker("connected")["link_state"] == "connected"
    finally:
        bench.close()
