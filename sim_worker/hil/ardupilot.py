"""ArduPilot SITL's JSON physics interface (`--model JSON:<worker ip>`): the worker is ArduPilot's physics.

Wire rules (ArduPilot libraries/SITL/SIM_JSON.cpp and examples/JSON/readme.md):
- listen on UDP 9002, answer to the address and port the servo packet came from;
- servo packet, little endian: uint16 magic 18458, uint16 frame_rate, uint32 frame_count, uint16 pwm[16]
  (magic 29569: pwm[32], with SERVO_32_ENABLE=1);
- answer with one JSON object between newlines, compact (ArduPilot scans `[%f, %f, %f]` right after
  `"key":`): `timestamp` (s, physics time, must not go back: ArduPilot would log "Detected physics reset"
  and fly on), `imu.gyro` (rad/s body), `imu.accel_body` (m/s² body, specific force), `position` (m NED from
  home), `velocity` (m/s NED), `attitude` (rad, used by ArduPilot only for its simulated compass) and
  `airspeed` (m/s EAS, read by its SITL airspeed sensor);
- ArduPilot is lockstep: its frame_count goes up by one per answered frame; without an answer it sends the
  same frame_count again after about 1.1 s (100 ms polls), which is answered again; a frame_count that goes
  back (or frames from another address) is a new ArduPilot instance (a reboot or a restarted SITL).

Per run (`ArduPilotJsonLink`):
1. a fresh ArduPilot: `restart: reboot` sends MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN after a run has flown on
   the current instance, `restart: supervisor` starts the bench's SITL command for the run (`--home` = the
   mission's launch point); the link waits for the new instance's frames;
2. the launcher: until ArduPilot is armed in AUTO, every frame is answered with the aircraft at rest in the
   tube (launch attitude, zero velocity, gravity-only specific force), simulated time running. Over MAVLink
   (TCP 5760, retried until it connects) the bench waits for GPS fix, EKF solution and home, uploads the
   run's mission (`hil.mission_items`), sets AUTO and arms (`link.ardupilot.bench_does`; the operator does
   the rest by hand). Early-boot PWM (outputs <= 1000 µs) never reaches the servos: it comes before launch;
3. the tube stroke: `stroke_accel_mps2` along the tube up to the launch speed (ArduPlane's takeoff detection,
   TKOFF_THR_MINACC, needs that forward acceleration); it ends at the run's t = 0;
4. the run: each engine tick answers the pending frame with the FDM's state of that tick (position and
   velocity true, gyro and accel from the FDM each frame, airspeed EAS), the IMU/airspeed faults applied
   by the run's injector; the next frame's PWM is the servo command. GPS, baro and compass faults act through
   ArduPilot's own sensor simulation (`hil.ardupilot_params`: SIM_* parameters set and confirmed over
   MAVLink, back to nominal when they end). Phase is the mission item ArduPlane flies (MISSION_CURRENT);
   ArduPlane's texts, mode changes, EKF flags and mission progress are recorded as `fc_*` events.
"""

import json
import math
import socket
import struct
import time
from pathlib import Path
from typing import Any

from sim_worker.fcc.packets import (
    ACCEL_UPDATED,
    ATTITUDE_UPDATED,
    DIFF_PRESSURE_UPDATED,
    GYRO_UPDATED,
    ActuatorCommand,
    GpsPacket,
    SensorPacket,
)
from sim_worker.hil.ardupilot_mavlink import ARDUPLANE_AUTO, ArduPilotMavlink
from sim_worker.hil.ardupilot_params import desired_params, params_of
from sim_worker.hil.ardupilot_spec import ArduPilotSpec
from sim_worker.hil.channels import ChannelMap
from sim_worker.hil.mission_items import PHASE_OF_ITEM, home_alt_msl_m, mission_items
from sim_worker.hil.px4 import N_RECORDED, infer_phase
from sim_worker.hil.supervisor import SitlSupervisor
from sim_worker.hil.tlog import TlogWriter
from sim_worker.hil.transport import parse_endpoint
from sim_worker.sensors.config import SensorConfig
from sim_worker.sensors.truth import Truth
from sim_worker.specs.common import PHASE_CODE, FlightMode, Phase
from sim_worker.specs.results import Event, EventKind
from sim_worker.specs.run import RunSpec
from sim_worker.units import G0_MPS2, PA_TO_HPA, ias_mps_from_diff_pressure

