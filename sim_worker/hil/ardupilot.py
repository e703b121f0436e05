"""ArduPilot SITL's JSON physics interface (`--model JSON:<worker ip>`): the worker is the physics backend.

Rules (ArduPilot libraries/SITL/examples/JSON/readme.md):
- listen on UDP 9002, answer to the address and port the servo packet came from;
- servo packet, little endian: uint16 magic 18458, uint16 frame_rate, uint32 frame_count, uint16 pwm[16]
  (magic 29569: pwm[32], with SERVO_32_ENABLE=1);
- answer with one JSON object preceded and terminated by "\\n": `timestamp` (s, absolute physics time),
  `imu.gyro` (rad/s body), `imu.accel_body` (m/s² body), `position` (m NED from home), `velocity` (m/s NED),
  `attitude` (rad) or `quaternion`; optional `airspeed` (m/s);
- ArduPilot is lockstep: it waits for the answer before its next frame; a frame_count that goes back
  means ArduPilot restarted (the run's link is lost); a repeated frame_count is a resend (answered again).

What ArduPilot sees carries the faults: gyro/accel/attitude from the faulted SensorPacket, airspeed from
its differential pressure; position = true position + the GPS error of the last faulted fix (spoofing
offsets, noise; not applied without a fix), velocity true. What ArduPilot simulates itself follows the
faulted GPS packet through its SIM_* parameters (PARAM_SET over MAVLink, when `mavlink` is configured):
satellites -> SIM_GPS1_NUMSATS, no fix -> SIM_GPS1_ENABLE 0 (names configurable; 4.4 and older use
SIM_GPS_NUMSATS / SIM_GPS_DISABLE 1).
ArduPilot reports no mission phase: the phase is inferred from the true state with the built-in rules.
The engine's rate is the physics rate (`fc_rate_hz`); set ArduPilot's SIM_RATE_HZ to match.
"""

import json
import math
import socket
import struct
import time
from pathlib import Path
from typing import Any

from sim_worker.fcc.packets import ActuatorCommand, GpsPacket, SensorPacket
from sim_worker.hil.channels import ChannelMap
from sim_worker.hil.px4 import N_RECORDED, infer_phase
from sim_worker.hil.tlog import TlogWriter
from sim_worker.hil.transport import parse_endpoint
from sim_worker.sensors.truth import Truth
from sim_worker.specs.common import FlightMode, Phase
from sim_worker.specs.results import Event, EventKind
from sim_worker.specs.run import RunSpec
from sim_worker.units import HPA_TO_PA, ISA_R, ned_from_geodetic

MAGIC_16 = 18458
MAGIC_32 = 29569
SERVO_16 = struct.Struct("<HHI16H")
SERVO_32 = struct.Struct("<HHI32H")
_HEADER = struct.Struct("<HHI")


def parse_servo_packet(data: bytes) -> tuple[int, int, tuple[int, ...]] | None:
    """(frame_rate, frame_count, pwm) of an ArduPilot servo packet, None if it is not one."""
    if len(data) < _HEADER.size:
        return None
    magic = _HEADER.unpack_from(data)[0]
    fmt = SERVO_16 if magic == MAGIC_16 else SERVO_32 if magic == MAGIC_32 else None
    if fmt is None or len(data) < fmt.size:
        return None
    vals = fmt.unpack_from(data)
    return vals[1], vals[2], tuple(vals[3:])


def servo_packet(frame_rate: int, frame_count: int, pwm: "list[int] | tuple[int, ...]") -> bytes:
    """Build a servo packet (what ArduPilot sends; test peers use it)."""
    if len(pwm) <= 16:
        return SERVO_16.pack(MAGIC_16, frame_rate, frame_count, *list(pwm) + [0] * (16 - len(pwm)))
    return SERVO_32.pack(MAGIC_32, frame_rate, frame_count, *list(pwm) + [0] * (32 - len(pwm)))


def state_json(
    *,
    t_s: float,
    sensor: SensorPacket,
    north_m: float,
    east_m: float,
    down_m: float,
    vel_ned: tuple[float, float, float],
    airspeed_mps: float | None,
) -> bytes:
    """The physics answer, one compact JSON line between newlines."""
    obj: dict[str, Any] = {
        "timestamp": t_s,
        "imu": {
            "gyro": [sensor.xgyro_radps, sensor.ygyro_radps, sensor.zgyro_radps],
            "accel_body": [sensor.xacc_mps2, sensor.yacc_mps2, sensor.zacc_mps2],
        },
        "position": [north_m, east_m, down_m],
        "velocity": list(vel_ned),
        "attitude": [sensor.roll_rad, sensor.pitch_rad, sensor.yaw_rad],
    }
    if airspeed_mps is not None:
        obj["airspeed"] = airspeed_mps
    return ("\n" + json.dumps(obj, separators=(",", ":")) + "\n").encode()


