"""A physics peer written to ArduPilot's published JSON-interface packet format flies a run against the worker."""

import json
import math
import socket
import threading

import numpy as np
import pytest
from hil_helpers import SHORT

from sim_worker.engine.run import run_flight
from sim_worker.fcc.packets import ActuatorCommand
from sim_worker.hil.ardupilot import ArduPilotJsonServer, parse_servo_packet, servo_packet
from sim_worker.hil.channels import ChannelMap
from sim_worker.specs.run import RunSpec

pytestmark = pytest.mark.timeout(120)
SERVO_FMT_16 = "<HHI16H"  # readme: uint16 magic, uint16 frame_rate, uint32 frame_count, uint16 pwm[16]


def test_servo_packet_layouts() -> None:
    import struct

    raw = struct.pack(SERVO_FMT_16, 18458, 400, 7, *range(1000, 1016))
    assert parse_servo_packet(raw) == (400, 7, tuple(range(1000, 1016)))
    raw32 = struct.pack("<HHI32H", 29569, 50, 9, *range(1100, 1132))
    assert parse_servo_packet(raw32) == (50, 9, tuple(range(1100, 1132)))
    assert servo_packet(400, 7, list(range(1000, 1016))) == raw
    assert parse_servo_packet(b"\x00" * 40) is None and parse_servo_packet(raw[:10]) is None


class ArduPilotLikePeer(threading.Thread):
    """Sends servo frames like ArduPilot SITL, waits for each JSON answer (lockstep), flies a wing leveler."""

    def __init__(self, port: int) -> None:
        super().__init__(daemon=True)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(2.0)
        self.dest = ("127.0.0.1", port)
        self.cmap = ChannelMap()
        self.states: list[dict] = []
        self.pwms: list[list[int]] = []
        self.raw_ok = True

    def run(self) -> None:
        frame = 0
        pwm = self.cmap.pwm_from(ActuatorCommand(throttle_norm=1.0))
        while True:
            self.sock.sendto(servo_packet(250, frame, pwm), self.dest)
            self.pwms.append(pwm)
            try:
                data, _ = self.sock.recvfrom(65536)
            except TimeoutError:
                return
            text = data.decode()
            self.raw_ok &= text.startswith("\n") and text.endswith("\n") and text.count("\n") == 2
            s = json.loads(text)
            self.states.append(s)
            roll, pitch, _ = s["attitude"]
            p, q, _ = s["imu"]["gyro"]
            aileron = 0.8 * (0.0 - roll) - 0.1 * p
            nose_up = 1.5 * (0.08 - pitch) - 0.2 * q
            cmd = ActuatorCommand(
                front_left_aileron_rad=aileron,
                front_right_aileron_rad=-aileron,
                left_ruddervator_rad=-nose_up,
                right_ruddervator_rad=-nose_up,
                throttle_norm=0.8,
            )
            pwm = self.cmap.pwm_from(cmd)
            frame += 1


def test_json_peer_completes_a_run() -> None:
    srv = ArduPilotJsonServer("udp:127.0.0.1:0", connect_timeout_s=5.0)
    peer = ArduPilotLikePeer(srv.port)
    peer.start()
    spec = RunSpec(id="ardupilot", mission=SHORT.model_copy(update={"max_duration_s": 30.0}))
    try:
        res = run_flight(spec, link=srv.link(spec))
    finally:
        srv.close()
    peer.join(timeout=5.0)
    assert res.end_reason in ("timeout", "impact")
    assert res.end_reason == "timeout"  # the wing leveler keeps it flying
    n_ticks = round(res.end_time_s * spec.execution.fc_rate_hz)
    assert abs(len(peer.states) - n_ticks) <= 1  # one answer per frame, lockstep
    assert peer.raw_ok
    s = peer.states[-1]
    assert set(s) >= {"timestamp", "imu", "position", "velocity", "attitude", "airspeed"}
    assert set(s["imu"]) == {"gyro", "accel_body"}
    ts = [st["timestamp"] for st in peer.states]
    assert np.allclose(np.diff(ts), 1.0 / spec.execution.fc_rate_hz)  # absolute physics time, s
    # the answer is the run's state, in the readme's units and frames
    i = len(peer.states) // 2
    st = peer.states[i]
    t = st["timestamp"]
    cols = res.columns
    k = int(np.argmin(np.abs(cols["t_s"] - t)))
    assert st["position"][0] == pytest.approx(cols["north_m"][k], abs=15.0)  # + GPS error, m NED
    assert -st["position"][2] == pytest.approx(cols["alt_agl_m"][k] - SHORT.launch_alt_agl_m, abs=15.0)
    assert st["velocity"][0] == pytest.approx(cols["vn_mps"][k], abs=1e-6)
    assert st["airspeed"] == pytest.approx(cols["airspeed_mps"][k], abs=3.0)
    assert st["imu"]["accel_body"][2] == pytest.approx(cols["imu_az_mps2"][k], abs=1e-9)
    assert math.hypot(*st["attitude"][:2]) < 1.0
    # the PWM the peer sent is what the servos were commanded
    assert np.allclose(cols["cmd_throttle_norm"][10:], 0.8, atol=2e-3)
