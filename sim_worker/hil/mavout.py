"""MAVLink out: the bench's runs served as one well-behaved fixed-wing MAVLink vehicle a ground station can use.

Fed by `run_flight(..., on_frame=pub.on_frame)` (telemetry frames, 25 Hz by default) between
`start_run` and `end_run`. What a ground station (QGroundControl, Mission Planner, MAVProxy) gets:

- HEARTBEAT at 1 Hz of wall-clock time, also between runs (a service thread), and at once on a mode change
  (a fast-paced run changes mode between two wall-clock heartbeats): MAV_TYPE_FIXED_WING,
  MAV_AUTOPILOT_GENERIC, armed during a run and disarmed (MAV_STATE_STANDBY) once it ended; `custom_mode`
  from the table below, numbered like ArduPlane's modes so that ground stations which name fixed-wing
  custom modes (pymavlink/MAVProxy, Mission Planner) show a name:

  | uavsim state | custom_mode | shown as |
  |---|---|---|
  | launch phase | 13 | TAKEOFF |
  | climb, level, glide, terminal (mode nominal) | 10 | AUTO |
  | mode inertial (GPS rejected, dead reckoning) | 7 | CRUISE |
  | mode level_flight (wings level, fixed pitch) | 5 | FBWA |
  | mode imu_hold (surfaces held open loop) | 0 | MANUAL |
  | no run (between runs) | 16 | INITIALISING |

- streamed per frame (simulated time): ATTITUDE (yaw -pi..pi), GLOBAL_POSITION_INT, VFR_HUD, GPS_RAW_INT;
  each simulated second SYS_STATUS (battery "unknown") and MISSION_CURRENT (the item of the phase);
  SET_MESSAGE_INTERVAL / REQUEST_DATA_STREAM change these intervals (never faster than the frames, and never
  faster than 50 Hz of wall-clock time per message, so a fast-paced run is a time-lapse, not a flood);
- STATUSTEXT for run start/end, fault onsets/ends, mode and phase changes;
- the parameter protocol: the run's mission and execution settings as read-only parameters (a fixed list
  of names, `RUN_PARAMS`; PARAM_SET answers the unchanged value and a "write denied" text); MAVLink FTP
  requests get a NAK so ground stations fall back to PARAM_REQUEST_LIST at once;
- the mission protocol: the run's `MissionSpec` as mission items (`hil.mission_items`), download only;
- HOME_POSITION (the launch point) and AUTOPILOT_VERSION on request (and HOME_POSITION at each run start);
- a COMMAND_ACK for every COMMAND_LONG / COMMAND_INT: ACCEPTED for the requests above, DENIED for
  commands that would fly the vehicle (it is a simulation being watched), UNSUPPORTED otherwise.

Sent over UDP to each target and to every address that sent this port a datagram (a GCS "connecting" with
`udpout:WORKER:PORT`), each address once; every message is one datagram with its own sequence number.
`time_boot_ms` is the vehicle's clock: simulated time, continuing across runs (each run starts 1 s after the
previous one ended). Positions and velocities are the true state. Everything sent and received can go to
a `.tlog` (the constructor's, for the whole session, and `start_run(tlog_path=...)` per run).
"""

import contextlib
import math
import select
import socket
import struct
import threading
import time
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from pymavlink.dialects.v20 import common as mavlink

from sim_worker import __version__
from sim_worker.hil import protocol as p
from sim_worker.hil.mission_items import ITEM_OF_PHASE, encode_item, home_alt_msl_m, mission_items
from sim_worker.hil.tlog import TlogWriter
from sim_worker.hil.transport import parse_endpoint
from sim_worker.specs.common import FlightMode, Phase
from sim_worker.specs.run import RunSpec
from sim_worker.specs.telemetry import TelemetryFrame
from sim_worker.units import (
    DEGE7,
    M_TO_CM,
    M_TO_MM,
    RAD_TO_CDEG,
    RAD_TO_DEG,
    S_TO_MS,
    S_TO_US,
    wrap_2pi,
    wrap_pi,
)

