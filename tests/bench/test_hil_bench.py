"""HIL bench figures: the reference campaign flown by the virtual flight computer over TCP against the
in-process flight computer (same outcome class for every run), its wall time, and real-time pacing jitter;
the lockstep link's speed (one mission at 250 Hz and at 50 Hz, HIL vs in process, and the link's ticks/s
against a raw TCP ping-pong of the same message sizes between two processes).

Printed (and the outcome equivalence asserted) by `make bench` / `make test`.
"""

import subprocess
import sys
import time
from pathlib import Path

import pytest

from sim_worker.analysis.assess import assess_run
from sim_worker.campaign.expand import expand_campaign
from sim_worker.campaign.load import load_campaign
from sim_worker.engine.run import run_flight
from sim_worker.hil.bench import BenchSpec, run_bench_campaign, spawn_virtual_fc
from sim_worker.hil.px4 import Px4SimServer
from sim_worker.specs.mission import BUILTIN_MISSIONS
from sim_worker.specs.run import ExecutionSpec, RunSpec

pytestmark = pytest.mark.bench
EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def test_reference_campaign_same_outcomes_over_hil(tmp_path) -> None:
    campaign = load_campaign(EXAMPLES / "reference.yaml")
    bench = BenchSpec.model_validate(
        {
            "name": "ci",
            "link": {"endpoint": "tcp:127.0.0.1:0"},
            "execution": ExecutionSpec().model_dump(),  # the in-process default: 150 Hz FDM, 50 Hz FC
            "mavlink_out": [],
        }
    )
    t0 = time.perf_counter()
    doc = run_bench_campaign(campaign, bench, out_dir=tmp_path, spawn_fcc=True)
    hil_wall = time.perf_counter() - t0
    hil = {r["id"]: r["outcome"] for r in doc["runs"]}
    hil_fc = {r["id"]: _fc_events(r["events"]) for r in doc["runs"]}
    # the same runs with the built-in flight computer in process
    t0 = time.perf_counter()
    planned = sorted(expand_campaign(campaign), key=lambda r: not r.is_baseline)
    results, ref = {}, {}
    for pr in planned:
        res = run_flight(pr.run)
        results[pr.id] = res
        base = results.get(pr.baseline_id) if pr.baseline_id else None
        ref[pr.id] = assess_run(run=res, baseline=base, mission=pr.run.mission)[0].value
    ref_wall = time.perf_counter() - t0
    # Where the flight computer flew open loop (IMU hold: deflections frozen), the aircraft amplifies the tiny
    # differences of the two paths (float32 on the link) and the outcome class may differ: there the flight
    # computer's own behaviour (what it detected, which modes, when) must be the same instead.
    open_loop = {k for k, r in results.items() if any(e.kind == "mode" and e.name == "imu_hold" for e in r.events)}
    diff = {k: (ref[k], hil.get(k)) for k in ref if ref[k] != hil.get(k) and k not in open_loop}
    fc_diff = {}
    for k in open_loop:
        a, b = _fc_events([e.model_dump(mode="json") for e in results[k].events]), hil_fc.get(k, [])
        same = [n for n, _ in a] == [n for n, _ in b] and all(
            abs(x - y) < 0.1 for (_, x), (_, y) in zip(a, b, strict=True)
        )
        if not same:
            fc_diff[k] = (a, b)
    print(
        f"\n[bench hil] reference campaign, {len(ref)} runs, virtual FC over TCP lockstep at 50 Hz:"
        f" {hil_wall:.1f} s wall (in-process, one core: {ref_wall:.1f} s);"
        f" outcome classes equal for {len(ref) - len(diff) - len(open_loop)}/{len(ref) - len(open_loop)} closed-loop"
        f" runs {diff or ''}; flight-computer events equal for"
        f" {len(open_loop) - len(fc_diff)}/{len(open_loop)} open-loop (IMU hold) runs"
        f" (outcomes {sum(ref[k] == hil.get(k) for k in open_loop)}/{len(open_loop)} equal) {fc_diff or ''}"
    )
    assert not diff and not fc_diff


def _fc_events(events: list[dict]) -> list[tuple[str, float]]:
    """The flight computer's detections and mode changes, (kind:name, time), up to the end of its first IMU hold
    (what follows an open-loop stretch depends on where the aircraft went)."""
    out: list[tuple[str, float]] = []
    held = False
    for e in events:
        if e["kind"] not in ("detection", "mode"):
            continue
        out.append((f"{e['kind']}:{e['name']}", float(e["t_s"])))
        if e["kind"] == "mode":
            if held and e["name"] != "imu_hold":
                break
            held = held or e["name"] == "imu_hold"
    return out