MAGIC_16 = 18458
MAGIC_32 = 29569
SERVO_16 = struct.Struct("<HHI16H")
SERVO_32 = struct.Struct("<HHI32H")
_HEADER = struct.Struct("<HHI")
RESEND_PERIOD_S = 1.1  # SIM_JSON.cpp: no answer for 1 s of 100 ms polls -> the frame is sent again
DEFAULT_LINK_TIMEOUT_S = 3.0  # above the resend period: one lost datagram is answered, not a lost link
_IMU_BITS = GYRO_UPDATED | ACCEL_UPDATED | ATTITUDE_UPDATED | DIFF_PRESSURE_UPDATED
_RETRY_S = 2.0  # MAVLink requests (reboot, mode, arm, parameter reads) are repeated this often until they take


class FaultNotApplied(RuntimeError):
    """ArduPilot did not take a parameter a planned fault acts through."""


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
    gyro: "tuple[float, float, float] | list[float]",
    accel: "tuple[float, float, float] | list[float]",
    position_ned: "tuple[float, float, float] | list[float]",
    velocity_ned: "tuple[float, float, float] | list[float]",
    attitude: "tuple[float, float, float] | list[float]",
    airspeed_mps: float | None,
) -> bytes:
    """The physics answer, one compact JSON line between newlines."""
    obj: dict[str, Any] = {
        "timestamp": t_s,
        "imu": {"gyro": list(gyro), "accel_body": list(accel)},
        "position": list(position_ned),
        "velocity": list(velocity_ned),
        "attitude": list(attitude),
    }
    if airspeed_mps is not None:
        obj["airspeed"] = airspeed_mps
    return ("\n" + json.dumps(obj, separators=(",", ":")) + "\n").encode()