MAV = mavlink
_SENSORS = (
    MAV.MAV_SYS_STATUS_SENSOR_3D_GYRO
    | MAV.MAV_SYS_STATUS_SENSOR_3D_ACCEL
    | MAV.MAV_SYS_STATUS_SENSOR_3D_MAG
    | MAV.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
    | MAV.MAV_SYS_STATUS_SENSOR_DIFFERENTIAL_PRESSURE
    | MAV.MAV_SYS_STATUS_SENSOR_GPS
)
_GPS_BIT = MAV.MAV_SYS_STATUS_SENSOR_GPS
_IMU_BITS = MAV.MAV_SYS_STATUS_SENSOR_3D_GYRO | MAV.MAV_SYS_STATUS_SENSOR_3D_ACCEL

# custom_mode (ArduPlane numbering, see the table above)
MODE_MANUAL, MODE_FBWA, MODE_CRUISE, MODE_AUTO, MODE_TAKEOFF, MODE_INITIALISING = 0, 5, 7, 10, 13, 16
CUSTOM_MODE_OF: dict[FlightMode, int] = {
    FlightMode.inertial: MODE_CRUISE,
    FlightMode.level_flight: MODE_FBWA,
    FlightMode.imu_hold: MODE_MANUAL,
}

# streamed messages and their default interval in simulated seconds (0: every frame)
STREAMS: dict[int, float] = {
    MAV.MAVLINK_MSG_ID_ATTITUDE: 0.0,
    MAV.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 0.0,
    MAV.MAVLINK_MSG_ID_VFR_HUD: 0.0,
    MAV.MAVLINK_MSG_ID_GPS_RAW_INT: 0.0,
    MAV.MAVLINK_MSG_ID_SYS_STATUS: 1.0,
    MAV.MAVLINK_MSG_ID_MISSION_CURRENT: 1.0,
}
# REQUEST_DATA_STREAM groups (ArduPilot's grouping)
_STREAM_GROUPS: dict[int, tuple[int, ...]] = {
    MAV.MAV_DATA_STREAM_ALL: tuple(STREAMS),
    MAV.MAV_DATA_STREAM_EXTENDED_STATUS: (
        MAV.MAVLINK_MSG_ID_SYS_STATUS,
        MAV.MAVLINK_MSG_ID_GPS_RAW_INT,
        MAV.MAVLINK_MSG_ID_MISSION_CURRENT,
    ),
    MAV.MAV_DATA_STREAM_POSITION: (MAV.MAVLINK_MSG_ID_GLOBAL_POSITION_INT,),
    MAV.MAV_DATA_STREAM_EXTRA1: (MAV.MAVLINK_MSG_ID_ATTITUDE,),
    MAV.MAV_DATA_STREAM_EXTRA2: (MAV.MAVLINK_MSG_ID_VFR_HUD,),
}
# commands that would change the vehicle: refused (DENIED), everything unknown is UNSUPPORTED
_CONTROL_COMMANDS = frozenset(
    {
        MAV.MAV_CMD_COMPONENT_ARM_DISARM,
        MAV.MAV_CMD_DO_SET_MODE,
        MAV.MAV_CMD_NAV_TAKEOFF,
        MAV.MAV_CMD_NAV_LAND,
        MAV.MAV_CMD_NAV_RETURN_TO_LAUNCH,
        MAV.MAV_CMD_MISSION_START,
        MAV.MAV_CMD_DO_SET_HOME,
        MAV.MAV_CMD_DO_REPOSITION,
        MAV.MAV_CMD_DO_CHANGE_SPEED,
        MAV.MAV_CMD_DO_SET_MISSION_CURRENT,
        MAV.MAV_CMD_PREFLIGHT_CALIBRATION,
        MAV.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN,
        MAV.MAV_CMD_PREFLIGHT_STORAGE,
        MAV.MAV_CMD_DO_FLIGHTTERMINATION,
        MAV.MAV_CMD_DO_MOTOR_TEST,
    }
)
CAPABILITIES = (
    MAV.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    | MAV.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    | MAV.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
)
FTP_NAK, FTP_ACK = 129, 128
FTP_ERR_UNKNOWN_COMMAND, FTP_ERR_FILE_NOT_FOUND = 7, 10
_FTP_OPENS = {3, 4, 6, 11, 14}  # ListDirectory, OpenFileRO, CreateFile, OpenFileWO, CalcFileCRC32
PEER_TIMEOUT_S = 30.0
MAX_STREAM_HZ = 50.0  # per streamed message, in wall-clock time
RUN_GAP_S = 1.0