@pytest.mark.parametrize("how", ["builtin", "hil"])
def test_realtime_pacing_jitter(how: str) -> None:
    mission = BUILTIN_MISSIONS["short"].model_copy(update={"max_duration_s": 20.0})
    ex = ExecutionSpec(fdm_rate_hz=250.0, fc_rate_hz=250.0, record_rate_hz=50.0, pacing="realtime")
    spec = RunSpec(id=f"paced-{how}", mission=mission, execution=ex)
    if how == "builtin":
        res = run_flight(spec)
    else:
        srv = Px4SimServer("tcp:127.0.0.1:0", connect_timeout_s=20.0)
        proc = spawn_virtual_fc(srv.port)
        try:
            res = run_flight(spec, link=srv.link(spec))
        finally:
            proc.kill()
            proc.wait()
            srv.close()
    x = res.extra
    print(
        f"\n[bench hil] paced 250 Hz, {res.end_time_s:.0f} s, {how}: jitter p50 {x['jitter_p50_s'] * 1e6:.0f} µs,"
        f" p99 {x['jitter_p99_s'] * 1e6:.0f} µs, max {x['jitter_max_s'] * 1e3:.2f} ms,"
        f" overruns {x['overruns']:.0f}/{round(res.end_time_s * 250)} ticks, wall {res.wall_time_s:.1f} s"
    )
    assert res.end_reason == "timeout"
    assert res.wall_time_s >= res.end_time_s - 0.1  # paced: never ahead of the wall clock


# a raw baseline for the link: two processes, blocking TCP over loopback, `up` bytes one way, `down` back
_ECHO = """
import socket, sys
s = socket.create_connection(("127.0.0.1", int(sys.argv[1])))
s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
up, reply = int(sys.argv[2]), b"y" * int(sys.argv[3])
while True:
    got = 0
    while got < up:
        d = s.recv(65536)
        if not d:
            sys.exit(0)
        got += len(d)
    s.sendall(reply)
"""


def _ping_pong_per_s(*, up: int, down: int, n: int) -> float:
    """Round trips per second of a raw TCP ping-pong (best of three runs of `n`)."""
    import socket

    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(1)
    proc = subprocess.Popen([sys.executable, "-c", _ECHO, str(srv.getsockname()[1]), str(up), str(down)])
    try:
        c, _ = srv.accept()
        c.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        msg, best = b"x" * up, 0.0
        for _ in range(3):
            t0 = time.perf_counter()
            for _ in range(n):
                c.sendall(msg)
                got = 0
                while got < down:
                    got += len(c.recv(65536))
            best = max(best, n / (time.perf_counter() - t0))
        c.close()
    finally:
        proc.wait(timeout=10)
        srv.close()
    return best


def test_lockstep_link_speed() -> None:
    """The short mission at 250 Hz (20 s) and 50 Hz (60 s), in process and over TCP lockstep (best of 3)."""
    cases = {250.0: 20.0, 50.0: 60.0}
    srv = Px4SimServer("tcp:127.0.0.1:0", connect_timeout_s=30.0)
    t0 = time.perf_counter()
    proc = spawn_virtual_fc(srv.port)
    try:
        assert srv.listener.wait_peer(30.0) is not None
        startup = time.perf_counter() - t0
        best: dict[tuple[float, str], float] = {}
        up = down = ticks_done = 0
        for _ in range(3):
            for rate, dur in cases.items():
                mission = BUILTIN_MISSIONS["short"].model_copy(update={"max_duration_s": dur})
                ex = ExecutionSpec(fdm_rate_hz=max(150.0, rate), fc_rate_hz=rate, record_rate_hz=50.0)
                spec = RunSpec(id=f"link-{rate:g}", mission=mission, execution=ex)
                t0 = time.perf_counter()
                ref = run_flight(spec)
                best[rate, "in"] = min(best.get((rate, "in"), 1e9), time.perf_counter() - t0)
                link = srv.link(spec)
                t0 = time.perf_counter()
                res = run_flight(spec, link=link)
                best[rate, "hil"] = min(best.get((rate, "hil"), 1e9), time.perf_counter() - t0)
                assert link.lockstep is True
                assert (res.end_reason, res.end_time_s) == (ref.end_reason, ref.end_time_s)
                assert link.stream is not None
                up, down = up + link.stream.tx_bytes, down + link.stream.rx_bytes
                ticks_done += round(res.end_time_s * rate)
    finally:
        proc.kill()
        proc.wait()
        srv.close()
    up, down = round(up / ticks_done), round(down / ticks_done)  # mean bytes per tick each way
    raw = _ping_pong_per_s(up=up, down=down, n=3000)
    parts = []
    for rate, dur in cases.items():
        hil, inproc = best[rate, "hil"], best[rate, "in"]
        parts.append(
            f"{rate:g} Hz ({dur:g} s): HIL {hil:.2f} s vs in-process {inproc:.2f} s = {hil / inproc:.1f}x,"
            f" link {dur * rate / hil:.0f} ticks/s = {dur * rate / hil / raw:.2f} of raw"
        )
    print(
        f"\n[bench hil] lockstep link, short mission, virtual FC over TCP (startup {startup:.1f} s, not counted):"
        f" {'; '.join(parts)}; raw TCP ping-pong {raw:.0f} round trips/s ({up} B up, {down} B down)"
    )
