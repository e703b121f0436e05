"""The bench's MAVLink connection to ArduPilot: a ground-station client, polled from the link's frame loop.

ArduPilot SITL listens on TCP 5760 (SERIAL0, `tcp:0:wait`) and sends no physics frame until a client has
connected there; SERIAL1/2 (5762/5763) open only after that. So the bench connects to 5760 itself (it is what
lets SITL start), retrying until SITL is up and again after every reboot (the connection drops when ArduPilot
restarts). Nothing here blocks: `poll` connects when due, reads what arrived and keeps the vehicle's state
(heartbeat mode/armed, GPS fix, EKF flags, home, mission item, parameters, command results, texts); the
mission upload is a small state machine driven by ArduPilot's MISSION_REQUEST(_INT).
Messages are ArduPilot's dialect (`ardupilotmega`, for EKF_STATUS_REPORT).
"""

import socket
import time
from collections.abc import Sequence
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as apm

from sim_worker.hil.mission_items import MissionItem, encode_item
from sim_worker.hil.tlog import TlogWriter
from sim_worker.hil.transport import LinkClosed, SocketTransport, Transport, connect, parse_endpoint

GCS_SYSID, GCS_COMPID = 255, 190
# EKF_STATUS_REPORT flags a flight needs: attitude, horizontal velocity, absolute horizontal and vertical position
EKF_READY = (
    apm.EKF_ATTITUDE | apm.EKF_VELOCITY_HORIZ | apm.EKF_POS_HORIZ_ABS | apm.EKF_POS_VERT_ABS
)
ARDUPLANE_AUTO = 10
STREAM_HZ = 4.0
# messages the link needs, at 4 Hz of ArduPilot's (simulated) time
WANTED = (
    apm.MAVLINK_MSG_ID_GPS_RAW_INT,
    apm.MAVLINK_MSG_ID_EKF_STATUS_REPORT,
    apm.MAVLINK_MSG_ID_MISSION_CURRENT,
    apm.MAVLINK_MSG_ID_SYS_STATUS,
)


