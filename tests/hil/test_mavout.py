"""MAVLink out as a ground station sees it: a pymavlink GCS, and a real MAVProxy process, on a running run."""

import math
import os
import re
import shutil
import socket
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hil_helpers import run_spec
from pymavlink import mavutil

from sim_worker.engine.run import run_flight
from sim_worker.hil.mavout import MODE_AUTO, MODE_INITIALISING, MODE_TAKEOFF, MavlinkOut, run_params
from sim_worker.hil.mission_items import mission_items
from sim_worker.hil.tlog import TlogWriter

pytestmark = pytest.mark.timeout(240)
MAV = mavutil.mavlink


class Gcs:
    """A pymavlink ground station collecting everything it receives (listening, or sending first)."""

    def __init__(self, url: str) -> None:
        self.conn = mavutil.mavlink_connection(url, source_system=255, dialect="common")
        self.conn.port.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)  # room for bursts
        self.got: list[Any] = []
        self._stop = threading.Event()
        self._th = threading.Thread(target=self._listen, daemon=True)
        self._th.start()

    def _listen(self) -> None:
        while not self._stop.is_set():
            m = self.conn.recv_match(blocking=True, timeout=0.1)
            if m is not None and m.get_type() != "BAD_DATA":
                self.got.append(m)

    def of(self, kind: str) -> list[Any]:
        return [m for m in list(self.got) if m.get_type() == kind]

    def wait(self, kind: str, n: int = 1, timeout_s: float = 20.0, since: int = 0, **fields: Any) -> list[Any]:
        """The first `n` messages of `kind` (matching `fields`) received after index `since`."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            ms = [m for m in list(self.got)[since:] if m.get_type() == kind
                  and all(getattr(m, k) == v for k, v in fields.items())]
            if len(ms) >= n:
                return ms
            time.sleep(0.02)
        raise AssertionError(f"no {n} x {kind} {fields} within {timeout_s} s")

    def close(self) -> None:
        self._stop.set()
        self._th.join(timeout=2.0)
        self.conn.close()


def _seq_ok(msgs: list[Any]) -> tuple[int, int]:
    """(lost, duplicated) from the vehicle's sequence numbers, in arrival order."""
    lost = dup = 0
    prev = None
    for m in msgs:
        if m.get_srcSystem() != 1:
            continue
        s = m.get_seq()
        if prev is not None:
            d = (s - prev) % 256
            if d == 0:
                dup += 1
            else:
                lost += d - 1
        prev = s
    return lost, dup


