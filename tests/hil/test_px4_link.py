"""The PX4 simulator link against the virtual flight computer in a separate process, over real TCP."""

import threading
import time

import numpy as np
import pytest
from hil_helpers import fly_hil, outcome, run_spec, start_fcc, stop

from sim_worker.engine.run import run_flight
from sim_worker.hil.px4 import Px4SimServer
from sim_worker.specs.mission import REFERENCE_MISSION

pytestmark = pytest.mark.timeout(300)


@pytest.fixture()
def server():
    srv = Px4SimServer("tcp:127.0.0.1:0", connect_timeout_s=20.0)
    yield srv
    srv.close()


def test_virtual_fc_over_tcp_flies_like_the_builtin_one(server: Px4SimServer, tmp_path) -> None:
    proc = start_fcc(server.port)
    try:
        base_spec, fault_spec = run_spec(), run_spec("gps.spoofing")
        hil_base = run_flight(base_spec, link=server.link(base_spec, tlog_path=tmp_path / "baseline.tlog"))
        hil_fault = fly_hil(server, fault_spec)
    finally:
        stop(proc)
    ref_base, ref_fault = run_flight(base_spec), run_flight(fault_spec)
    assert hil_base.end_reason == ref_base.end_reason == "impact"
    assert outcome(hil_base, None) == outcome(ref_base, None)
    assert outcome(hil_fault, hil_base) == outcome(ref_fault, ref_base)
    # same phases and modes, at (nearly) the same times: the wire's quantisation is all that differs
    kinds = ("phase", "mode", "detection", "fault_onset", "end")
    hil_ev = [(e.kind, e.name) for e in hil_fault.events if e.kind in kinds]
    ref_ev = [(e.kind, e.name) for e in ref_fault.events if e.kind in kinds]
    assert hil_ev == ref_ev
    assert abs(hil_base.end_time_s - ref_base.end_time_s) < 1.0
    # the FC's estimates come back over DEBUG_FLOAT_ARRAY and are recorded
    assert np.isfinite(hil_base.columns["nav_north_m"]).all()
    assert abs(hil_base.columns["nav_north_m"][-1] - ref_base.columns["nav_north_m"][-1]) < 5.0
    assert (tmp_path / "baseline.tlog").stat().st_size > 100_000


def test_link_loss_ends_the_run_within_a_second_and_the_next_run_flies(server: Px4SimServer) -> None:
    spec = run_spec(mission=REFERENCE_MISSION)  # long enough to be killed mid-run
    proc = start_fcc(server.port)
    box: dict = {}

    def fly() -> None:
        box["result"] = fly_hil(server, spec)
        box["ended"] = time.perf_counter()

    th = threading.Thread(target=fly)
    th.start()
    try:
        # wait until the run is well under way, then kill the flight computer
        deadline = time.monotonic() + 30.0
        while not server.connected and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(1.0)
        killed = time.perf_counter()
        proc.kill()
        th.join(timeout=10.0)
    finally:
        stop(proc)
    assert not th.is_alive()
    res = box["result"]
    assert res.end_reason == "link_lost"
    # the link gives up after 0.5 s of silence (a closed socket at once); the wall-clock margin is for a
    # loaded shared machine, not a performance figure
    assert box["ended"] - killed < 3.0
    lost = [e for e in res.events if e.name == "link_lost"]
    assert lost and lost[0].kind == "link"
    assert res.events[-1].kind == "end" and res.events[-1].name == "link_lost"
    # everything up to the loss is kept
    assert 0.5 < res.end_time_s < 300.0
    assert res.n_samples > 10
    assert res.columns["t_s"][-1] <= res.end_time_s + 0.05
    # the bench accepts a new flight computer and the next run is fine
    proc2 = start_fcc(server.port)
    try:
        again = fly_hil(server, run_spec())
    finally:
        stop(proc2)
    assert again.end_reason == "impact"


def test_no_flight_computer_is_a_clear_error() -> None:
    srv = Px4SimServer("tcp:127.0.0.1:0", connect_timeout_s=0.3)
    try:
        with pytest.raises(TimeoutError, match="no flight computer"):
            fly_hil(srv, run_spec())
    finally:
        srv.close()
