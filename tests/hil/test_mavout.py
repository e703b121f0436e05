"""MAVLink out: a pymavlink ground station sees a fixed-wing vehicle flying the run's recorded attitude."""

import socket
import threading

import numpy as np
import pytest
from hil_helpers import run_spec
from pymavlink import mavutil

from sim_worker.engine.run import run_flight
from sim_worker.hil.mavout import MavlinkOut
from sim_worker.hil.tlog import TlogWriter

pytestmark = pytest.mark.timeout(120)


def test_ground_station_sees_fixed_wing_with_recorded_attitude(tmp_path) -> None:
    gcs = mavutil.mavlink_connection("udpin:127.0.0.1:0", source_system=255, dialect="common")
    gcs.port.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)  # room for bursts on a loaded machine
    port = gcs.port.getsockname()[1]
    got: dict[str, list] = {}
    done = threading.Event()

    def listen() -> None:
        while not done.is_set():
            m = gcs.recv_match(blocking=True, timeout=0.2)
            if m is not None and m.get_type() != "BAD_DATA":
                got.setdefault(m.get_type(), []).append(m)

    th = threading.Thread(target=listen, daemon=True)
    th.start()
    pub = MavlinkOut([f"udp:127.0.0.1:{port}"], bind="udp:127.0.0.1:0", tlog=TlogWriter(tmp_path / "out.tlog"))
    spec = run_spec("servo.damage")
    pub.start_run(spec.id)
    res = run_flight(spec, on_frame=pub.on_frame, frame_rate_hz=10.0)
    pub.close()
    pub.tlog.close()  # type: ignore[union-attr]
    import time

    time.sleep(0.5)
    done.set()
    th.join(timeout=2.0)
    gcs.close()

    hb = got["HEARTBEAT"]
    assert hb and all(m.type == mavutil.mavlink.MAV_TYPE_FIXED_WING for m in hb)
    assert hb[0].base_mode & mavutil.mavlink.MAV_MODE_FLAG_SAFETY_ARMED
    for kind in ("ATTITUDE", "GLOBAL_POSITION_INT", "VFR_HUD", "GPS_RAW_INT", "SYS_STATUS", "STATUSTEXT"):
        assert got.get(kind), kind
    att = got["ATTITUDE"]
    assert len(att) > 100  # a lossless localhost stream: ~10 per simulated second
    t_rec = res.columns["t_s"]
    for name, field in (("roll_rad", "roll"), ("pitch_rad", "pitch"), ("yaw_rad", "yaw")):
        t = np.array([m.time_boot_ms / 1000.0 for m in att])
        sent = np.array([getattr(m, field) for m in att])
        rec = np.interp(t, t_rec, res.columns[name])
        err = np.abs(np.angle(np.exp(1j * (sent - rec))))
        assert err.max() < 2e-3, name  # float32 on the wire, and ms time stamps
    texts = [m.text for m in got["STATUSTEXT"]]
    assert "fault onset: servo.damage" in texts
    assert any(t.startswith("phase: level") for t in texts)
    gp = got["GLOBAL_POSITION_INT"][-5]
    i = int(np.searchsorted(t_rec, gp.time_boot_ms / 1000.0))
    assert abs(gp.lat / 1e7 - res.columns["lat_deg"][i]) < 1e-5
    # and the tlog holds what was sent, readable by mavutil
    log = mavutil.mavlink_connection(str(tmp_path / "out.tlog"), dialect="common")
    n = 0
    while (m := log.recv_match()) is not None:
        n += m.get_type() == "ATTITUDE"
    # UDP may drop datagrams when the machine is loaded: the ground station saw (nearly) all that was sent
    assert n >= len(att) >= 0.9 * n
