"""MAVLink out: a running run served as a standard MAVLink vehicle, so a ground station can watch it.

Fed by `run_flight(..., on_frame=pub.on_frame)` (telemetry frames, 25 Hz by default). Per frame: ATTITUDE,
GLOBAL_POSITION_INT, VFR_HUD, GPS_RAW_INT; each simulated second HEARTBEAT (MAV_TYPE_FIXED_WING,
armed) and SYS_STATUS; STATUSTEXT for every fault onset/end, mode change and phase change (as seen in the
frames' `active_faults`, `mode`, `phase`). `time_boot_ms` is the run's simulated time.

Sent over UDP to each target (QGroundControl / Mission Planner listen on 14550 by default) and to every
address that has sent this port a datagram (a GCS "connecting" with `udpout:WORKER:PORT`). Positions are
the true state (the frame carries no sensed GPS position); velocities are differenced between frames.
"""

import contextlib
import socket
from collections.abc import Iterable
from typing import Any

from sim_worker.hil import protocol as p
from sim_worker.hil.tlog import TlogWriter
from sim_worker.hil.transport import parse_endpoint
from sim_worker.specs.telemetry import TelemetryFrame
from sim_worker.units import DEGE7, M_TO_CM, M_TO_MM, RAD_TO_CDEG, RAD_TO_DEG, S_TO_MS, S_TO_US, wrap_2pi

MAV = p.MAV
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


class MavlinkOut:
    """Publishes a run's telemetry frames as a fixed-wing MAVLink vehicle over UDP."""

    def __init__(
        self,
        targets: Iterable[str] = ("udp:127.0.0.1:14550",),
        *,
        bind: str = "udp:0.0.0.0:0",
        sysid: int = 1,
        tlog: TlogWriter | None = None,
    ) -> None:
        self.targets = []
        for t in targets:
            ep = parse_endpoint(t)
            self.targets.append((ep.host, ep.port))
        b = parse_endpoint(bind)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.sock.bind((b.host, b.port))
        self.sock.setblocking(False)
        self.peers: set[tuple[str, int]] = set()
        self.mav = p.new_mav(sysid, MAV.MAV_COMP_ID_AUTOPILOT1)
        self.tlog = tlog
        self.sent = 0
        self._reset()

    @property
    def port(self) -> int:
        """The local UDP port (a GCS may send to it to be served too)."""
        return int(self.sock.getsockname()[1])

    def _reset(self) -> None:
        self._prev: dict[str, Any] | None = None
        self._next_hb_s = 0.0
        self._text_id = 0

    def start_run(self, run_id: str) -> None:
        """A new run: restart the vehicle's boot clock and change tracking."""
        self._reset()
        self.text(f"run {run_id} started", severity=MAV.MAV_SEVERITY_INFO)

    def on_frame(self, frame: TelemetryFrame) -> None:
        """One telemetry frame -> the vehicle's messages."""
        f = frame.model_dump(mode="json")
        mav = self.mav
        t = float(f["t_s"])
        ms = int(t * S_TO_MS) & 0xFFFFFFFF
        prev = self._prev
        msgs = []
        if t >= self._next_hb_s or prev is None:
            msgs.append(p.encode_heartbeat(mav, autopilot=True))
            health = _SENSORS
            if f.get("gps_fix_type", 0) < 3:
                health &= ~_GPS_BIT
            if f.get("mode") == "imu_hold":
                health &= ~_IMU_BITS
            msgs.append(mav.sys_status_encode(_SENSORS, _SENSORS, health, 0, 0, -1, -1, 0, 0, 0, 0, 0, 0))
            self._next_hb_s = t + 1.0
        if prev is not None:
            for fid in sorted(set(f["active_faults"]) - set(prev["active_faults"])):
                msgs.extend(self._text(f"fault onset: {fid}", MAV.MAV_SEVERITY_WARNING))
            for fid in sorted(set(prev["active_faults"]) - set(f["active_faults"])):
                msgs.extend(self._text(f"fault end: {fid}", MAV.MAV_SEVERITY_NOTICE))
            if f["mode"] != prev["mode"]:
                msgs.extend(self._text(f"mode: {f['mode']}", MAV.MAV_SEVERITY_WARNING))
            if f["phase"] != prev["phase"]:
                msgs.extend(self._text(f"phase: {f['phase']}", MAV.MAV_SEVERITY_INFO))
        dt = t - prev["t_s"] if prev is not None else 0.0
        if dt > 0.0 and prev is not None:
            vn = (f["north_m"] - prev["north_m"]) / dt
            ve = (f["east_m"] - prev["east_m"]) / dt
        else:
            vn = ve = 0.0
        vd = -float(f["climb_rate_mps"])
        lat = p._i(f["lat_deg"] * DEGE7, -p.INT32_MAX, p.INT32_MAX)
        lon = p._i(f["lon_deg"] * DEGE7, -p.INT32_MAX, p.INT32_MAX)
        alt_mm = p._i(f["alt_m"] * M_TO_MM, -p.INT32_MAX, p.INT32_MAX)
        yaw = wrap_2pi(float(f["yaw_rad"]))
        hdg_cdeg = p._i(yaw * RAD_TO_CDEG, 0, 35999)
        msgs.append(
            mav.attitude_encode(
                ms, f["roll_rad"], f["pitch_rad"], f["yaw_rad"], f["p_radps"], f["q_radps"], f["r_radps"]
            )
        )
        msgs.append(
            mav.global_position_int_encode(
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
        )
        msgs.append(
            mav.vfr_hud_encode(
                f["airspeed_mps"],
                f["groundspeed_mps"],
                p._i(yaw * RAD_TO_DEG, 0, 359),
                p._i(f["throttle_norm"] * 100.0, 0, 100),
                f["alt_m"],
                f["climb_rate_mps"],
            )
        )
        msgs.append(
            mav.gps_raw_int_encode(
                int(t * S_TO_US),
                int(f.get("gps_fix_type", 0)),
                lat,
                lon,
                alt_mm,
                p.UINT16_MAX,
                p.UINT16_MAX,
                p._i(f["groundspeed_mps"] * M_TO_CM, 0, p.UINT16_MAX - 1),
                hdg_cdeg,
                int(f.get("gps_satellites", 0)),
            )
        )
        self._send(msgs)
        self._prev = {k: f[k] for k in ("t_s", "north_m", "east_m", "active_faults", "mode", "phase")}

    def text(self, text: str, *, severity: int = MAV.MAV_SEVERITY_INFO) -> None:
        """A STATUSTEXT now (e.g. the run's end)."""
        self._send(self._text(text, severity))

    def _text(self, text: str, severity: int) -> list[Any]:
        self._text_id = self._text_id % 65535 + 1
        return p.encode_text(self.mav, text, text_id=self._text_id, severity=severity)

    def _send(self, msgs: list[Any]) -> None:
        self._poll_peers()
        bufs = [m.pack(self.mav) for m in msgs]
        if self.tlog is not None:
            for b in bufs:
                self.tlog.write(b)
        for addr in (*self.targets, *self.peers):
            for b in bufs:  # one message per datagram, as MAVLink over UDP expects
                with contextlib.suppress(OSError):
                    self.sock.sendto(b, addr)
        self.sent += len(msgs)

    def _poll_peers(self) -> None:
        for _ in range(16):
            try:
                _, addr = self.sock.recvfrom(4096)
            except (BlockingIOError, ConnectionRefusedError, OSError):
                return
            self.peers.add(addr)

    def close(self) -> None:
        """Close the socket."""
        with contextlib.suppress(OSError):
            self.sock.close()