class ArduPilotMavlink:
    """One ground-station connection to ArduPilot, reconnected whenever it drops."""

    def __init__(self, endpoint: str, *, tlog: TlogWriter | None = None, retry_s: float = 0.5) -> None:
        self.endpoint = parse_endpoint(endpoint)
        self.mav = apm.MAVLink(None, srcSystem=GCS_SYSID, srcComponent=GCS_COMPID)
        self.mav.robust_parsing = True
        self.tlog = tlog
        self.retry_s = retry_s
        self.transport: Transport | None = None
        self.connections = 0
        self.last_error = ""
        self._next_try = 0.0
        self._next_hb = 0.0
        self.reset_vehicle()

    def reset_vehicle(self) -> None:
        """Forget what the vehicle reported (a new ArduPilot instance)."""
        self.target: tuple[int, int] | None = None
        self.heartbeat_wall: float | None = None
        self.armed = False
        self.custom_mode: int | None = None
        self.gps_fix = 0
        self.ekf_flags = 0
        self.home_set = False
        self.mission_current: int | None = None
        self.params: dict[str, float] = {}
        self.acks: dict[int, int] = {}
        self.texts: list[str] = []
        self._streams_requested = False
        self._upload: list[MissionItem] | None = None
        self.upload_state = ""  # "" | sending | accepted | failed: ...
        self._upload_sent = 0.0

    # ------------------------------------------------------------------ connection
    @property
    def connected(self) -> bool:
        """A TCP connection is up."""
        return self.transport is not None

    @property
    def ready(self) -> bool:
        """GPS 3D fix, the EKF's attitude/velocity/position solution, and home set."""
        return self.gps_fix >= 3 and (self.ekf_flags & EKF_READY) == EKF_READY and self.home_set

    def _try_connect(self) -> None:
        now = time.monotonic()
        if now < self._next_try:
            return
        self._next_try = now + self.retry_s
        ep = self.endpoint
        try:
            if ep.kind == "tcp":
                sock = socket.create_connection((ep.host, ep.port), timeout=0.2)
                self.transport = SocketTransport(sock)
            else:
                self.transport = connect(ep, timeout_s=0.2)
        except OSError as exc:
            self.last_error = str(exc)
            return
        self.connections += 1
        self.reset_vehicle()

    def drop(self) -> None:
        """Close the connection (it is retried at the next poll)."""
        if self.transport is not None:
            self.transport.close()
            self.transport = None

    def close(self) -> None:
        """Close for good."""
        self.drop()

    # ------------------------------------------------------------------ traffic
    def send(self, *msgs: Any) -> None:
        """Send messages (dropped while not connected)."""
        if self.transport is None:
            return
        bufs = []
        for m in msgs:
            bufs.append(m.pack(self.mav))
            self.mav.seq = (self.mav.seq + 1) % 256
        if self.tlog is not None:
            now = time.time()
            for b in bufs:
                self.tlog.write(b, wall_time_s=now)
        try:
            self.transport.send(b"".join(bufs))
        except LinkClosed as exc:
            self.last_error = str(exc)
            self.drop()

    def poll(self, timeout_s: float = 0.0) -> list[Any]:
        """Connect if due, read what arrived, update the vehicle state; the messages received."""
        if self.transport is None:
            self._try_connect()
            if self.transport is None:
                return []
        now = time.monotonic()
        if now >= self._next_hb:
            self._next_hb = now + 1.0
            self.send(self.mav.heartbeat_encode(apm.MAV_TYPE_GCS, apm.MAV_AUTOPILOT_INVALID, 0, 0, 0))
        try:
            data = self.transport.recv(timeout_s) if self.transport is not None else b""
        except LinkClosed as exc:
            self.last_error = str(exc)
            self.drop()
            return []
        if not data:
            self._upload_step()
            return []
        msgs = [m for m in (self.mav.parse_buffer(data) or []) if m.get_type() != "BAD_DATA"]
        if self.tlog is not None and msgs:
            wall = time.time()
            for m in msgs:
                self.tlog.write(bytes(m.get_msgbuf()), wall_time_s=wall)
        for m in msgs:
            self._track(m)
        self._upload_step()
        return msgs

    def _track(self, m: Any) -> None:
        kind = m.get_type()
        if kind == "HEARTBEAT":
            if m.type == apm.MAV_TYPE_GCS or m.autopilot == apm.MAV_AUTOPILOT_INVALID:
                return
            self.target = (m.get_srcSystem(), m.get_srcComponent())
            self.heartbeat_wall = time.time()
            self.armed = bool(m.base_mode & apm.MAV_MODE_FLAG_SAFETY_ARMED)
            self.custom_mode = int(m.custom_mode)
            if not self._streams_requested:
                self._request_streams()
        elif kind == "GPS_RAW_INT":
            self.gps_fix = int(m.fix_type)
        elif kind == "EKF_STATUS_REPORT":
            self.ekf_flags = int(m.flags)
        elif kind in ("HOME_POSITION", "GPS_GLOBAL_ORIGIN"):
            self.home_set = True
        elif kind == "MISSION_CURRENT":
            self.mission_current = int(m.seq)
        elif kind == "PARAM_VALUE":
            name = m.param_id if isinstance(m.param_id, str) else m.param_id.decode(errors="replace")
            self.params[name.split("\0", 1)[0]] = float(m.param_value)
        elif kind == "COMMAND_ACK":
            self.acks[int(m.command)] = int(m.result)
        elif kind == "STATUSTEXT":
            text = m.text if isinstance(m.text, str) else bytes(m.text).decode(errors="replace")
            self.texts.append(text.split("\0", 1)[0])
        elif kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST") and self._upload is not None:
            seq = int(m.seq)
            if 0 <= seq < len(self._upload) and self.target is not None:
                self.send(encode_item(self.mav, self._upload[seq], target=self.target, current=seq == 0))
                self._upload_sent = time.monotonic()
        elif kind == "MISSION_ACK" and self._upload is not None:
            if m.type == apm.MAV_MISSION_ACCEPTED:
                self.upload_state = "accepted"
            else:
                self.upload_state = f"failed: MISSION_ACK {m.type}"
            self._upload = None

    def _request_streams(self) -> None:
        if self.target is None:
            return
        self._streams_requested = True
        sysid, compid = self.target
        self.send(self.mav.request_data_stream_encode(sysid, compid, apm.MAV_DATA_STREAM_ALL, int(STREAM_HZ), 1))
        for msg_id in WANTED:
            self.command(apm.MAV_CMD_SET_MESSAGE_INTERVAL, float(msg_id), 1e6 / STREAM_HZ)
        self.command(apm.MAV_CMD_REQUEST_MESSAGE, float(apm.MAVLINK_MSG_ID_HOME_POSITION))

    # ------------------------------------------------------------------ requests
    def command(self, cmd: int, *params: float) -> None:
        """COMMAND_LONG to the autopilot (its result lands in `acks`)."""
        if self.target is None:
            return
        p = [*params, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0][:7]
        self.acks.pop(cmd, None)
        self.send(self.mav.command_long_encode(self.target[0], self.target[1], cmd, 0, *p))

    def set_mode(self, custom_mode: int) -> None:
        """Ask for an ArduPilot mode (MAV_CMD_DO_SET_MODE with a custom mode)."""
        self.command(apm.MAV_CMD_DO_SET_MODE, float(apm.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED), float(custom_mode))

    def arm(self) -> None:
        """Ask ArduPilot to arm (pre-arm checks apply)."""
        self.command(apm.MAV_CMD_COMPONENT_ARM_DISARM, 1.0)

    def reboot(self) -> None:
        """MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN: reboot the autopilot."""
        self.command(apm.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 1.0)

    def set_param(self, name: str, value: float) -> None:
        """PARAM_SET; ArduPilot answers PARAM_VALUE (`params[name]`), or nothing for a name it does not have."""
        if self.target is None:
            return
        self.params.pop(name, None)
        self.send(self.mav.param_set_encode(self.target[0], self.target[1], name.encode(), value,
                                            apm.MAV_PARAM_TYPE_REAL32))

    def request_param(self, name: str) -> None:
        """PARAM_REQUEST_READ by name."""
        if self.target is None:
            return
        self.send(self.mav.param_request_read_encode(self.target[0], self.target[1], name.encode(), -1))

    def upload_mission(self, items: Sequence[MissionItem]) -> None:
        """Start uploading a mission (MISSION_COUNT; ArduPilot requests each item; MISSION_ACK ends it)."""
        if self.target is None:
            return
        self._upload = list(items)
        self.upload_state = "sending"
        self._upload_sent = time.monotonic()
        self.send(self.mav.mission_count_encode(self.target[0], self.target[1], len(items),
                                                apm.MAV_MISSION_TYPE_MISSION))

    def _upload_step(self) -> None:
        if self._upload is not None and time.monotonic() - self._upload_sent > 2.0:
            self.upload_mission(self._upload)  # no request for 2 s: start over (the protocol's retry)