def body_from_ned(roll: float, pitch: float, yaw: float, v: tuple[float, float, float]) -> tuple[float, float, float]:
    """A NED vector in the body frame (ZYX Euler angles)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    n, e, d = v
    x = cp * cy * n + cp * sy * e - sp * d
    y = (sr * sp * cy - cr * sy) * n + (sr * sp * sy + cr * cy) * e + sr * cp * d
    z = (cr * sp * cy + sr * sy) * n + (cr * sp * sy - sr * cy) * e + cr * cp * d
    return x, y, z


def launcher_specific_force(
    roll: float, pitch: float, yaw: float, accel_ned: tuple[float, float, float] = (0.0, 0.0, 0.0)
) -> tuple[float, float, float]:
    """What an accelerometer reads in the tube: (acceleration - gravity) in the body frame."""
    an, ae, ad = accel_ned
    return body_from_ned(roll, pitch, yaw, (an, ae, ad - G0_MPS2))


class ArduPilotJsonServer:
    """The bench's UDP port for ArduPilot SITL (and its MAVLink connection, supervisor); one link per run."""

    def __init__(
        self,
        endpoint: str = "udp:0.0.0.0:9002",
        *,
        channel_map: ChannelMap | None = None,
        link_timeout_s: float = DEFAULT_LINK_TIMEOUT_S,
        connect_timeout_s: float = 30.0,
        ardupilot: ArduPilotSpec | None = None,
        sensor_config: SensorConfig | None = None,
    ) -> None:
        ep = parse_endpoint(endpoint)
        if ep.kind != "udp":
            raise ValueError(f"the ArduPilot JSON interface is UDP, got {endpoint}")
        if link_timeout_s <= RESEND_PERIOD_S:
            raise ValueError(
                f"link_timeout_s {link_timeout_s:g} s must exceed ArduPilot's {RESEND_PERIOD_S:g} s resend period"
            )
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.sock.bind((ep.host, ep.port))
        self.host = ep.host
        self.channel_map = channel_map or ChannelMap()
        self.link_timeout_s = link_timeout_s
        self.connect_timeout_s = connect_timeout_s
        self.cfg = ardupilot or ArduPilotSpec(mavlink=None, restart="none", bench_does=[])
        self.cfg.check()
        self.sensor_config = sensor_config or SensorConfig()
        self.mav = ArduPilotMavlink(self.cfg.mavlink) if self.cfg.mavlink else None
        self.supervisor = (
            SitlSupervisor(self.cfg.command, log_path=self.cfg.sitl_log, workdir=self.cfg.workdir)
            if self.cfg.restart == "supervisor"
            else None
        )
        self.peer: tuple[str, int] | None = None
        self.last_rx = 0.0
        self.frame_rate = 0
        self.answered_count: int | None = None
        self.pending: tuple[int, int, tuple[int, ...]] | None = None
        self.last_answer: bytes | None = None
        self.clock_s = 0.0  # physics time of the last answer (the instance's timestamp, never going back)
        self.instances = 0
        self.new_instance = False  # set when frames of a new ArduPilot instance start; the link clears it
        self.instance_used = False  # a run has flown on the current instance
        self.resends = 0
        self.nominal_params: dict[str, float] = {}  # SIM_* values before any fault touched them

    @property
    def port(self) -> int:
        """The bound UDP port."""
        return int(self.sock.getsockname()[1])

    @property
    def connected(self) -> bool:
        """ArduPilot sent a frame within the last two resend periods."""
        return self.peer is not None and time.monotonic() - self.last_rx < 2.0 * RESEND_PERIOD_S

    def link(self, spec: RunSpec, *, tlog_path: str | Path | None = None) -> "ArduPilotJsonLink":
        """The link of one run."""
        return ArduPilotJsonLink(server=self, spec=spec, tlog_path=tlog_path)

    def next_frame(self, timeout_s: float) -> tuple[int, int, tuple[int, ...]] | None:
        """The next new servo frame within the timeout; resends of the answered frame are answered here."""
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
            except OSError:
                return None
            pkt = parse_servo_packet(data)
            if pkt is None:
                continue
            rate, count, _ = pkt
            self.last_rx = time.monotonic()
            went_back = self.answered_count is not None and count < self.answered_count
            if self.peer is None or addr != self.peer or went_back:
                self.peer = addr
                self.answered_count = None
                self.last_answer = None
                self.clock_s = 0.0
                self.instances += 1
                self.new_instance = True
                self.instance_used = False
            elif count == self.answered_count:
                if self.last_answer is not None:
                    self.sock.sendto(self.last_answer, addr)  # ArduPilot resent: our answer was lost
                self.resends += 1
                continue
            elif self.pending is not None and count == self.pending[1]:
                continue  # a duplicate of the frame still waiting for its answer
            self.frame_rate = rate
            self.pending = pkt
            return pkt

    def answer(self, data: bytes, t_s: float) -> None:
        """Answer the pending frame (physics time `t_s`)."""
        if self.peer is None or self.pending is None:
            return
        self.sock.sendto(data, self.peer)
        self.last_answer = data
        self.answered_count = self.pending[1]
        self.pending = None
        self.clock_s = t_s

    def begin_run(self, spec: RunSpec) -> bool:
        """Before a run: start SITL for it (supervisor); True when a fresh instance is to be waited for."""
        if self.supervisor is None:
            return self.cfg.restart == "reboot" and self.instance_used
        m = spec.mission
        values = {
            "home": f"{m.launch_lat_deg:.7f},{m.launch_lon_deg:.7f},{home_alt_msl_m(m):.2f},{m.launch_heading_deg:g}",
            "defaults": ",".join(self.cfg.defaults),
            "json_host": "127.0.0.1" if self.host in ("0.0.0.0", "") else self.host,
            "json_port": str(self.port),
            "mavlink_port": str(parse_endpoint(self.cfg.mavlink).port) if self.cfg.mavlink else "5760",
        }
        if self.mav is not None:
            self.mav.drop()  # the new process listens afresh
        self.supervisor.start(values)
        self.peer = self.pending = self.answered_count = None  # the old process and its last frame are gone
        return True

    def close(self) -> None:
        """Stop SITL (supervisor), close MAVLink and the port."""
        if self.supervisor is not None:
            self.supervisor.close()
        if self.mav is not None:
            self.mav.close()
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
        self._injector: Any = None
        self._phase = Phase.launch
        self._pkt = SensorPacket()
        self._nogps = GpsPacket()
        self._t0 = 0.0
        self._dt = 1.0 / spec.execution.fc_rate_hz
        self._attitude0 = (0.0, 0.0, 0.0)
        self._gps_prefix = server.cfg.gps_prefix
        self._param_names = sorted({n for f in spec.faults for n in params_of(f.id, gps_prefix=self._gps_prefix)})
        self._params_set: dict[str, float] = {}
        self._params_pending: dict[str, tuple[float, float, int]] = {}  # name -> (value, wall sent, tries)
        self._params_t = -math.inf
        self._active_ids: tuple[str, ...] = ()
        self._ap_mode: int | None = None
        self._ap_armed: bool | None = None
        self._ekf: int | None = None
        self._mission_seq: int | None = None
        self._texts_seen = len(server.mav.texts) if server.mav is not None else 0  # earlier runs' are theirs
        self._tlog = TlogWriter(tlog_path) if tlog_path is not None and server.mav is not None else None
        if server.mav is not None:
            server.mav.tlog = self._tlog

    # ------------------------------------------------------------------ FlightComputerLink
    @property
    def phase(self) -> Phase:
        """The mission item ArduPlane flies (MISSION_CURRENT); inferred from the true state without MAVLink."""
        tr = self._truth
        if tr is None:
            return self._phase
        m = self.spec.mission
        if self._mission_seq is None:
            ph = infer_phase(m, self._phase, tr)
            if ph is not self._phase:
                self._set_phase(ph, tr.t_s, "inferred from the true state (no MISSION_CURRENT from ArduPilot)")
            return self._phase
        ph = PHASE_OF_ITEM.get(self._mission_seq, self._phase)
        if ph is Phase.climb and tr.t_s < m.launch_duration_s:
            ph = Phase.launch
        if PHASE_CODE[ph] > PHASE_CODE[self._phase]:
            self._set_phase(ph, tr.t_s, f"ArduPlane flies mission item {self._mission_seq}")
        return self._phase

    def _set_phase(self, ph: Phase, t_s: float, reason: str) -> None:
        self._phase = ph
        self.events.append(Event(t_s=round(t_s, 6), kind=EventKind.phase, name=ph.value, reason=reason))

    @property
    def mode(self) -> FlightMode:
        """Nominal: ArduPlane's own modes are recorded as `fc_mode` events."""
        return FlightMode.nominal

    def bind_injector(self, injector: Any) -> None:
        """The run's fault injector: its IMU/airspeed effects go into each frame, its GPS/baro/mag into SIM_*."""
        self._injector = injector

    def initialize(self, *, truth: Truth) -> None:
        """A fresh ArduPilot, at rest in the tube until armed in AUTO, then the tube stroke to t = 0."""
        srv = self.server
        self._truth = truth
        if self._param_names and srv.mav is None:
            raise ValueError(f"faults acting through {', '.join(self._param_names)} need link.ardupilot.mavlink")
        self._attitude0 = (truth.roll_rad, truth.pitch_rad, truth.yaw_rad)
        fresh = srv.begin_run(self.spec)
        wall0 = time.monotonic()
        Prelaunch(self, want_new_instance=fresh).run()
        rest_s = srv.clock_s
        self._stroke()
        self._t0 = srv.clock_s + self._dt
        srv.instance_used = True
        self.events.append(Event(t_s=0.0, kind=EventKind.phase, name=Phase.launch.value, reason="left the tube"))
        self.events.append(
            Event(
                t_s=0.0,
                kind=EventKind.fc_launch,
                name="launch",
                reason=f"ArduPilot armed in AUTO after {rest_s:.1f} s in the tube; stroke {self._t0 - rest_s:.2f} s",
                data={
                    "json_t0_s": self._t0,
                    "tube_s": rest_s,
                    "instance": srv.instances,
                    "wall_s": round(time.monotonic() - wall0, 3),
                },
            )
        )

    def step(self, sensor: SensorPacket, gps: GpsPacket, cmd: ActuatorCommand) -> bool:
        """Answer the pending frame with this tick's state; the next frame's PWM is the command."""
        tr = self._truth
        srv = self.server
        if tr is None or self.lost_at_s is not None:
            return False
        t = sensor.time_s
        srv.answer(self._frame_json(t), self._t0 + t)
        if srv.mav is not None:
            self._observe(srv.mav.poll(0.0), t)
            if self._param_names:
                self._drive_params(t)
        pkt = srv.next_frame(srv.link_timeout_s)
        if pkt is None:
            return self._lose(t, f"no ArduPilot frame for {srv.link_timeout_s:g} s")
        if srv.new_instance:
            return self._lose(t, "ArduPilot restarted during the run (frame count went back)")
        self.frames += 1
        srv.channel_map.apply_pwm(pkt[2], cmd)
        cmd.time_s = t
        return True

    def recorded(self) -> tuple[float, ...]:
        """ArduPilot's estimates are not on this link."""
        return (math.nan,) * N_RECORDED

    def close(self) -> None:
        """Parameters back to nominal (ArduPilot keeps PARAM_SET values across reboots); close the tlog."""
        mav = self.server.mav
        if mav is not None:
            for name, value in self._params_set.items():
                nominal = self.server.nominal_params.get(name)
                if nominal is not None and value != nominal:
                    mav.set_param(name, nominal)
            mav.tlog = None
        if self._tlog is not None:
            self._tlog.close()

    # ------------------------------------------------------------------ frames
    def _frame_json(self, t: float) -> bytes:
        tr = self._truth
        assert tr is not None
        p = self._pkt
        if t <= 0.0:  # before the first FDM step its accelerations are not computed yet: the tube's state
            p.xgyro_radps = p.ygyro_radps = p.zgyro_radps = 0.0
            p.xacc_mps2, p.yacc_mps2, p.zacc_mps2 = launcher_specific_force(*self._attitude0)
        else:
            p.xgyro_radps, p.ygyro_radps, p.zgyro_radps = tr.p_radps, tr.q_radps, tr.r_radps
            p.xacc_mps2, p.yacc_mps2, p.zacc_mps2 = tr.ax_mps2, tr.ay_mps2, tr.az_mps2
        p.roll_rad, p.pitch_rad, p.yaw_rad = tr.roll_rad, tr.pitch_rad, tr.yaw_rad
        p.diff_pressure_hpa = tr.qbar_pa * PA_TO_HPA
        p.fields_updated = _IMU_BITS
        p.time_s = t
        inj = self._injector
        if inj is not None and inj.sensor_active:
            inj.apply_sensors(p, self._nogps)
        m = self.spec.mission
        return state_json(
            t_s=self._t0 + t,
            gyro=(p.xgyro_radps, p.ygyro_radps, p.zgyro_radps),
            accel=(p.xacc_mps2, p.yacc_mps2, p.zacc_mps2),
            position_ned=(tr.north_m, tr.east_m, -(tr.alt_msl_m - home_alt_msl_m(m))),
            velocity_ned=(tr.vn_mps, tr.ve_mps, tr.vd_mps),
            attitude=(p.roll_rad, p.pitch_rad, p.yaw_rad),
            airspeed_mps=max(0.0, ias_mps_from_diff_pressure(p.diff_pressure_hpa)),  # EAS: sqrt(2 qbar / rho0)
        )

    def rest_json(self, t_s: float, *, along_m: float = 0.0, speed_mps: float = 0.0, accel_mps2: float = 0.0) -> bytes:
        """The aircraft in the tube, `along_m` from the breech (at rest: 0), moving at `speed_mps` along it."""
        tr = self._truth
        assert tr is not None
        roll, pitch, yaw = self._attitude0
        v0 = math.sqrt(tr.vn_mps**2 + tr.ve_mps**2 + tr.vd_mps**2)
        u = (tr.vn_mps / v0, tr.ve_mps / v0, tr.vd_mps / v0) if v0 > 0.0 else (1.0, 0.0, 0.0)
        stroke = v0 * v0 / (2.0 * self.server.cfg.stroke_accel_mps2)
        back = stroke - along_m  # distance still to travel to the muzzle (the run's launch point)
        m = self.spec.mission
        pos = (
            tr.north_m - u[0] * back,
            tr.east_m - u[1] * back,
            -(tr.alt_msl_m - home_alt_msl_m(m)) - u[2] * back,
        )
        acc = (u[0] * accel_mps2, u[1] * accel_mps2, u[2] * accel_mps2)
        return state_json(
            t_s=t_s,
            gyro=(0.0, 0.0, 0.0),
            accel=launcher_specific_force(roll, pitch, yaw, acc),
            position_ned=pos,
            velocity_ned=(u[0] * speed_mps, u[1] * speed_mps, u[2] * speed_mps),
            attitude=self._attitude0,
            airspeed_mps=speed_mps,
        )

    def _stroke(self) -> None:
        """The tube's push: constant acceleration along the tube from rest to the launch speed."""
        srv = self.server
        tr = self._truth
        assert tr is not None
        a = srv.cfg.stroke_accel_mps2
        v0 = math.sqrt(tr.vn_mps**2 + tr.ve_mps**2 + tr.vd_mps**2)
        n = max(1, math.ceil(v0 / a / self._dt))
        for k in range(1, n + 1):
            tau = min(k * self._dt, v0 / a)
            srv.answer(
                self.rest_json(srv.clock_s + self._dt, along_m=0.5 * a * tau * tau, speed_mps=a * tau, accel_mps2=a),
                srv.clock_s + self._dt,
            )
            if srv.next_frame(srv.link_timeout_s) is None:
                raise ConnectionError(f"ArduPilot sent no frame for {srv.link_timeout_s:g} s during the launch")
            if srv.new_instance:
                raise ConnectionError("ArduPilot restarted during the launch")

    # ------------------------------------------------------------------ MAVLink side
    def _observe(self, msgs: list[Any], t: float, *, before_launch: bool = False) -> None:
        """ArduPilot's own view as events: texts, mode, arming, EKF flags, mission progress."""
        mav = self.server.mav
        if mav is None:
            return
        data = {"before_launch": True} if before_launch else {}
        ts = round(t, 6)
        if self._texts_seen > len(mav.texts):
            self._texts_seen = 0  # reconnected: a new ArduPilot's texts
        while self._texts_seen < len(mav.texts):
            text = mav.texts[self._texts_seen]
            self._texts_seen += 1
            self.events.append(Event(t_s=ts, kind=EventKind.fc_text, name="statustext", reason=text, data=dict(data)))
        if mav.custom_mode is not None and mav.custom_mode != self._ap_mode:
            from pymavlink import mavutil

            self._ap_mode = mav.custom_mode
            name = mavutil.mode_mapping_apm.get(mav.custom_mode, f"MODE{mav.custom_mode}")
            self.events.append(Event(t_s=ts, kind=EventKind.fc_mode, name=name, data=dict(data)))
        if mav.heartbeat_wall is not None and mav.armed != self._ap_armed:
            self._ap_armed = mav.armed
            self.events.append(
                Event(t_s=ts, kind=EventKind.fc_arming, name="armed" if mav.armed else "disarmed", data=dict(data))
            )
        if mav.ekf_flags and mav.ekf_flags != self._ekf:
            self._ekf = mav.ekf_flags
            self.events.append(
                Event(t_s=ts, kind=EventKind.fc_ekf, name="ekf_flags", reason=f"0x{mav.ekf_flags:04x}", data=dict(data))
            )
        if not before_launch and mav.mission_current is not None and mav.mission_current != self._mission_seq:
            self._mission_seq = mav.mission_current
            self.events.append(Event(t_s=ts, kind=EventKind.fc_mission, name=f"item {mav.mission_current}"))

    def _drive_params(self, t: float) -> None:
        """SIM_* parameters at the values the active faults call for; confirmed by ArduPilot's PARAM_VALUE."""
        mav = self.server.mav
        inj = self._injector
        assert mav is not None
        active = inj.active_faults() if inj is not None else []
        ids = tuple(f.id for f, _ in active)
        if ids != self._active_ids or t - self._params_t >= 0.2:  # ramps at 5 Hz, onsets and ends at once
            self._active_ids = ids
            self._params_t = t
            want = desired_params(
                active,
                t_s=t,
                nominal={n: self.server.nominal_params[n] for n in self._param_names},
                config=self.server.sensor_config,
                gps_prefix=self._gps_prefix,
            )
            for name, value in want.items():
                if self._params_set.get(name, self.server.nominal_params[name]) != value:
                    mav.set_param(name, value)
                    self._params_set[name] = value
                    self._params_pending[name] = (value, time.monotonic(), 1)
        now = time.monotonic()
        for name, (value, sent, tries) in list(self._params_pending.items()):
            got = mav.params.get(name)
            if got is not None and math.isclose(got, value, rel_tol=1e-6, abs_tol=1e-6):
                del self._params_pending[name]
                self.events.append(Event(t_s=round(t, 6), kind=EventKind.fc_param, name=name, reason=f"{value:g}"))
            elif now - sent > self.server.cfg.param_timeout_s:
                if tries >= 3:
                    faults = ", ".join(ids) or "fault end"
                    raise FaultNotApplied(
                        f"ArduPilot did not confirm {name} = {value:g} ({faults}, t = {t:.2f} s): "
                        f"no PARAM_VALUE after {tries} PARAM_SET"
                    )
                mav.set_param(name, value)
                self._params_pending[name] = (value, now, tries + 1)

    def _lose(self, t_s: float, reason: str) -> bool:
        self.lost_at_s = t_s
        lost = Event(t_s=round(t_s, 6), kind=EventKind.link, name="link_lost", reason=reason)
        lost.data["wall_time"] = time.time()
        self.events.append(lost)
        return False


