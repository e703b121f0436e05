"""TEST SCAFFOLDING, not part of the product: a stand-in for ArduPlane SITL with the JSON physics backend.

There is no ArduPilot build on the test machines, so the tests fly the bench against this process. It is
written to ArduPilot's published behaviour (libraries/SITL/SIM_JSON.cpp, SIM_GPS.cpp, SITL.cpp, AP_HAL_SITL's
command line, ArduPlane's takeoff logic) in the points the bench depends on, and it is crude everywhere else
(its flight control is a few PID loops, its "EKF" a complementary filter):

- command line like `arduplane`: --model JSON:HOST, --home LAT,LON,ALT,HDG, -w/--wipe, --defaults A,B,
  --speedup, -I N, --sim-port-out PORT, --base-port PORT (SERIAL0 = TCP base port);
- SERIAL0 is `tcp:0:wait`: no physics frame is sent before a MAVLink client has connected;
- parameters: the names of `examples/ardupilot/arduplane-params.txt` (ArduPlane's) with ArduPilot's defaults
  where this stand-in uses them; --defaults files apply (unknown names are ignored with ArduPilot's message),
  PARAM_SET values persist in `eeprom.json` in the working directory (-w wipes it); PARAM_SET and
  PARAM_REQUEST_READ of an unknown name get no answer, as ArduPilot does;
- servo frames: magic 18458, frame_rate SIM_RATE_HZ, frame_count + 1 per answered frame; with no answer the
  same frame is sent again after 1.1 s (ten 100 ms polls, then once per second); a timestamp going back is
  printed as "Detected physics reset" and the vehicle flies on;
- early boot: outputs 0 for the first simulated second, then 1000 µs on every output until the servo
  set-up completes at 3 s (trim on surfaces, THR_MIN on throttle while disarmed);
- GPS from the JSON position with SIM_GPS1_ENABLE/NUMSATS/GLTCH_X/Y/ACC, barometer from it with
  SIM_BARO_GLITCH; "EKF" ready 5 s after a 3D fix; home at the first fix;
- arming refused ("PreArm: ...") until the EKF is ready; AUTO needs a mission whose first item is a
  NAV_TAKEOFF; in AUTO the throttle stays suppressed until a forward acceleration >= TKOFF_THR_MINACC
  ("Armed AUTO, xaccel = ..."), then TKOFF_THR_DELAY, then "Triggered AUTO. GPS speed = ...";
  "Takeoff complete at ..." at the takeoff altitude, then waypoints (MISSION_CURRENT, MISSION_ITEM_REACHED);
- MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN: COMMAND_ACK, then the process re-executes itself (SITL's reboot), so it
  waits for a client on SERIAL0 again and its frame_count starts from 0;
- it exits when its parent process dies (as SITL does).
"""

import argparse
import json
import math
import os
import select
import socket
import struct
import sys
from pathlib import Path
from typing import Any

from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as apm

ROOT = Path(__file__).resolve().parents[2]
PARAM_LIST = ROOT / "examples" / "ardupilot" / "arduplane-params.txt"
G = 9.80665
MAGIC_16 = 18458
SERVO_16 = struct.Struct("<HHI16H")
DEG = math.pi / 180.0
M_PER_DEG = math.pi / 180.0 * 6_371_000.0