class ArduPilotJsonServer:
    """The bench's UDP port for ArduPilot SITL; one link per run."""

    def __init__(
        self,
        endpoint: str = "udp:0.0.0.0:9002",
        *,
        channel_map: ChannelMap | None = None,
        link_timeout_s: float = 0.5,
        connect_timeout_s: float = 30.0,
        mavlink: str | None = None,
        gps_param_names: tuple[str, str] = ("SIM_GPS1_NUMSATS", "SIM_GPS1_ENABLE"),
    ) -> None:
        ep = parse_endpoint(endpoint)
        if ep.kind != "udp":
            raise ValueError(f"the ArduPilot JSON interface is UDP, got {endpoint}")
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.sock.bind((ep.host, ep.port))
        self.channel_map = channel_map or ChannelMap()
        self.link_timeout_s = link_timeout_s
        self.connect_timeout_s = connect_timeout_s
        self.mavlink_endpoint = mavlink
        self.gps_param_names = gps_param_names
        self.peer: tuple[str, int] | None = None
        self.last_rx = 0.0

    @property
    def port(self) -> int:
        """The bound UDP port."""
        return int(self.sock.getsockname()[1])

    @property
    def connected(self) -> bool:
        """ArduPilot sent a frame within the last second."""
        return self.peer is not None and time.monotonic() - self.last_rx < 1.0

    def recv(self, timeout_s: float) -> tuple[int, int, tuple[int, ...]] | None:
        """The next servo packet within the timeout (other datagrams are ignored)."""
        deadline = time.monotonic() + timeout_s
        while True:
            left = deadline - time.monotonic()
            if left <= 0.0:
                return None
            self.sock.settimeout(left)
            try:
                data, addr = self.sock.recvfrom(4096)
            except (TimeoutError, BlockingIOError):
                return None
            pkt = parse_servo_packet(data)
            if pkt is not None:
                self.peer = addr
                self.last_rx = time.monotonic()
                return pkt

    def send(self, data: bytes) -> None:
        """To the address the last frame came from."""
        if self.peer is not None:
            self.sock.sendto(data, self.peer)

    def link(self, spec: RunSpec, *, tlog_path: str | Path | None = None) -> "ArduPilotJsonLink":
        """The link of one run."""
        return ArduPilotJsonLink(server=self, spec=spec, tlog_path=tlog_path)

    def close(self) -> None:
        """Close the port."""
        self.sock.close()