def test_a_pymavlink_gcs_gets_a_well_behaved_vehicle(tmp_path: Path) -> None:
    listening = Gcs("udpin:127.0.0.1:0")  # the documented set-up: the GCS listens on the target port
    port = listening.conn.port.getsockname()[1]
    pub = MavlinkOut([f"udp:127.0.0.1:{port}"], bind="udp:127.0.0.1:0", tlog=TlogWriter(tmp_path / "session.tlog"))
    connecting = Gcs(f"udpout:127.0.0.1:{pub.port}")  # a GCS that sends first (MAVProxy --master udpout:)
    spec = run_spec("servo.damage")
    try:
        connecting.conn.mav.heartbeat_send(MAV.MAV_TYPE_GCS, MAV.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        listening.wait("HEARTBEAT")
        listening.conn.mav.heartbeat_send(MAV.MAV_TYPE_GCS, MAV.MAV_AUTOPILOT_INVALID, 0, 0, 0)  # now a peer too
        hb0 = listening.wait("HEARTBEAT")[0]
        assert hb0.custom_mode == MODE_INITIALISING and not hb0.base_mode & MAV.MAV_MODE_FLAG_SAFETY_ARMED
        pub.start_run(spec.id, spec=spec, tlog_path=tmp_path / "run.out.tlog")
        g = listening.conn.mav
        # parameters: the run's, read-only
        mark = len(listening.got)
        g.param_request_list_send(1, 1)
        values = listening.wait("PARAM_VALUE", n=len(run_params(spec)), since=mark)
        assert {v.param_id: v.param_value for v in values} == pytest.approx(dict(run_params(spec)), rel=1e-6)
        assert {v.param_count for v in values} == {len(run_params(spec))}
        assert sorted(v.param_index for v in values) == list(range(len(values)))
        mark = len(listening.got)
        g.param_set_send(1, 1, b"MIS_CRUISE_ALT", 999.0, MAV.MAV_PARAM_TYPE_REAL32)
        echo = listening.wait("PARAM_VALUE", since=mark)[0]
        assert echo.param_id == "MIS_CRUISE_ALT" and echo.param_value == spec.mission.cruise_alt_agl_m
        assert any("write denied" in t.text for t in listening.wait("STATUSTEXT", since=mark))
        # the mission, as items
        mark = len(listening.got)
        g.mission_request_list_send(1, 1)
        count = listening.wait("MISSION_COUNT", since=mark)[0]
        items = mission_items(spec.mission)
        assert count.count == len(items) == 5
        got = []
        for i in range(count.count):
            mark = len(listening.got)
            g.mission_request_int_send(1, 1, i)
            got.append(listening.wait("MISSION_ITEM_INT", since=mark, seq=i)[0])
        g.mission_ack_send(1, 1, MAV.MAV_MISSION_ACCEPTED)
        assert [m.command for m in got] == [it.command for it in items]
        assert got[1].command == MAV.MAV_CMD_NAV_TAKEOFF and got[1].current == 1
        assert got[4].x == round(items[4].lat_deg * 1e7)
        # every command is acknowledged; requests answered
        for cmd, p1, result, reply in (
            (MAV.MAV_CMD_GET_HOME_POSITION, 0, MAV.MAV_RESULT_ACCEPTED, "HOME_POSITION"),
            (MAV.MAV_CMD_REQUEST_MESSAGE, MAV.MAVLINK_MSG_ID_AUTOPILOT_VERSION, MAV.MAV_RESULT_ACCEPTED,
             "AUTOPILOT_VERSION"),
            (MAV.MAV_CMD_SET_MESSAGE_INTERVAL, MAV.MAVLINK_MSG_ID_VFR_HUD, MAV.MAV_RESULT_ACCEPTED, None),
            (MAV.MAV_CMD_COMPONENT_ARM_DISARM, 0, MAV.MAV_RESULT_DENIED, None),
            (31000, 0, MAV.MAV_RESULT_UNSUPPORTED, None),
        ):
            mark = len(listening.got)
            p2 = 1e6 if cmd == MAV.MAV_CMD_SET_MESSAGE_INTERVAL else 0  # VFR_HUD once per simulated second
            g.command_long_send(1, 1, cmd, 0, p1, p2, 0, 0, 0, 0, 0)
            ack = listening.wait("COMMAND_ACK", since=mark, command=cmd)[0]
            assert ack.result == result and ack.target_system == 255, cmd
            if reply:
                listening.wait(reply, since=mark)
        home = listening.of("HOME_POSITION")[-1]
        assert home.latitude == round(spec.mission.launch_lat_deg * 1e7)
        av = listening.of("AUTOPILOT_VERSION")[-1]
        assert av.capabilities & MAV.MAV_PROTOCOL_CAPABILITY_MAVLINK2
        # MAVLink FTP: a NAK at once, so ground stations fall back to the parameter protocol
        mark = len(listening.got)
        g.file_transfer_protocol_send(0, 1, 1, list(struct.pack("<HBBBBBBI", 7, 0, 4, 0, 0, 0, 0, 0).ljust(251, b"\0")))
        nak = listening.wait("FILE_TRANSFER_PROTOCOL", since=mark)[0]
        seq, _, opcode, size, req = struct.unpack_from("<HBBBB", bytes(nak.payload))
        assert (seq, opcode, size, req) == (8, 129, 1, 4)
        # fly the run with the ground stations watching
        wall0 = time.monotonic()
        res = run_flight(spec, on_frame=pub.on_frame, frame_rate_hz=10.0)
        pub.end_run(res.end_reason)
        base = pub.run_base_s
        listening.wait("HEARTBEAT", custom_mode=MODE_INITIALISING, since=len(listening.got), timeout_s=5.0)
        wall = time.monotonic() - wall0
    finally:
        pub.close()
        pub.tlog.close()  # type: ignore[union-attr]
        time.sleep(0.3)
        listening.close()
        connecting.close()

    for gcs in (listening, connecting):  # each address served once: no loss, no duplicate
        lost, dup = _seq_ok(gcs.got)
        assert (lost, dup) == (0, 0), (lost, dup)
    hb = listening.of("HEARTBEAT")
    assert all(m.type == MAV.MAV_TYPE_FIXED_WING and m.autopilot == MAV.MAV_AUTOPILOT_GENERIC for m in hb)
    flying = [m for m in hb if m.base_mode & MAV.MAV_MODE_FLAG_SAFETY_ARMED]
    assert {m.custom_mode for m in flying} >= {MODE_TAKEOFF, MODE_AUTO}
    assert hb[-1].system_status == MAV.MAV_STATE_STANDBY and not hb[-1].base_mode & MAV.MAV_MODE_FLAG_SAFETY_ARMED
    assert len(hb) <= wall + 15  # wall-clock heartbeats (1 Hz), not simulated time
    att = listening.of("ATTITUDE")
    assert len(att) > 20  # at most 50 Hz of wall time each: a fast run is a time-lapse
    t_rec = res.columns["t_s"]
    t = np.array([m.time_boot_ms / 1000.0 - base for m in att])
    assert t.min() >= -1e-3 and (np.diff(t) > 0).all()
    for name, field in (("roll_rad", "roll"), ("pitch_rad", "pitch"), ("yaw_rad", "yaw")):
        sent = np.array([getattr(m, field) for m in att])
        rec = np.interp(t, t_rec, res.columns[name])
        assert np.abs(np.angle(np.exp(1j * (sent - rec)))).max() < 2e-3, name
    assert all(-math.pi <= m.yaw < math.pi for m in att)
    gp = listening.of("GLOBAL_POSITION_INT")
    first = gp[0]
    assert abs(first.vx / 100.0 - res.columns["vn_mps"][0]) < 0.02 and first.vx != 0  # true velocity from frame 1
    st = listening.of("SYS_STATUS")[-1]
    assert (st.voltage_battery, st.current_battery, st.battery_remaining) == (65535, -1, -1)
    hud = listening.of("VFR_HUD")
    assert np.diff([m.airspeed for m in hud]).size < 0.6 * len(att)  # VFR_HUD at the asked 1 s interval
    texts = [m.text for m in listening.of("STATUSTEXT")]
    assert texts.count("fault onset: servo.damage") == 1 and any(x.startswith("run ") and "ended" in x for x in texts)
    assert listening.of("MISSION_CURRENT") and max(m.seq for m in listening.of("MISSION_CURRENT")) >= 2
    # the tlog of the run holds both directions, readable by mavutil, with consecutive sequence numbers
    log = mavutil.mavlink_connection(str(tmp_path / "run.out.tlog"), dialect="common")
    kinds, ours = set(), []
    while (m := log.recv_match()) is not None:
        kinds.add(m.get_type())
        if m.get_srcSystem() == 1:
            ours.append(m)
    assert {"PARAM_REQUEST_LIST", "MISSION_ITEM_INT", "ATTITUDE", "COMMAND_ACK"} <= kinds
    assert _seq_ok(ours) == (0, 0)


def _mavproxy() -> str:
    found = Path(sys.executable).with_name("mavproxy.py")
    return str(found) if found.exists() else str(shutil.which("mavproxy.py"))


def test_mavproxy_watches_a_running_run(tmp_path: Path) -> None:
    """A real MAVProxy on the MAVLink-out target: detected once, parameters and mission, mode names, 0 % loss."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    pub = MavlinkOut([f"udp:127.0.0.1:{port}"], bind="udp:127.0.0.1:0")
    spec = run_spec("servo.damage", offset_s=0.0)
    # 8 s in real time: MAVProxy announces a mode at most every 2 s of wall time (launch 3 s, then AUTO)
    spec = spec.model_copy(
        update={
            "mission": spec.mission.model_copy(update={"max_duration_s": 8.0}),
            "execution": spec.execution.model_copy(update={"pacing": "realtime"}),
        }
    )
    pub.start_run(spec.id, spec=spec)
    proc = subprocess.Popen(
        [_mavproxy(), f"--master=udpin:127.0.0.1:{port}", f"--state-basedir={tmp_path}", "--streamrate=-1"],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=tmp_path,
        env={**os.environ, "HOME": str(tmp_path)},
    )
    out: list[str] = []
    reader = threading.Thread(target=lambda: out.extend(iter(proc.stdout.readline, "")), daemon=True)  # type: ignore[union-attr]
    reader.start()

    def wait_for(pattern: str, timeout_s: float = 60.0) -> str:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            for line in list(out):
                if re.search(pattern, line):
                    return line
            if proc.poll() is not None:
                break
            time.sleep(0.05)
        raise AssertionError(f"MAVProxy never printed {pattern!r}:\n{''.join(out)[-3000:]}")

    def say(cmd: str) -> None:
        assert proc.stdin is not None
        proc.stdin.write(cmd + "\n")
        proc.stdin.flush()

    try:
        wait_for(r"Detected vehicle 1:1")
        wait_for(rf"Received {len(run_params(spec))} parameters")  # fetched by MAVProxy on connect
        say("wp list")
        wait_for(r"Saved 5 waypoints")
        res = run_flight(spec, on_frame=pub.on_frame, frame_rate_hz=10.0)
        pub.end_run(res.end_reason)
        wait_for(r"DISARMED")
        time.sleep(1.5)
        n_before = len(out)
        say("link")
        link = wait_for(r"link \d+ OK .*% loss")
        assert len(out) >= n_before
    finally:
        pub.close()
        if proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(timeout=10)
    text = "".join(out)
    assert text.count("Detected vehicle") == 1
    m = re.search(r"\((\d+) packets, .*?, (\d+) lost, ([\d.]+)% loss", link)
    assert m is not None and int(m.group(1)) > 200 and int(m.group(2)) == 0 and float(m.group(3)) == 0.0, link
    assert "Mode TAKEOFF" in text and "Mode AUTO" in text and "Mode INITIALISING" in text  # mode names shown
    # MAVProxy's own telemetry log: every message once, in sequence
    log = mavutil.mavlink_connection(str(tmp_path / "mav.tlog"), dialect="common")
    msgs = []
    while (m2 := log.recv_match()) is not None:
        msgs.append(m2)
    assert len(msgs) > 100 and _seq_ok(msgs) == (0, 0)