DEFAULTS: dict[str, float] = {  # ArduPilot's defaults for the names this stand-in reads
    "SIM_RATE_HZ": 1200.0,
    "SIM_GPS1_ENABLE": 1.0,
    "SIM_GPS1_NUMSATS": 10.0,
    "SIM_GPS1_GLTCH_X": 0.0,
    "SIM_GPS1_GLTCH_Y": 0.0,
    "SIM_GPS1_GLTCH_Z": 0.0,
    "SIM_GPS1_ACC": 0.3,
    "SIM_GPS1_NOISE": 0.0,
    "SIM_BARO_GLITCH": 0.0,
    "SIM_MAG1_OFS_X": 5.0,
    "SIM_MAG1_OFS_Y": 13.0,
    "SIM_MAG1_OFS_Z": -18.0,
    "TKOFF_THR_MINACC": 0.0,
    "TKOFF_THR_DELAY": 2.0,
    "TKOFF_THR_MINSPD": 0.0,
    "TKOFF_THR_MAX": 0.0,
    "AIRSPEED_CRUISE": 22.0,
    "ROLL_LIMIT_DEG": 45.0,
    "PTCH_LIM_MAX_DEG": 20.0,
    "PTCH_LIM_MIN_DEG": -25.0,
    "WP_RADIUS": 90.0,
    "THR_MIN": 0.0,
    "THR_MAX": 100.0,
    "TRIM_THROTTLE": 45.0,
}


def load_names() -> set[str]:
    names = set()
    for line in PARAM_LIST.read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            names.add(line.split()[0])
    return names