class ArduPilotJsonLink:
    """One run's ArduPilot SITL as the flight computer."""

    def __init__(self, *, server: ArduPilotJsonServer, spec: RunSpec, tlog_path: str | Path | None = None) -> None:
        self.server = server
        self.spec = spec
        self.events: list[Event] = []
        self.frames = 0
        self.lost_at_s: float | None = None
        self._truth: Truth | None = None
        self._phase = Phase.launch
        self._frame_count: int | None = None
        self._gps_offset = (0.0, 0.0, 0.0)
        self._gps_state: tuple[int, bool] | None = None
        self._params: Any = None
        self._tlog = TlogWriter(tlog_path) if tlog_path is not None and server.mavlink_endpoint else None

    @property
    def phase(self) -> Phase:
        """Inferred from the true state (ArduPilot reports no mission phase)."""
        if self._truth is not None:
            self._phase = infer_phase(self.spec.mission, self._phase, self._truth)
        return self._phase

    @property
    def mode(self) -> FlightMode:
        """Nominal (ArduPilot's own modes are in its logs)."""
        return FlightMode.nominal

    def initialize(self, *, truth: Truth) -> None:
        """Wait for ArduPilot's first frame."""
        self._truth = truth
        pkt = self.server.recv(self.server.connect_timeout_s)
        if pkt is None:
            raise TimeoutError(
                f"no ArduPilot servo packet on UDP {self.server.port} within {self.server.connect_timeout_s:g} s"
            )
        self._frame_count = pkt[1]
        if self.server.mavlink_endpoint:
            self._open_params()

    def step(self, sensor: SensorPacket, gps: GpsPacket, cmd: ActuatorCommand) -> bool:
        """Answer the pending frame with this tick's state; the next frame's PWM is the command."""
        tr = self._truth
        if tr is None or self.lost_at_s is not None:
            return False
        t = sensor.time_s
        m = self.spec.mission
        if gps.updated and gps.fix_type >= 2 and gps.satellites_visible > 0:
            gn, ge = ned_from_geodetic(
                lat_deg=gps.lat_deg, lon_deg=gps.lon_deg, lat0_deg=m.launch_lat_deg, lon0_deg=m.launch_lon_deg
            )
            self._gps_offset = (gn - tr.north_m, ge - tr.east_m, tr.alt_msl_m - gps.alt_m)
        elif gps.updated:
            self._gps_offset = (0.0, 0.0, 0.0)
        if gps.updated:
            self._gps_params(gps)
        on, oe, od = self._gps_offset
        airspeed = None
        if sensor.diff_pressure_hpa > 0.0 and tr.temperature_k > 0.0:
            rho = tr.pressure_pa / (ISA_R * tr.temperature_k)
            airspeed = math.sqrt(2.0 * sensor.diff_pressure_hpa * HPA_TO_PA / rho)
        self.server.send(
            state_json(
                t_s=t,
                sensor=sensor,
                north_m=tr.north_m + on,
                east_m=tr.east_m + oe,
                down_m=-(tr.alt_msl_m - m.ground_elev_m - m.launch_alt_agl_m) + od,
                vel_ned=(tr.vn_mps, tr.ve_mps, tr.vd_mps),
                airspeed_mps=airspeed,
            )
        )
        deadline = time.monotonic() + self.server.link_timeout_s
        while True:
            pkt = self.server.recv(max(0.0, deadline - time.monotonic()))
            if pkt is None:
                return self._lose(t, f"no ArduPilot frame for {self.server.link_timeout_s:g} s")
            _, count, pwm = pkt
            if self._frame_count is not None and count < self._frame_count:
                return self._lose(t, "ArduPilot restarted (frame count went back)")
            if count == self._frame_count:
                continue  # a resend of the frame we answered
            self._frame_count = count
            break
        self.frames += 1
        self.server.channel_map.apply_pwm(pwm, cmd)
        cmd.time_s = t
        return True

    def recorded(self) -> tuple[float, ...]:
        """ArduPilot's estimates are not on this link."""
        return (math.nan,) * N_RECORDED

    def close(self) -> None:
        """Release the parameter connection."""
        if self._params is not None:
            self._params.close()
        if self._tlog is not None:
            self._tlog.close()

    def _lose(self, t_s: float, reason: str) -> bool:
        self.lost_at_s = t_s
        self.events.append(Event(t_s=round(t_s, 6), kind=EventKind.link, name="link_lost", reason=reason))
        return False

    # ------------------------------------------------------------------ SIM_* parameters over MAVLink
    def _open_params(self) -> None:
        from sim_worker.hil import protocol as p
        from sim_worker.hil.transport import MavStream, connect

        assert self.server.mavlink_endpoint is not None
        try:
            tr = connect(self.server.mavlink_endpoint, timeout_s=2.0)
        except OSError as exc:
            reason = f"not connected: {exc}"
            self.events.append(Event(t_s=0.0, kind=EventKind.link, name="ardupilot_mavlink", reason=reason))
            return
        self._params = _Params(MavStream(tr, p.new_mav(255, 190), tlog=self._tlog))

    def _gps_params(self, gps: GpsPacket) -> None:
        if self._params is None:
            return
        state = (int(gps.satellites_visible), gps.fix_type >= 2 and gps.satellites_visible > 0)
        if state == self._gps_state:
            return
        sats_name, enable_name = self.server.gps_param_names
        if self._gps_state is None or state[0] != self._gps_state[0]:
            self._params.set(sats_name, float(state[0]))
        if self._gps_state is None or state[1] != self._gps_state[1]:
            on = 1.0 if state[1] else 0.0
            self._params.set(enable_name, 1.0 - on if enable_name.endswith("DISABLE") else on)
        self._gps_state = state


class _Params:
    """PARAM_SET to ArduPilot (fire and forget; ArduPilot answers PARAM_VALUE, kept in the tlog)."""

    def __init__(self, stream: Any) -> None:
        self.stream = stream

    def set(self, name: str, value: float) -> None:
        from sim_worker.hil.protocol import MAV

        mav = self.stream.mav
        self.stream.send(mav.param_set_encode(1, 1, name.encode(), value, MAV.MAV_PARAM_TYPE_REAL32))
        self.stream.poll(0.0)

    def close(self) -> None:
        self.stream.transport.close()