class Prelaunch:
    """The launcher stage of a run: frames answered at rest while ArduPilot boots, is set up and armed.

    Stages: restart (waiting for a fresh instance) or boot -> params (read the SIM_* values the run's faults
    need, put back a previous run's leftovers) -> ready (GPS fix, EKF, home) -> mission -> armed (AUTO, armed)
    -> launch. Without MAVLink the run launches at the first frame.
    """

    def __init__(self, link: ArduPilotJsonLink, *, want_new_instance: bool) -> None:
        self.link = link
        self.srv = link.server
        self.cfg = link.server.cfg
        self.stage = "restart" if want_new_instance else "boot"
        self.stage_wall = time.monotonic()
        self.next_try = 0.0
        self.mission_sent = False
        self.rebooted = want_new_instance
        self.last_text = ""

    def run(self) -> None:
        """Answer frames until ArduPilot is armed in AUTO."""
        srv, link = self.srv, self.link
        first = "launch" if self.srv.mav is None else "params"
        while True:
            pkt = srv.pending if srv.pending is not None else srv.next_frame(0.1)
            mav = srv.mav
            if mav is not None:
                link._observe(mav.poll(0.0), 0.0, before_launch=True)
                if mav.texts:
                    self.last_text = mav.texts[-1]
            if pkt is None:
                self._check_timeout(frames=False)
                continue
            if srv.new_instance:  # a fresh ArduPilot (or one that restarted during the set-up): start over
                srv.new_instance = False
                self.mission_sent = False
                self._to(first)
            elif self.stage == "boot":
                self._to(first)
            srv.answer(link.rest_json(srv.clock_s + link._dt), srv.clock_s + link._dt)
            if self._advance():
                return
            self._check_timeout(frames=True)

    def _to(self, stage: str) -> None:
        self.stage = stage
        self.stage_wall = time.monotonic()
        self.next_try = 0.0

    def _due(self) -> bool:
        now = time.monotonic()
        if now >= self.next_try:
            self.next_try = now + _RETRY_S
            return True
        return False

    def _advance(self) -> bool:
        """One step of the set-up; True when the run may launch."""
        srv, cfg, mav = self.srv, self.cfg, self.srv.mav
        if self.stage == "launch" or mav is None:
            return True
        if self.stage == "restart":
            if cfg.restart == "reboot" and mav.target is not None and self._due():
                mav.reboot()
            return False
        if self.stage == "params":
            if mav.target is None:
                return False
            if cfg.restart == "reboot" and mav.armed and not self.rebooted:
                self.rebooted = True  # still armed from an earlier flight: a fresh one first
                self._to("restart")
                return False
            names = sorted(set(self.link._param_names) | set(srv.nominal_params))  # this run's and earlier runs'
            missing = [n for n in names if n not in mav.params]
            if missing:
                if self._due():
                    for n in missing:
                        mav.request_param(n)
                return False
            for n in names:
                nominal = srv.nominal_params.setdefault(n, mav.params[n])
                if mav.params[n] != nominal:
                    mav.set_param(n, nominal)  # a previous run's fault value survived the reboot
            self._to("ready")
        if self.stage == "ready":
            if "wait_ready" in cfg.bench_does and not mav.ready:
                return False
            self._to("mission")
        if self.stage == "mission":
            if "mission" in cfg.bench_does:
                if mav.upload_state.startswith("failed"):
                    raise RuntimeError(f"ArduPilot refused the mission: {mav.upload_state}")
                if not self.mission_sent:
                    mav.upload_mission(mission_items(self.link.spec.mission))
                    self.mission_sent = True
                if mav.upload_state != "accepted":
                    return False
            self._to("armed")
        if self.stage == "armed":
            if mav.armed and mav.custom_mode == ARDUPLANE_AUTO:
                self._to("launch")
                return True
            if self._due():
                if "mode" in cfg.bench_does and mav.custom_mode != ARDUPLANE_AUTO:
                    mav.set_mode(ARDUPLANE_AUTO)
                if "arm" in cfg.bench_does and not mav.armed:
                    mav.arm()
        return False

    def _check_timeout(self, *, frames: bool) -> None:
        srv, cfg, mav = self.srv, self.cfg, self.srv.mav
        waited = time.monotonic() - self.stage_wall
        how = f"last MAVLink error: {mav.last_error or 'none'}" if mav is not None else "no MAVLink configured"
        if self.stage in ("restart", "boot"):
            if waited > srv.connect_timeout_s:
                what = "a restarted ArduPilot" if self.stage == "restart" else "ArduPilot"
                raise TimeoutError(
                    f"no frame from {what} on UDP {srv.port} within {srv.connect_timeout_s:g} s "
                    f"(SITL started with --model JSON:<this host>, MAVLink {cfg.mavlink or '-'} reachable? {how})"
                )
            return
        if not frames and waited > srv.connect_timeout_s:
            raise TimeoutError(f"ArduPilot stopped sending frames on UDP {srv.port} ({how})")
        if mav is None:
            return
        if mav.target is None:
            if waited > srv.connect_timeout_s:
                raise TimeoutError(f"no HEARTBEAT from ArduPilot on {cfg.mavlink} within {srv.connect_timeout_s:g} s")
            return
        missing = [n for n in sorted(set(self.link._param_names) | set(srv.nominal_params)) if n not in mav.params]
        if self.stage == "params" and missing and waited > max(2.0, 3.0 * cfg.param_timeout_s):
            raise FaultNotApplied(
                f"ArduPilot does not answer for parameter(s) {', '.join(missing)} needed by this run's faults "
                f"(ArduPilot 4.4 and older name the GPS group SIM_GPS_: set link.ardupilot.gps_prefix)"
            )
        if self.stage == "ready" and waited > cfg.ready_timeout_s:
            raise TimeoutError(
                f"ArduPilot not ready within {cfg.ready_timeout_s:g} s: GPS fix {mav.gps_fix}, "
                f"EKF flags 0x{mav.ekf_flags:04x}, home {'set' if mav.home_set else 'not set'}"
            )
        if self.stage in ("mission", "armed") and waited > cfg.arm_timeout_s:
            raise TimeoutError(
                f"ArduPilot not armed in AUTO within {cfg.arm_timeout_s:g} s: mode {mav.custom_mode}, "
                f"armed {mav.armed}, mission {mav.upload_state or 'not uploaded'}; last text: {self.last_text!r}"
            )