class Vehicle:
    """Parameters, MAVLink server, estimator, mission, takeoff logic and control of the stand-in."""

    def __init__(self, args: argparse.Namespace) -> None:
        self.args = args
        self.names = load_names()
        self.params: dict[str, float] = {n: DEFAULTS.get(n, 0.0) for n in self.names}
        self.eeprom = Path("eeprom.json")
        if args.wipe and self.eeprom.exists():
            self.eeprom.unlink()
        for path in [p for p in (args.defaults or "").split(",") if p]:
            for raw in Path(path).read_text().splitlines():
                line = raw.split("#", 1)[0].strip()
                if not line:
                    continue
                parts = line.replace(",", " ").split()
                if len(parts) < 2:
                    continue
                if parts[0] not in self.names:
                    print(f"Ignored unknown param {parts[0]} in defaults file {path}", flush=True)
                    continue
                self.params[parts[0]] = float(parts[1])
        if self.eeprom.exists():
            self.params.update(json.loads(self.eeprom.read_text()))
        lat, lon, alt, hdg = (float(x) for x in args.home.split(","))
        self.home0 = (lat, lon, alt, hdg)
        self.mav = apm.MAVLink(None, srcSystem=1, srcComponent=1)
        self.mav.robust_parsing = True
        self.client: socket.socket | None = None
        self.t = 0.0
        self.armed = False
        self.mode = 16  # INITIALISING, then MANUAL
        self.mission: list[Any] = []
        self.upload: list[Any] | None = None
        self.current = 0
        self.gps_fix_t: float | None = None
        self.home: tuple[float, float, float] | None = None
        self.ekf_ready = False
        self.last_gps_t = -1.0
        self.gps_pos = (0.0, 0.0, 0.0)
        self.gps_fix = 0
        self.intervals: dict[int, float] = {}
        self.last_sent: dict[int, float] = {}
        self.next_hb = 0.0
        self.launch_timer: float | None = None
        self.triggered = False
        self.takeoff_done = False
        self.roll = self.pitch = self.yaw = 0.0
        self.state: dict[str, Any] = {}
        self.pitch_i = 0.0
        self.thr_i = 0.0
        self.out = [0.0] * 16
        self.record: Any = None
        self.ts = 0.0  # the last JSON timestamp

    # ------------------------------------------------------------------ MAVLink
    def send(self, *msgs: Any) -> None:
        if self.client is None:
            return
        data = b""
        for m in msgs:
            data += m.pack(self.mav)
            self.mav.seq = (self.mav.seq + 1) % 256
        try:
            self.client.sendall(data)
        except OSError:
            self.client = None

    def text(self, s: str, severity: int = apm.MAV_SEVERITY_INFO) -> None:
        print(s, flush=True)
        self.send(self.mav.statustext_encode(severity, s.encode()[:50]))

    def param_value(self, name: str) -> Any:
        names = sorted(self.names)
        return self.mav.param_value_encode(
            name.encode(), self.params[name], apm.MAV_PARAM_TYPE_REAL32, len(names), names.index(name)
        )

    def service(self) -> None:
        """Read and answer MAVLink (called between physics frames, like ArduPilot's scheduler)."""
        if self.client is None:
            return
        while True:
            r, _, _ = select.select([self.client], [], [], 0)
            if not r:
                return
            try:
                data = self.client.recv(65536)
            except OSError:
                data = b""
            if not data:
                self.client = None
                return
            for m in self.mav.parse_buffer(data) or []:
                self.handle(m)

    def handle(self, m: Any) -> None:
        kind = m.get_type()
        if kind == "PARAM_SET":
            name = m.param_id.split("\0", 1)[0] if isinstance(m.param_id, str) else m.param_id.decode()
            if name in self.names and math.isfinite(m.param_value):
                self.params[name] = float(m.param_value)
                if self.record is not None:
                    rec = {"param": name, "value": self.params[name], "ts": self.ts}
                    self.record.write(json.dumps(rec) + "\n")
                    self.record.flush()
                stored = json.loads(self.eeprom.read_text()) if self.eeprom.exists() else {}
                stored[name] = self.params[name]
                self.eeprom.write_text(json.dumps(stored))
                self.send(self.param_value(name))
        elif kind == "PARAM_REQUEST_READ":
            name = m.param_id.split("\0", 1)[0] if isinstance(m.param_id, str) else m.param_id.decode()
            if name in self.names:
                self.send(self.param_value(name))
        elif kind == "PARAM_REQUEST_LIST":
            for name in sorted(self.names):
                self.send(self.param_value(name))
        elif kind == "MISSION_COUNT":
            self.upload = [None] * m.count
            self.send(self.mav.mission_request_int_encode(m.get_srcSystem(), m.get_srcComponent(), 0))
        elif kind == "MISSION_ITEM_INT" and self.upload is not None:
            if 0 <= m.seq < len(self.upload):
                self.upload[m.seq] = m
            nxt = next((i for i, it in enumerate(self.upload) if it is None), None)
            if nxt is None:
                self.mission = self.upload
                self.upload = None
                self.current = 1
                self.send(self.mav.mission_ack_encode(m.get_srcSystem(), m.get_srcComponent(),
                                                      apm.MAV_MISSION_ACCEPTED))
            else:
                self.send(self.mav.mission_request_int_encode(m.get_srcSystem(), m.get_srcComponent(), nxt))
        elif kind == "COMMAND_LONG":
            self.command(m)
        elif kind == "REQUEST_DATA_STREAM":
            for mid in (apm.MAVLINK_MSG_ID_GPS_RAW_INT, apm.MAVLINK_MSG_ID_SYS_STATUS,
                        apm.MAVLINK_MSG_ID_MISSION_CURRENT, apm.MAVLINK_MSG_ID_EKF_STATUS_REPORT):
                if m.req_message_rate > 0 and m.start_stop:
                    self.intervals.setdefault(mid, 1.0 / m.req_message_rate)

    def command(self, m: Any) -> None:
        cmd = m.command
        result = apm.MAV_RESULT_ACCEPTED
        if cmd == apm.MAV_CMD_SET_MESSAGE_INTERVAL:
            self.intervals[int(m.param1)] = m.param2 / 1e6
        elif cmd == apm.MAV_CMD_REQUEST_MESSAGE:
            if int(m.param1) == apm.MAVLINK_MSG_ID_HOME_POSITION and self.home is not None:
                self.send_home()
            elif int(m.param1) != apm.MAVLINK_MSG_ID_HOME_POSITION:
                result = apm.MAV_RESULT_UNSUPPORTED
        elif cmd == apm.MAV_CMD_DO_SET_MODE:
            self.mode = int(m.param2)
            self.text(f"Mode {mavutil.mode_mapping_apm.get(self.mode, self.mode)}")
        elif cmd == apm.MAV_CMD_COMPONENT_ARM_DISARM:
            if m.param1 == 1.0 and not self.ekf_ready:
                self.text("PreArm: AHRS: waiting for home", apm.MAV_SEVERITY_CRITICAL)
                result = apm.MAV_RESULT_FAILED
            elif m.param1 == 1.0:
                self.armed = True
                self.text("Throttle armed")
            else:
                self.armed = False
        elif cmd == apm.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN:
            self.send(self.mav.command_ack_encode(cmd, result, 0, 0, m.get_srcSystem(), m.get_srcComponent()))
            self.reboot()
        else:
            result = apm.MAV_RESULT_UNSUPPORTED
        self.send(self.mav.command_ack_encode(cmd, result, 0, 0, m.get_srcSystem(), m.get_srcComponent()))

    def reboot(self) -> None:
        print("Rebooting", flush=True)
        argv = [a for a in sys.argv if a not in ("-w", "--wipe")]
        os.execv(sys.executable, [sys.executable, *argv])

    def send_home(self) -> None:
        assert self.home is not None
        lat, lon, alt = self.home
        self.send(self.mav.home_position_encode(round(lat * 1e7), round(lon * 1e7), round(alt * 1000), 0, 0, 0,
                                                [1, 0, 0, 0], 0, 0, 0))

    def streams(self) -> None:
        if self.t >= self.next_hb:
            self.next_hb = self.t + 1.0
            base = apm.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (apm.MAV_MODE_FLAG_SAFETY_ARMED if self.armed else 0)
            self.send(self.mav.heartbeat_encode(apm.MAV_TYPE_FIXED_WING, apm.MAV_AUTOPILOT_ARDUPILOTMEGA, base,
                                                self.mode, apm.MAV_STATE_ACTIVE if self.armed else
                                                apm.MAV_STATE_STANDBY))
        for mid, iv in self.intervals.items():
            if iv <= 0 or self.t - self.last_sent.get(mid, -1e9) < iv:
                continue
            self.last_sent[mid] = self.t
            if mid == apm.MAVLINK_MSG_ID_GPS_RAW_INT:
                self.send(self.mav.gps_raw_int_encode(int(self.t * 1e6), self.gps_fix, 0, 0, 0, 65535, 65535, 0,
                                                      65535, int(self.params["SIM_GPS1_NUMSATS"])))
            elif mid == apm.MAVLINK_MSG_ID_EKF_STATUS_REPORT:
                flags = 0x3FF if self.ekf_ready else 0
                if self.ekf_ready and self.gps_fix < 3:
                    flags &= ~(apm.EKF_POS_HORIZ_ABS)
                self.send(self.mav.ekf_status_report_encode(flags, 0, 0, 0, 0, 0))
            elif mid == apm.MAVLINK_MSG_ID_MISSION_CURRENT:
                self.send(self.mav.mission_current_encode(self.current))
            elif mid == apm.MAVLINK_MSG_ID_SYS_STATUS:
                self.send(self.mav.sys_status_encode(0, 0, 0, 0, 12000, -1, -1, 0, 0, 0, 0, 0, 0))

    # ------------------------------------------------------------------ sensors, estimator
    def sensors(self, s: dict[str, Any], dt: float) -> None:
        self.state = s
        p = self.params
        gx, gy, gz = s["imu"]["gyro"]
        ax, ay, az = s["imu"]["accel_body"]
        # attitude: gyro integration, roll/pitch pulled toward the gravity direction, yaw toward the compass
        cr, sr = math.cos(self.roll), math.sin(self.roll)
        cp, tp = math.cos(self.pitch), math.tan(self.pitch)
        self.roll += (gx + (gy * sr + gz * cr) * tp) * dt
        self.pitch += (gy * cr - gz * sr) * dt
        self.yaw += (gy * sr + gz * cr) / max(cp, 0.1) * dt
        an = math.sqrt(ax * ax + ay * ay + az * az)
        k = dt / 10.0 if abs(an - G) < 2.0 else 0.0  # a slow pull: accelerations bias it
        self.roll += k * (math.atan2(-ay, -az) - self.roll)
        self.pitch += k * (math.atan2(ax, math.hypot(ay, az)) - self.pitch)
        yaw_c = s["attitude"][2]  # simulated compass: the JSON attitude's heading
        self.yaw += dt / 10.0 * math.remainder(yaw_c - self.yaw, 2 * math.pi)
        # GPS at 5 Hz from the JSON position, SIM_GPS1_* applied
        if self.t - self.last_gps_t >= 0.2:
            self.last_gps_t = self.t
            lock = p["SIM_GPS1_ENABLE"] >= 0.5 and p["SIM_GPS1_NUMSATS"] >= 4
            self.gps_fix = 3 if lock else 1
            if lock:
                n, e, d = s["position"]
                self.gps_pos = (n + p["SIM_GPS1_GLTCH_X"] * M_PER_DEG,
                                e + p["SIM_GPS1_GLTCH_Y"] * M_PER_DEG * math.cos(self.home0[0] * DEG), d)
                if self.gps_fix_t is None:
                    self.gps_fix_t = self.t
                    self.home = (self.home0[0], self.home0[1], self.home0[2] - d)
                    self.text("GPS 1: detected u-blox")
                    self.send_home()
        if not self.ekf_ready and self.gps_fix_t is not None and self.t - self.gps_fix_t >= 5.0:
            self.ekf_ready = True
            self.text("EKF3 IMU0 is using GPS")

    # ------------------------------------------------------------------ takeoff, navigation, control
    def control(self, dt: float) -> None:
        p, s = self.params, self.state
        trim_us = 1500
        if self.t < 1.0:
            self.pwm = [0] * 16
            return
        if self.t < 3.0:
            self.pwm = [1000] * 16
            return
        roll_out = pitch_out = yaw_out = 0.0
        thr = p["THR_MIN"] / 100.0
        flying = self.armed and self.mode == 10 and self.mission and self.mission[1].command == 22
        if flying and not self.triggered:
            ax = s["imu"]["accel_body"][0] + G * math.sin(self.pitch)  # gravity-compensated forward accel
            minacc = p["TKOFF_THR_MINACC"]
            if self.launch_timer is None and (minacc <= 0 or ax >= minacc):
                self.launch_timer = self.t
                self.text(f"Armed AUTO, xaccel = {ax:.1f} m/s/s, waiting {p['TKOFF_THR_DELAY'] * 0.1:.1f} sec")
            gs = math.hypot(s["velocity"][0], s["velocity"][1])
            if self.launch_timer is not None and self.t - self.launch_timer >= p["TKOFF_THR_DELAY"] * 0.1 \
                    and gs > p["TKOFF_THR_MINSPD"]:
                self.triggered = True
                self.text(f"Triggered AUTO. GPS speed = {gs:.1f}")
        if flying and self.triggered:
            roll_cmd, pitch_cmd, thr = self.navigate()
            roll_out = 1.1 * (roll_cmd - self.roll) - 0.12 * s["imu"]["gyro"][0]
            err = pitch_cmd - self.pitch
            self.pitch_i = max(-0.3, min(0.3, self.pitch_i + 0.4 * err * dt))
            pitch_out = 1.4 * err + self.pitch_i - 0.18 * s["imu"]["gyro"][1] + 0.05
            yaw_out = -0.25 * (s["imu"]["gyro"][2] - G / 30.0 * math.sin(self.roll))
        # mixing onto SERVOn (ArduPlane functions: 4 aileron, 79/80 V-tail left/right, 70 throttle)
        full = 0.436
        self.pwm = [0] * 16
        for i in range(16):
            fn = int(p.get(f"SERVO{i + 1}_FUNCTION", 0))
            if fn == 4:
                v = roll_out / full
            elif fn == 79:
                v = (pitch_out + yaw_out) / full
            elif fn == 80:
                v = (pitch_out - yaw_out) / full
            elif fn == 70:
                lo, hi = p.get(f"SERVO{i + 1}_MIN", 1000), p.get(f"SERVO{i + 1}_MAX", 2000)
                self.pwm[i] = round(lo + max(0.0, min(1.0, thr)) * (hi - lo))
                continue
            else:
                continue
            v = max(-1.0, min(1.0, v))
            if p.get(f"SERVO{i + 1}_REVERSED", 0) >= 0.5:
                v = -v
            lo = p.get(f"SERVO{i + 1}_MIN", 1000)
            tr = p.get(f"SERVO{i + 1}_TRIM", trim_us)
            hi = p.get(f"SERVO{i + 1}_MAX", 2000)
            self.pwm[i] = round(tr + v * ((hi - tr) if v > 0 else (tr - lo)))

    def navigate(self) -> tuple[float, float, float]:
        p, s = self.params, self.state
        n, e, _ = self.gps_pos
        alt = -s["position"][2] + p["SIM_BARO_GLITCH"]
        speed = s.get("airspeed", 0.0)
        thr_cruise = p["TRIM_THROTTLE"] / 100.0
        it = self.mission[self.current]
        if it.command == 22:  # NAV_TAKEOFF: climb at the item's pitch, wings level, full takeoff throttle
            if not self.takeoff_done and alt >= it.z:
                self.takeoff_done = True
                self.text(f"Takeoff complete at {alt:.2f}m")
                self.reach()
                return 0.0, 0.05, thr_cruise
            return 0.0, it.param1 * DEG, (p["TKOFF_THR_MAX"] or p["THR_MAX"]) / 100.0
        prev = self.mission[self.current - 1]
        wn, we = self.ne(it)
        pn, pe = self.ne(prev)
        dist = math.hypot(wn - n, we - e)
        leg = max(1.0, math.hypot(wn - pn, we - pe))
        if dist < p["WP_RADIUS"] and self.current < len(self.mission) - 1:
            self.reach()
        frac = max(0.0, min(1.0, 1.0 - dist / leg))
        alt_target = prev.z + (it.z - prev.z) * frac
        bearing = math.atan2(we - e, wn - n)
        course = math.atan2(s["velocity"][1], s["velocity"][0])
        lim = p["ROLL_LIMIT_DEG"] * DEG
        roll_cmd = max(-lim, min(lim, 1.2 * math.remainder(bearing - course, 2 * math.pi)))
        vz_up = -s["velocity"][2]
        gs = max(10.0, math.hypot(s["velocity"][0], s["velocity"][1]))
        slope = (it.z - prev.z) / leg
        vz_cmd = max(-12.0, min(6.0, slope * gs + 0.15 * (alt_target - alt)))
        pitch_cmd = 0.03 + 0.035 * (vz_cmd - vz_up) * 3.0 + 0.8 * vz_cmd / gs
        pitch_cmd = max(p["PTCH_LIM_MIN_DEG"] * DEG, min(p["PTCH_LIM_MAX_DEG"] * DEG, pitch_cmd))
        err = p["AIRSPEED_CRUISE"] - speed
        self.thr_i = max(-0.5, min(0.5, self.thr_i + 0.03 * err * 0.004))
        thr = thr_cruise + 0.08 * err + self.thr_i
        return roll_cmd, pitch_cmd, max(0.0, min(1.0, thr))

    def ne(self, it: Any) -> tuple[float, float]:
        lat0, lon0 = self.home0[0], self.home0[1]
        return (it.x / 1e7 - lat0) * M_PER_DEG, (it.y / 1e7 - lon0) * M_PER_DEG * math.cos(lat0 * DEG)

    def reach(self) -> None:
        self.send(self.mav.mission_item_reached_encode(self.current))
        self.text(f"Reached waypoint #{self.current}")
        self.current += 1
        self.send(self.mav.mission_current_encode(self.current))