def run_params(spec: RunSpec) -> list[tuple[str, float]]:
    """The run's read-only parameters: (name <= 16 chars, value), always the same names in the same order."""
    m, ex = spec.mission, spec.execution
    return [
        ("RUN_SEED_LO", float(spec.seed % (1 << 24))),  # float32 holds 24 bits exactly
        ("RUN_FAULTS", float(len(spec.faults))),
        ("EXE_FDM_HZ", ex.fdm_rate_hz),
        ("EXE_FC_HZ", ex.fc_rate_hz),
        ("MIS_LAUNCH_LAT", m.launch_lat_deg),
        ("MIS_LAUNCH_LON", m.launch_lon_deg),
        ("MIS_GROUND_ELEV", m.ground_elev_m),
        ("MIS_LAUNCH_HDG", m.launch_heading_deg),
        ("MIS_LAUNCH_SPD", m.launch_speed_mps),
        ("MIS_LAUNCH_PITCH", m.launch_pitch_deg),
        ("MIS_TARGET_N", m.target_north_m),
        ("MIS_TARGET_E", m.target_east_m),
        ("MIS_CRUISE_ALT", m.cruise_alt_agl_m),
        ("MIS_CLIMB_SPD", m.climb_speed_mps),
        ("MIS_CRUISE_SPD", m.cruise_speed_mps),
        ("MIS_GLIDE_SLOPE", m.glide_slope_deg),
        ("MIS_GLIDE_SPD", m.glide_speed_mps),
        ("MIS_TERM_ALT", m.terminal_alt_agl_m),
        ("MIS_MAX_TIME", m.max_duration_s),
    ]


def _addr(host: str, port: int) -> tuple[str, int]:
    """A destination in the form recvfrom reports it (IPv4 literal), so one address is one peer."""
    try:
        return socket.gethostbyname(host), port
    except OSError:
        return host, port


