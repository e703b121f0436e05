"""The other links: UDP (virtual FC over UDP flies a run) and serial (raw tty, through a pty pair)."""

import os
import threading

import pytest
from hil_helpers import SHORT, fly_hil, run_spec

from sim_worker.hil.px4 import Px4SimServer
from sim_worker.hil.transport import SerialTransport
from sim_worker.hil.vfc import serve

pytestmark = pytest.mark.timeout(120)


def test_virtual_fc_over_udp() -> None:
    srv = Px4SimServer("udp:127.0.0.1:0", connect_timeout_s=10.0)
    th = threading.Thread(
        target=serve, args=(f"udp:127.0.0.1:{srv.port}",), kwargs={"mission": SHORT, "max_runs": 1}, daemon=True
    )
    th.start()
    try:
        spec = run_spec()
        res = fly_hil(srv, spec.model_copy(update={"mission": SHORT.model_copy(update={"max_duration_s": 20.0})}))
    finally:
        srv.close()
    th.join(timeout=5.0)
    assert res.end_reason == "timeout" and res.end_time_s == pytest.approx(20.0, abs=0.05)
    assert [e.name for e in res.events if e.kind == "phase"][:2] == ["launch", "climb"]


def test_serial_transport_over_a_pty() -> None:
    master, slave = os.openpty()
    try:
        tr = SerialTransport(os.ttyname(slave), 921600)
        tr.send(b"\xfd\x01hello")
        assert os.read(master, 100) == b"\xfd\x01hello"
        os.write(master, b"world")
        assert tr.recv(1.0) == b"world"
        assert tr.recv(0.05) == b""
        tr.close()
        with pytest.raises(ValueError, match="baud"):
            SerialTransport(os.ttyname(slave), 12345)
    finally:
        os.close(master)
        os.close(slave)