def main() -> int:
    ap = argparse.ArgumentParser(description="ArduPlane SITL stand-in (tests only)")
    ap.add_argument("--model", required=True)
    ap.add_argument("--home", required=True)
    ap.add_argument("-w", "--wipe", action="store_true")
    ap.add_argument("--defaults", default="")
    ap.add_argument("--speedup", type=float, default=1.0)
    ap.add_argument("-I", "--instance", type=int, default=0)
    ap.add_argument("--sim-port-out", type=int, default=9002)
    ap.add_argument("--base-port", type=int, default=5760)
    # test hooks (not ArduPilot options)
    ap.add_argument("--record", default=None, help="append every JSON frame and PARAM_SET received (jsonl)")
    ap.add_argument("--drop-answer", type=int, default=-1, help="treat the answer to this frame as lost")
    args = ap.parse_args()
    if not args.model.startswith("JSON"):
        print("this stand-in only has the JSON backend", file=sys.stderr)
        return 1
    host = args.model.split(":", 1)[1] if ":" in args.model else "127.0.0.1"
    parent = os.getppid()
    v = Vehicle(args)
    server = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    server.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    server.bind(("127.0.0.1", args.base_port + 10 * args.instance))  # SERIAL0
    server.listen(1)
    port = args.base_port + 10 * args.instance
    print(f"bind port {port} for SERIAL0\nSERIAL0 on TCP port {port}\nWaiting for connection ....", flush=True)
    while True:  # tcp:0:wait
        r, _, _ = select.select([server], [], [], 0.5)
        if os.getppid() != parent:
            return 0
        if r:
            conn, _ = server.accept()
            conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            v.client = conn
            break
    print(f"Connection on serial port {port}", flush=True)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    dest = (host, args.sim_port_out + 10 * args.instance)
    frame_count = 0
    last_ts = 0.0
    buf = b""
    v.pwm = [0] * 16
    record = open(args.record, "a") if args.record else None  # noqa: SIM115 - lives as long as the process
    v.record = record
    dropped = False
    while True:
        if os.getppid() != parent:
            print("parent process exited", flush=True)
            return 0
        rate = int(v.params["SIM_RATE_HZ"])
        pkt = SERVO_16.pack(MAGIC_16, rate, frame_count, *v.pwm)
        sock.sendto(pkt, dest)
        waited = 0.0
        got = None
        while got is None:
            r, _, _ = select.select([sock], [], [], 0.1)
            if r:
                data, _ = sock.recvfrom(65536)
                buf = (buf + data)[-65000:]
                lines = [x for x in buf.split(b"\n") if x.strip()]
                if lines and buf.endswith(b"\n"):
                    got = json.loads(lines[-1])
                    buf = b""
                    if frame_count == args.drop_answer and not dropped:
                        dropped = True  # as if the datagram had been lost: wait, then resend
                        got = None
                continue
            waited += 0.1
            if os.getppid() != parent:
                return 0
            if waited > 1.0:
                waited = 0.0
                print("No JSON sensor message received, resending servos", flush=True)
                sock.sendto(pkt, dest)
        ts = float(got["timestamp"])
        if ts < last_ts:
            print("Detected physics reset", flush=True)
            dt = 0.0
        else:
            dt = ts - last_ts
        last_ts = v.ts = ts
        if frame_count == 0 or dt > 0.1:
            dt = 1.0 / max(1, rate)
        v.t += dt
        frame_count += 1
        if record is not None:
            got["pwm"] = list(v.pwm)
            record.write(json.dumps(got) + "\n")
            record.flush()
        v.sensors(got, dt)
        v.service()
        v.control(dt)
        v.streams()
        if v.mode == 16 and v.t > 1.0:
            v.mode = 0  # MANUAL after initialisation


if __name__ == "__main__":
    sys.exit(main())