class MavlinkOut:
    """Serves the bench's runs as one fixed-wing MAVLink vehicle over UDP."""

    def __init__(
        self,
        targets: Iterable[str] = ("udp:127.0.0.1:14550",),
        *,
        bind: str = "udp:0.0.0.0:0",
        sysid: int = 1,
        tlog: TlogWriter | None = None,
        heartbeat_period_s: float = 1.0,
    ) -> None:
        self.targets: list[tuple[str, int]] = []
        for t in targets:
            ep = parse_endpoint(t)
            a = _addr(ep.host, ep.port)
            if a not in self.targets:
                self.targets.append(a)
        b = parse_endpoint(bind)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.sock.bind((b.host, b.port))
        self.sock.setblocking(False)
        self.sysid = sysid
        self.mav = p.new_mav(sysid, MAV.MAV_COMP_ID_AUTOPILOT1)
        self.tlog = tlog
        self.run_tlog: TlogWriter | None = None
        self.sent = 0
        self.peers: dict[tuple[str, int], float] = {}  # address -> wall time of its last datagram
        self._parsers: dict[tuple[str, int], Any] = {}
        self._lock = threading.RLock()
        self._heartbeat_period_s = heartbeat_period_s
        self._spec = RunSpec()
        self._params = run_params(self._spec)
        self._items = mission_items(self._spec.mission)
        self._run_id: str | None = None
        self._armed = False
        self._custom_mode = MODE_INITIALISING
        self._phase = Phase.launch
        self._clock_s = 0.0  # the vehicle's clock (time_boot_ms), simulated time across runs
        self._run_base_s = 0.0
        self._interval_s = dict(STREAMS)
        self._last_sent_s: dict[int, float] = {}
        self._last_wall_s: dict[int, float] = {}
        self._prev: dict[str, Any] | None = None
        self._last: dict[str, Any] | None = None
        self._text_id = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._service, name="mavlink-out", daemon=True)
        self._thread.start()

    @property
    def port(self) -> int:
        """The local UDP port (a GCS may send to it to be served too)."""
        return int(self.sock.getsockname()[1])

    @property
    def run_base_s(self) -> float:
        """The vehicle clock at the current run's t = 0 (time_boot_ms / 1000 - run_base_s = the run's time)."""
        return self._run_base_s

    # ------------------------------------------------------------------ runs
    def start_run(self, run_id: str, *, spec: RunSpec | None = None, tlog_path: str | Path | None = None) -> None:
        """A new run: armed, its parameters, mission and home; the clock continues."""
        with self._lock:
            self._close_run_tlog()
            if tlog_path is not None:
                self.run_tlog = TlogWriter(tlog_path)
            if spec is not None:
                self._spec = spec
                self._params = run_params(spec)
                self._items = mission_items(spec.mission)
            self._run_id = run_id
            self._run_base_s = self._clock_s + RUN_GAP_S
            self._clock_s = self._run_base_s
            self._prev = self._last = None
            self._last_sent_s.clear()
            self._last_wall_s.clear()
            self._armed = True
            self._phase = Phase.launch
            self._custom_mode = MODE_TAKEOFF
            self._send(
                [*self._text(f"run {run_id} started", MAV.MAV_SEVERITY_INFO), self._heartbeat(), self._home_position()]
            )

    def end_run(self, reason: str) -> None:
        """The run is over: a STATUSTEXT, then disarmed and standing by until the next run."""
        with self._lock:
            rid = self._run_id or "?"
            self._armed = False
            self._custom_mode = MODE_INITIALISING
            self._send([*self._text(f"run {rid} ended: {reason}", MAV.MAV_SEVERITY_NOTICE), self._heartbeat()])
            self._run_id = None
            self._close_run_tlog()

    def on_frame(self, frame: TelemetryFrame) -> None:
        """One telemetry frame -> the messages due at its simulated time."""
        f = frame.model_dump(mode="json")
        with self._lock:
            self._on_frame(f)

    def text(self, text: str, *, severity: int = MAV.MAV_SEVERITY_INFO) -> None:
        """A STATUSTEXT now."""
        with self._lock:
            self._send(self._text(text, severity))

    def close(self) -> None:
        """Stop the service thread, close the socket and the run's tlog."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
        with self._lock:
            self._close_run_tlog()
            with contextlib.suppress(OSError):
                self.sock.close()

    # ------------------------------------------------------------------ telemetry
    def _on_frame(self, f: dict[str, Any]) -> None:
        t = float(f["t_s"])
        self._clock_s = self._run_base_s + t
        ms = int(self._clock_s * S_TO_MS) & 0xFFFFFFFF
        prev = self._last
        msgs: list[Any] = []
        phase = Phase(f["phase"])
        mode = FlightMode(f["mode"])
        self._phase = phase
        custom = CUSTOM_MODE_OF.get(mode, MODE_TAKEOFF if phase is Phase.launch else MODE_AUTO)
        if custom != self._custom_mode:
            self._custom_mode = custom
            msgs.append(self._heartbeat())  # a mode change is announced at once (else on the 1 Hz heartbeat)
        if prev is not None:
            for fid in sorted(set(f["active_faults"]) - set(prev["active_faults"])):
                msgs.extend(self._text(f"fault onset: {fid}", MAV.MAV_SEVERITY_WARNING))
            for fid in sorted(set(prev["active_faults"]) - set(f["active_faults"])):
                msgs.extend(self._text(f"fault end: {fid}", MAV.MAV_SEVERITY_NOTICE))
            if f["mode"] != prev["mode"]:
                msgs.extend(self._text(f"mode: {f['mode']}", MAV.MAV_SEVERITY_WARNING))
            if f["phase"] != prev["phase"]:
                msgs.extend(self._text(f"phase: {f['phase']}", MAV.MAV_SEVERITY_INFO))
                msgs.append(self._mission_current())  # the next item, at once (as an autopilot does)
        self._last = {k: f[k] for k in ("active_faults", "mode", "phase")}
        self._prev = f
        for msg_id in self._interval_s:
            if self._due(msg_id, t):
                msgs.append(self._stream_message(msg_id, f, ms))
        self._send(msgs)

    def _due(self, msg_id: int, t: float) -> bool:
        """Due by simulated time, and never more often than the interval (at least 1/MAX_STREAM_HZ) of wall time:
        a run paced `fast` is shown as a time-lapse, not as a flood a ground station would drop."""
        iv = self._interval_s[msg_id]
        if iv < 0.0:
            return False
        last = self._last_sent_s.get(msg_id)
        if last is not None and t - last < iv - 1e-9:
            return False
        now = time.monotonic()
        last_wall = self._last_wall_s.get(msg_id)
        if last_wall is not None and now - last_wall < max(iv, 1.0 / MAX_STREAM_HZ):
            return False
        self._last_sent_s[msg_id] = t
        self._last_wall_s[msg_id] = now
        return True

    def _stream_message(self, msg_id: int, f: dict[str, Any], ms: int) -> Any:
        mav = self.mav
        yaw = float(f["yaw_rad"])
        lat = p._i(f["lat_deg"] * DEGE7, -p.INT32_MAX, p.INT32_MAX)
        lon = p._i(f["lon_deg"] * DEGE7, -p.INT32_MAX, p.INT32_MAX)
        alt_mm = p._i(f["alt_m"] * M_TO_MM, -p.INT32_MAX, p.INT32_MAX)
        vn = float(f.get("vn_mps", 0.0))
        ve = float(f.get("ve_mps", 0.0))
        vd = float(f.get("vd_mps", -float(f["climb_rate_mps"])))
        hdg_cdeg = p._i(wrap_2pi(yaw) * RAD_TO_CDEG, 0, 35999)
        if msg_id == MAV.MAVLINK_MSG_ID_ATTITUDE:
            return mav.attitude_encode(
                ms, f["roll_rad"], f["pitch_rad"], wrap_pi(yaw), f["p_radps"], f["q_radps"], f["r_radps"]
            )
        if msg_id == MAV.MAVLINK_MSG_ID_GLOBAL_POSITION_INT:
            return mav.global_position_int_encode(
                ms,
                lat,
                lon,
                alt_mm,
                p._i(f["alt_agl_m"] * M_TO_MM, -p.INT32_MAX, p.INT32_MAX),
                p._i(vn * M_TO_CM, -p.INT16_MAX, p.INT16_MAX),
                p._i(ve * M_TO_CM, -p.INT16_MAX, p.INT16_MAX),
                p._i(vd * M_TO_CM, -p.INT16_MAX, p.INT16_MAX),
                hdg_cdeg,
            )
        if msg_id == MAV.MAVLINK_MSG_ID_VFR_HUD:
            return mav.vfr_hud_encode(
                f["airspeed_mps"],
                f["groundspeed_mps"],
                p._i(wrap_2pi(yaw) * RAD_TO_DEG, 0, 359),
                p._i(f["throttle_norm"] * 100.0, 0, 100),
                f["alt_m"],
                f["climb_rate_mps"],
            )
        if msg_id == MAV.MAVLINK_MSG_ID_GPS_RAW_INT:
            cog = p._i(wrap_2pi(math.atan2(ve, vn)) * RAD_TO_CDEG, 0, 35999) if vn or ve else p.UINT16_MAX
            return mav.gps_raw_int_encode(
                int(self._clock_s * S_TO_US),
                int(f.get("gps_fix_type", 0)),
                lat,
                lon,
                alt_mm,
                p.UINT16_MAX,
                p.UINT16_MAX,
                p._i(f["groundspeed_mps"] * M_TO_CM, 0, p.UINT16_MAX - 1),
                cog,
                int(f.get("gps_satellites", 0)),
            )
        if msg_id == MAV.MAVLINK_MSG_ID_SYS_STATUS:
            health = _SENSORS
            if f.get("gps_fix_type", 0) < 3:
                health &= ~_GPS_BIT
            if f.get("mode") == FlightMode.imu_hold.value:
                health &= ~_IMU_BITS
            # battery: voltage UINT16_MAX, current -1, remaining -1 = unknown (the model reports none)
            return mav.sys_status_encode(_SENSORS, _SENSORS, health, 0, p.UINT16_MAX, -1, -1, 0, 0, 0, 0, 0, 0)
        if msg_id == MAV.MAVLINK_MSG_ID_MISSION_CURRENT:
            return self._mission_current()
        raise ValueError(f"not a streamed message: {msg_id}")

    def _mission_current(self) -> Any:
        seq = ITEM_OF_PHASE.get(self._phase, 0) if self._run_id is not None else 0
        return self.mav.mission_current_encode(seq, len(self._items))

    def _heartbeat(self) -> Any:
        base = MAV.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        if self._custom_mode in (MODE_AUTO, MODE_TAKEOFF):
            base |= MAV.MAV_MODE_FLAG_AUTO_ENABLED | MAV.MAV_MODE_FLAG_GUIDED_ENABLED
        if self._custom_mode != MODE_MANUAL:
            base |= MAV.MAV_MODE_FLAG_STABILIZE_ENABLED
        if self._armed:
            base |= MAV.MAV_MODE_FLAG_SAFETY_ARMED
        state = MAV.MAV_STATE_ACTIVE if self._armed else MAV.MAV_STATE_STANDBY
        return self.mav.heartbeat_encode(
            MAV.MAV_TYPE_FIXED_WING, MAV.MAV_AUTOPILOT_GENERIC, base, self._custom_mode, state
        )

    def _home_position(self) -> Any:
        m = self._spec.mission
        return self.mav.home_position_encode(
            round(m.launch_lat_deg * DEGE7),
            round(m.launch_lon_deg * DEGE7),
            round(home_alt_msl_m(m) * M_TO_MM),
            0.0,
            0.0,
            0.0,
            (1.0, 0.0, 0.0, 0.0),
            0.0,
            0.0,
            0.0,
        )

    def _autopilot_version(self) -> Any:
        parts = [int(x) if x.isdigit() else 0 for x in [*__version__.split("."), "0", "0"][:3]]
        major, minor, patch = parts
        sw = (major << 24) | (minor << 16) | (patch << 8) | 0xFF  # FIRMWARE_VERSION_TYPE_OFFICIAL
        return self.mav.autopilot_version_encode(
            CAPABILITIES, sw, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0, self.sysid
        )

    def _text(self, text: str, severity: int) -> list[Any]:
        self._text_id = self._text_id % 65535 + 1
        return p.encode_text(self.mav, text, text_id=self._text_id, severity=severity)

    # ------------------------------------------------------------------ wire
    def _destinations(self) -> list[tuple[str, int]]:
        out = list(self.targets)
        out.extend(a for a in self.peers if a not in self.targets)
        return out

    def _send(self, msgs: list[Any], to: tuple[str, int] | None = None) -> None:
        if not msgs:
            return
        mav = self.mav
        bufs = []
        for m in msgs:
            bufs.append(m.pack(mav))
            mav.seq = (mav.seq + 1) % 256  # pack() uses the sequence number, send() would advance it
        now = time.time()
        for log in (self.tlog, self.run_tlog):
            if log is not None:
                for b in bufs:
                    log.write(b, wall_time_s=now)
        dests = self._destinations()
        if to is not None and to not in dests:
            dests.append(to)
        for addr in dests:  # replies too go to every peer: one sequence of numbers that each peer sees whole
            for b in bufs:  # one message per datagram, as MAVLink over UDP expects
                with contextlib.suppress(OSError):
                    self.sock.sendto(b, addr)
        self.sent += len(msgs)

    def _close_run_tlog(self) -> None:
        if self.run_tlog is not None:
            self.run_tlog.close()
            self.run_tlog = None

    # ------------------------------------------------------------------ the service thread
    def _service(self) -> None:
        next_hb = 0.0
        while not self._stop.is_set():
            now = time.monotonic()
            if now >= next_hb:
                with self._lock:
                    self._send([self._heartbeat()])
                    cutoff = time.time() - PEER_TIMEOUT_S
                    for a in [a for a, seen in self.peers.items() if seen < cutoff]:
                        del self.peers[a]
                        self._parsers.pop(a, None)
                next_hb = now + self._heartbeat_period_s
            try:
                r, _, _ = select.select([self.sock], [], [], min(0.05, max(0.0, next_hb - now)))
            except (OSError, ValueError):
                return
            if r:
                self._receive()

    def _receive(self) -> None:
        for _ in range(64):
            try:
                data, addr = self.sock.recvfrom(65536)
            except (BlockingIOError, ConnectionRefusedError):
                return
            except OSError:
                return
            with self._lock:
                self.peers[addr] = time.time()
                parser = self._parsers.get(addr)
                if parser is None:
                    parser = self._parsers[addr] = mavlink.MAVLink(None)
                    parser.robust_parsing = True
                try:
                    msgs = parser.parse_buffer(data) or []
                except Exception:  # a malformed datagram from the network is dropped
                    continue
                for m in msgs:
                    if m.get_type() == "BAD_DATA":
                        continue
                    now = time.time()
                    for log in (self.tlog, self.run_tlog):
                        if log is not None:
                            log.write(bytes(m.get_msgbuf()), wall_time_s=now)
                    self._handle(m, addr)

    def _for_us(self, m: Any) -> bool:
        ts = getattr(m, "target_system", 0)
        return ts in (0, self.sysid)

    def _handle(self, m: Any, addr: tuple[str, int]) -> None:
        kind = m.get_type()
        if kind in ("HEARTBEAT", "RADIO_STATUS") or not self._for_us(m):
            return
        src = (m.get_srcSystem(), m.get_srcComponent())
        mav = self.mav
        if kind == "PARAM_REQUEST_LIST":
            self._send([self._param_value(i) for i in range(len(self._params))], addr)
        elif kind == "PARAM_REQUEST_READ":
            i = self._param_index(m)
            if i is not None:
                self._send([self._param_value(i)], addr)
        elif kind == "PARAM_SET":
            i = self._param_index(m)
            if i is not None:  # read-only: answer the unchanged value (unknown names: no answer, as ArduPilot)
                name = self._params[i][0]
                self._send([self._param_value(i), *self._text(f"Param write denied ({name}): read-only",
                                                               MAV.MAV_SEVERITY_WARNING)], addr)
        elif kind == "MISSION_REQUEST_LIST":
            n = len(self._items) if m.mission_type == MAV.MAV_MISSION_TYPE_MISSION else 0
            self._send([mav.mission_count_encode(src[0], src[1], n, m.mission_type)], addr)
        elif kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            self._send_item(m, src, addr, as_int=kind == "MISSION_REQUEST_INT")
        elif kind in ("MISSION_COUNT", "MISSION_CLEAR_ALL"):
            self._send([mav.mission_ack_encode(src[0], src[1], MAV.MAV_MISSION_DENIED, m.mission_type)], addr)
        elif kind == "MISSION_SET_CURRENT":
            self._send([self._mission_current()], addr)
        elif kind in ("COMMAND_LONG", "COMMAND_INT"):
            self._command(m, src, addr)
        elif kind == "REQUEST_DATA_STREAM":
            self._data_stream(m)
        elif kind == "FILE_TRANSFER_PROTOCOL":
            self._ftp_nak(m, src, addr)
        elif kind == "TIMESYNC" and m.tc1 == 0:
            self._send([mav.timesync_encode(time.monotonic_ns(), m.ts1)], addr)

    # parameters
    def _param_index(self, m: Any) -> int | None:
        idx = getattr(m, "param_index", -1)
        if m.get_type() == "PARAM_REQUEST_READ" and 0 <= idx < len(self._params):
            return int(idx)
        name = m.param_id if isinstance(m.param_id, str) else m.param_id.decode(errors="replace")
        name = name.split("\0", 1)[0]
        for i, (n, _) in enumerate(self._params):
            if n == name:
                return i
        return None

    def _param_value(self, i: int) -> Any:
        name, value = self._params[i]
        return self.mav.param_value_encode(
            name.encode(), float(value), MAV.MAV_PARAM_TYPE_REAL32, len(self._params), i
        )

    # mission
    def _send_item(self, m: Any, src: tuple[int, int], addr: tuple[str, int], *, as_int: bool) -> None:
        mav = self.mav
        if m.mission_type != MAV.MAV_MISSION_TYPE_MISSION or not 0 <= m.seq < len(self._items):
            self._send([mav.mission_ack_encode(src[0], src[1], MAV.MAV_MISSION_INVALID_SEQUENCE, m.mission_type)],
                       addr)
            return
        it = self._items[m.seq]
        current = self._run_id is not None and it.seq == ITEM_OF_PHASE.get(self._phase, -1)
        if as_int:
            self._send([encode_item(mav, it, target=src, current=current)], addr)
            return
        self._send(
            [
                mav.mission_item_encode(
                    src[0], src[1], it.seq, it.frame, it.command, int(current), 1,
                    it.param1, it.param2, it.param3, it.param4, it.lat_deg, it.lon_deg, it.alt_m,
                    MAV.MAV_MISSION_TYPE_MISSION,
                )
            ],
            addr,
        )

    # commands
    def _command(self, m: Any, src: tuple[int, int], addr: tuple[str, int]) -> None:
        cmd = int(m.command)
        result = MAV.MAV_RESULT_UNSUPPORTED
        extra: list[Any] = []
        if cmd == MAV.MAV_CMD_SET_MESSAGE_INTERVAL:
            result = self._set_interval(int(m.param1), float(m.param2))
        elif cmd == MAV.MAV_CMD_GET_MESSAGE_INTERVAL:
            msg_id = int(m.param1)
            extra.append(self.mav.message_interval_encode(msg_id, self._interval_us(msg_id)))
            result = MAV.MAV_RESULT_ACCEPTED
        elif cmd == MAV.MAV_CMD_REQUEST_MESSAGE:
            msg = self._requested(int(m.param1), int(m.param2))
            if msg is not None:
                extra.append(msg)
                result = MAV.MAV_RESULT_ACCEPTED
            else:
                result = MAV.MAV_RESULT_DENIED
        elif cmd == MAV.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
            extra.append(self._autopilot_version())
            result = MAV.MAV_RESULT_ACCEPTED
        elif cmd == MAV.MAV_CMD_GET_HOME_POSITION:
            extra.append(self._home_position())
            result = MAV.MAV_RESULT_ACCEPTED
        elif cmd in _CONTROL_COMMANDS:
            result = MAV.MAV_RESULT_DENIED
        ack = self.mav.command_ack_encode(cmd, result, 0, 0, src[0], src[1])
        self._send([ack, *extra], addr)

    def _requested(self, msg_id: int, param2: int) -> Any | None:
        if msg_id == MAV.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
            return self._autopilot_version()
        if msg_id == MAV.MAVLINK_MSG_ID_HOME_POSITION:
            return self._home_position()
        if msg_id == MAV.MAVLINK_MSG_ID_HEARTBEAT:
            return self._heartbeat()
        if msg_id == MAV.MAVLINK_MSG_ID_MESSAGE_INTERVAL:
            return self.mav.message_interval_encode(param2, self._interval_us(param2))
        if msg_id == MAV.MAVLINK_MSG_ID_MISSION_CURRENT:
            return self._mission_current()
        if msg_id in STREAMS and self._prev is not None:
            return self._stream_message(msg_id, self._prev, int(self._clock_s * S_TO_MS) & 0xFFFFFFFF)
        return None

    def _interval_us(self, msg_id: int) -> int:
        if msg_id == MAV.MAVLINK_MSG_ID_HEARTBEAT:
            return round(self._heartbeat_period_s * S_TO_US)
        iv = self._interval_s.get(msg_id)
        if iv is None:
            return 0  # not available
        return -1 if iv < 0.0 else round(iv * S_TO_US)

    def _set_interval(self, msg_id: int, interval_us: float) -> int:
        if msg_id == MAV.MAVLINK_MSG_ID_HEARTBEAT:
            if interval_us > 0:
                self._heartbeat_period_s = min(10.0, max(0.1, interval_us / S_TO_US))
            return MAV.MAV_RESULT_ACCEPTED
        if msg_id not in STREAMS or not math.isfinite(interval_us):
            return MAV.MAV_RESULT_DENIED
        if interval_us < 0:
            self._interval_s[msg_id] = -1.0
        elif interval_us == 0:
            self._interval_s[msg_id] = STREAMS[msg_id]
        else:
            self._interval_s[msg_id] = min(3600.0, interval_us / S_TO_US)
        return MAV.MAV_RESULT_ACCEPTED

    def _data_stream(self, m: Any) -> None:
        ids = _STREAM_GROUPS.get(int(m.req_stream_id), ())
        for msg_id in ids:
            if not m.start_stop or m.req_message_rate <= 0:
                self._interval_s[msg_id] = -1.0
            else:
                self._interval_s[msg_id] = 1.0 / m.req_message_rate

    def _ftp_nak(self, m: Any, src: tuple[int, int], addr: tuple[str, int]) -> None:
        """No file system here: NAK every MAVLink FTP request (ResetSessions is acknowledged)."""
        pl = bytes(m.payload)
        seq, session, opcode = struct.unpack_from("<HBB", pl)
        if opcode == 2:
            reply_op, size, data = FTP_ACK, 0, b""
        else:
            err = FTP_ERR_FILE_NOT_FOUND if opcode in _FTP_OPENS else FTP_ERR_UNKNOWN_COMMAND
            reply_op, size, data = FTP_NAK, 1, bytes([err])
        out = struct.pack("<HBBBBBBI", (seq + 1) % 65536, session, reply_op, size, opcode, 0, 0, 0) + data
        payload = list(out.ljust(251, b"\0"))
        self._send([self.mav.file_transfer_protocol_encode(0, src[0], src[1], payload)], addr)
