"""Format readers: a log file -> `RawLog` (per observable its own time stamps and SI values).

MAVLink `.tlog` and ArduPilot DataFlash `.bin` through pymavlink's readers, PX4 ULog through pyulog,
CSV/Parquet through pyarrow and a mapping file. The message -> observable tables with units are in
docs/flights.md §2. Time stamps are the vehicle's clock (s); only where a message has none is the tlog's
receive stamp used, moved onto the vehicle clock by the median offset between the two.
"""

from __future__ import annotations

import contextlib
import io
import math
import mmap
from collections import defaultdict
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.csv as pcsv
import pyarrow.parquet as pq
from pymavlink import DFReader, mavutil
from pymavlink.dialects.v20 import common
from pyulog import ULog

from sim_worker.flights.mapping import MappingFile, load_mapping
from sim_worker.flights.raw import FlightImportError, RawLog
from sim_worker.hil.channels import ChannelMap
from sim_worker.specs.common import MODE_ORDER, PHASE_ORDER
from sim_worker.specs.results import Event, EventKind
from sim_worker.units import (
    CDEG_TO_RAD,
    CM_TO_M,
    DEG_TO_RAD,
    G0_MPS2,
    HPA_TO_PA,
    MM_TO_M,
    US_TO_S,
    alt_m_from_pressure_pa,
)

ATTITUDE = ("imu_roll_rad", "imu_pitch_rad", "imu_yaw_rad")  # the least a log must give
SURFACE_OBS = (
    "cmd_front_left_aileron_rad",
    "cmd_front_right_aileron_rad",
    "cmd_left_ruddervator_rad",
    "cmd_right_ruddervator_rad",
)
# uavsim's own logs carry its phase and mode: MAVLink NAMED_VALUE_INT, DataFlash UAVS, ULog uavsim_status
UAV_PHASE_KEY, UAV_MODE_KEY = "uav_phase", "uav_mode"
_TWO_PI = 2.0 * math.pi


class _Series:
    """Collects (t, value) per observable and the raw name behind it."""

    def __init__(self) -> None:
        self.t: dict[str, list[float]] = defaultdict(list)
        self.v: dict[str, list[float]] = defaultdict(list)
        self.raw: dict[str, str] = {}
        self.taken: dict[str, str] = {}  # observable -> the message type that owns it (first wins)

    def add(self, obs: str, t: float, value: float, raw: str) -> None:
        owner = raw.split(".")[0]
        if self.taken.setdefault(obs, owner) != owner:
            return
        self.t[obs].append(t)
        self.v[obs].append(value)
        self.raw.setdefault(obs, raw)

    def arrays(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        return {k: (np.asarray(self.t[k], dtype=np.float64), np.asarray(self.v[k], dtype=np.float64)) for k in self.t}


def _wrap_2pi(a: np.ndarray) -> np.ndarray:
    return np.mod(a, _TWO_PI)


def pwm_to_commands(pwm: dict[int, np.ndarray], servos: ChannelMap) -> dict[str, np.ndarray]:
    """Servo PWM (µs, output index -> samples) -> cmd_ surfaces (rad) and throttle (0..1), as hil.channels."""
    r = servos.pwm
    half = (r.max_us - r.min_us) * 0.5
    out: dict[str, np.ndarray] = {}
    for obs, ch in zip(SURFACE_OBS, servos.surfaces(), strict=True):
        if ch.index in pwm:
            c = np.clip((pwm[ch.index] - r.trim_us) / half, -1.0, 1.0)
            out[obs] = (-c if ch.reversed else c) * ch.full_scale_rad
    th = servos.throttle
    if th.index in pwm:
        u = (pwm[th.index] - r.min_us) / (r.max_us - r.min_us)
        c = u * 2.0 - 1.0 if th.bipolar else u
        c = -c if th.reversed else c
        out["cmd_throttle_norm"] = np.clip((c + 1.0) * 0.5 if th.bipolar else c, 0.0, 1.0)
    return out


def _code_events(t: np.ndarray, codes: np.ndarray, kind: EventKind, names: tuple[str, ...]) -> list[Event]:
    events: list[Event] = []
    last = None
    for ti, c in zip(t, codes, strict=True):
        ci = int(c)
        if ci != last and 0 <= ci < len(names):
            events.append(Event(t_s=float(ti), kind=kind, name=names[ci]))
        last = ci
    return events


def _phase_mode_events(s: _Series) -> list[Event]:
    out: list[Event] = []
    if "phase" in s.t:
        out += _code_events(np.asarray(s.t["phase"]), np.asarray(s.v["phase"]), EventKind.phase, tuple(PHASE_ORDER))
    if "mode" in s.t:
        names = tuple(m.value for m in MODE_ORDER)
        out += [e for e in _code_events(np.asarray(s.t["mode"]), np.asarray(s.v["mode"]), EventKind.mode, names)][1:]
    return out


def _need_attitude(s: _Series, fmt: str, hint: str) -> None:
    missing = [n for n in ATTITUDE if n not in s.t]
    if missing:
        raise FlightImportError(f"{fmt} log without attitude ({hint}): no {', '.join(missing)}")


@contextlib.contextmanager
def _quiet() -> Any:
    """pymavlink prints parse complaints to stdout/stderr; the importer reports its own one message."""
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        yield


# --------------------------------------------------------------------------------------- MAVLink tlog


def read_tlog(path: Path, *, mapping_path: Path | None = None) -> RawLog:
    """A MAVLink telemetry log (8-byte µs stamp + frame, v1 or v2)."""
    servos = load_mapping(mapping_path).servos
    s = _Series()
    pwm_t: list[float] = []
    pwm_v: list[list[int]] = []
    hb: list[tuple[float | None, float, int, int, int]] = []  # (boot t or None, stamp, custom_mode, autopilot, type)
    texts: list[tuple[float, str]] = []
    offsets: list[float] = []  # tlog stamp - vehicle time
    stamps_only: list[tuple[str, float, Any]] = []
    errors: list[tuple[float, float, float]] = []  # NAV_CONTROLLER_OUTPUT (t, alt_error, aspd_error)
    consumed = 0
    n_frames = 0
    first_stamp: float | None = None
    size = path.stat().st_size
    with _quiet():
        mlog = mavutil.mavlogfile(str(path), robust_parsing=True)
        try:
            while True:
                m = mlog.recv_msg()
                if m is None:
                    break
                consumed += 8 + len(m.get_msgbuf())
                typ = m.get_type()
                if typ == "BAD_DATA":
                    continue
                n_frames += 1
                stamp = float(m._timestamp)
                if first_stamp is None:
                    first_stamp = stamp
                tb = getattr(m, "time_usec", None)
                t = tb * US_TO_S if tb is not None else None
                if t is None and getattr(m, "time_boot_ms", None) is not None:
                    t = m.time_boot_ms * 1e-3
                if t is not None:
                    offsets.append(stamp - t)
                    _tlog_message(s, typ, m, t, pwm_t, pwm_v)
                else:
                    stamps_only.append((typ, stamp, m))
        finally:
            mlog.close()
    if n_frames == 0:
        raise FlightImportError("tlog holds no MAVLink frames")
    if size - consumed > 0:
        raise FlightImportError(f"truncated tlog: the last {size - consumed} bytes are not a complete MAVLink frame")
    off = float(np.median(offsets)) if offsets else (first_stamp or 0.0)
    for typ, stamp, m in stamps_only:
        t = stamp - off
        if typ == "HEARTBEAT":
            hb.append((None, t, int(m.custom_mode), int(m.autopilot), int(m.type)))
        elif typ == "STATUSTEXT":
            texts.append((t, str(m.text).rstrip("\x00")))
        elif typ == "VFR_HUD":
            s.add("fc_airspeed_mps", t, float(m.airspeed), "VFR_HUD.airspeed")
        elif typ == "NAV_CONTROLLER_OUTPUT":
            s.add("fc_roll_cmd_rad", t, float(m.nav_roll) * DEG_TO_RAD, "NAV_CONTROLLER_OUTPUT.nav_roll")
            s.add("fc_pitch_cmd_rad", t, float(m.nav_pitch) * DEG_TO_RAD, "NAV_CONTROLLER_OUTPUT.nav_pitch")
            s.add("fc_target_distance_m", t, float(m.wp_dist), "NAV_CONTROLLER_OUTPUT.wp_dist")
            errors.append((t, float(m.alt_error), float(m.aspd_error)))
        elif typ == "NAMED_VALUE_INT":  # has time_boot_ms; reached only if it had none
            pass
    # NAV_CONTROLLER_OUTPUT gives errors: target = estimate + error (altitude relative to home, airspeed)
    for obs, err_i, base in (("fc_alt_cmd_agl_m", 1, "nav_alt_agl_m"), ("fc_airspeed_cmd_mps", 2, "fc_airspeed_mps")):
        if errors and base in s.t:
            bt, bv = np.asarray(s.t[base]), np.asarray(s.v[base])
            for e in errors:
                s.add(obs, e[0], float(np.interp(e[0], bt, bv)) + e[err_i], f"NAV_CONTROLLER_OUTPUT+{s.raw[base]}")
    if pwm_t:
        arr = np.asarray(pwm_v, dtype=np.float64)
        cmds = pwm_to_commands({i: arr[:, i] for i in range(arr.shape[1]) if np.any(arr[:, i])}, servos)
        tt = np.asarray(pwm_t)
        for k, v in cmds.items():
            s.t[k] = list(tt)
            s.v[k] = list(v)
            s.raw[k] = f"SERVO_OUTPUT_RAW.servo{_servo_index(k, servos) + 1}_raw"
    _need_attitude(s, "tlog", "ATTITUDE")
    vehicle: dict[str, Any] = {}
    events = _phase_mode_events(s)
    if hb:
        _, _, _, autopilot, vtype = hb[0]
        vehicle = {"autopilot": _enum_name("MAV_AUTOPILOT", autopilot), "type": _enum_name("MAV_TYPE", vtype)}
        last = None
        for _, t, cm, _, _ in hb:
            if cm != last:
                events.append(Event(t_s=t, kind=EventKind.fc_mode, name=str(cm), data={"custom_mode": cm}))
            last = cm
    events += [Event(t_s=t, kind=EventKind.fc_text, name=txt[:200]) for t, txt in texts]
    start = datetime.fromtimestamp(first_stamp, UTC).isoformat() if first_stamp and first_stamp > 1e8 else None
    return RawLog(series=s.arrays(), raw_names=s.raw, events=events, vehicle=vehicle, start_time_utc=start)


def _servo_index(obs: str, servos: ChannelMap) -> int:
    if obs == "cmd_throttle_norm":
        return servos.throttle.index
    return servos.surfaces()[SURFACE_OBS.index(obs)].index


def _enum_name(enum: str, value: int) -> str:
    e = common.enums.get(enum, {}).get(value)
    return e.name if e is not None else str(value)


def _tlog_message(s: _Series, typ: str, m: Any, t: float, pwm_t: list[float], pwm_v: list[list[int]]) -> None:
    if typ == "ATTITUDE":
        s.add("imu_roll_rad", t, m.roll, "ATTITUDE.roll")
        s.add("imu_pitch_rad", t, m.pitch, "ATTITUDE.pitch")
        s.add("imu_yaw_rad", t, m.yaw % _TWO_PI, "ATTITUDE.yaw")
    elif typ == "HIGHRES_IMU":
        for ax in "xyz":
            s.add(f"imu_a{ax}_mps2", t, getattr(m, f"{ax}acc"), f"HIGHRES_IMU.{ax}acc")
        for ax, o in zip("xyz", "pqr", strict=True):
            s.add(f"imu_{o}_radps", t, getattr(m, f"{ax}gyro"), f"HIGHRES_IMU.{ax}gyro")
        for ax in "xyz":
            s.add(f"mag_{ax}_gauss", t, getattr(m, f"{ax}mag"), f"HIGHRES_IMU.{ax}mag")
        s.add("air_diff_pressure_pa", t, m.diff_pressure * HPA_TO_PA, "HIGHRES_IMU.diff_pressure")
        s.add("baro_alt_m", t, m.pressure_alt, "HIGHRES_IMU.pressure_alt")
    elif typ in ("SCALED_IMU", "SCALED_IMU2", "SCALED_IMU3"):
        if typ != "SCALED_IMU" and "imu_ax_mps2" in s.taken:
            return
        for ax in "xyz":
            s.add(f"imu_a{ax}_mps2", t, getattr(m, f"{ax}acc") * G0_MPS2 * 1e-3, f"{typ}.{ax}acc")
        for ax, o in zip("xyz", "pqr", strict=True):
            s.add(f"imu_{o}_radps", t, getattr(m, f"{ax}gyro") * 1e-3, f"{typ}.{ax}gyro")
        for ax in "xyz":
            s.add(f"mag_{ax}_gauss", t, getattr(m, f"{ax}mag") * 1e-3, f"{typ}.{ax}mag")
    elif typ == "GPS_RAW_INT":
        s.add("gps_lat_deg", t, m.lat * 1e-7, "GPS_RAW_INT.lat")
        s.add("gps_lon_deg", t, m.lon * 1e-7, "GPS_RAW_INT.lon")
        s.add("gps_alt_m", t, m.alt * MM_TO_M, "GPS_RAW_INT.alt")
        if m.vel != 65535 and m.cog != 65535:
            v = m.vel * CM_TO_M
            c = m.cog * CDEG_TO_RAD
            s.add("gps_vn_mps", t, v * math.cos(c), "GPS_RAW_INT.vel,cog")
            s.add("gps_ve_mps", t, v * math.sin(c), "GPS_RAW_INT.vel,cog")
        s.add(
            "gps_satellites",
            t,
            0 if m.satellites_visible == 255 else m.satellites_visible,
            "GPS_RAW_INT.satellites_visible",
        )
        s.add("gps_fix_type", t, m.fix_type, "GPS_RAW_INT.fix_type")
        s.add("gps_eph_m", t, 99.99 if m.eph == 65535 else m.eph * CM_TO_M, "GPS_RAW_INT.eph")
        if m.epv != 65535:
            s.add("gps_epv_m", t, m.epv * CM_TO_M, "GPS_RAW_INT.epv")
    elif typ == "SCALED_PRESSURE":
        s.add("air_diff_pressure_pa", t, m.press_diff * HPA_TO_PA, "SCALED_PRESSURE.press_diff")
        s.add("baro_alt_m", t, alt_m_from_pressure_pa(m.press_abs * HPA_TO_PA), "SCALED_PRESSURE.press_abs")
    elif typ == "GLOBAL_POSITION_INT":
        s.add("nav_alt_agl_m", t, m.relative_alt * MM_TO_M, "GLOBAL_POSITION_INT.relative_alt")
        s.add("nav_climb_rate_mps", t, -m.vz * CM_TO_M, "GLOBAL_POSITION_INT.vz")
    elif typ == "SERVO_OUTPUT_RAW":
        if m.port == 0:
            pwm_t.append(t)
            pwm_v.append([getattr(m, f"servo{i}_raw", 0) or 0 for i in range(1, 17)])
    elif typ == "NAMED_VALUE_INT":
        key = str(m.name).rstrip("\x00")
        if key == UAV_PHASE_KEY:
            s.add("phase", t, m.value, "NAMED_VALUE_INT.uav_phase")
        elif key == UAV_MODE_KEY:
            s.add("mode", t, m.value, "NAMED_VALUE_INT.uav_mode")


# --------------------------------------------------------------------------------------- DataFlash


def read_dataflash(path: Path, *, mapping_path: Path | None = None) -> RawLog:
    """An ArduPilot DataFlash binary log (FMT-described messages)."""
    servos = load_mapping(mapping_path).servos
    s = _Series()
    pwm_t: list[float] = []
    pwm_v: list[list[int]] = []
    events: list[Event] = []
    vehicle: dict[str, Any] = {}
    with _quiet():
        try:
            df = DFReader.DFReader_binary(str(path), zero_time_base=True)
        except Exception as exc:
            raise FlightImportError(f"not a readable DataFlash log ({type(exc).__name__}: {exc})") from exc
        try:
            n = 0
            while True:
                m = df.recv_msg()
                if m is None:
                    break
                n += 1
                typ = m.get_type()
                if typ in ("FMT", "FMTU", "UNIT", "MULT", "PARM"):
                    continue
                tus = getattr(m, "TimeUS", None)
                if tus is None:
                    if typ == "VER":
                        vehicle["firmware"] = str(getattr(m, "FWS", ""))
                    continue
                t = tus * US_TO_S
                _df_message(s, typ, m, t, pwm_t, pwm_v, events, vehicle)
            end, data_len = df.offset, df.data_len
        finally:
            with contextlib.suppress(Exception):
                df.close()
    if n == 0:
        raise FlightImportError("DataFlash log holds no messages")
    if data_len - end > 0:
        raise FlightImportError(f"truncated DataFlash log: the last {data_len - end} bytes are not a whole message")
    if pwm_t:
        arr = np.asarray(pwm_v, dtype=np.float64)
        cmds = pwm_to_commands({i: arr[:, i] for i in range(arr.shape[1]) if np.any(arr[:, i])}, servos)
        for k, v in cmds.items():
            s.t[k] = list(pwm_t)
            s.v[k] = list(v)
            s.raw[k] = f"RCOU.C{_servo_index(k, servos) + 1}"
    _need_attitude(s, "DataFlash", "ATT")
    events += _phase_mode_events(s)
    return RawLog(series=s.arrays(), raw_names=s.raw, events=events, vehicle=vehicle)


def _df_message(
    s: _Series,
    typ: str,
    m: Any,
    t: float,
    pwm_t: list[float],
    pwm_v: list[list[int]],
    events: list[Event],
    vehicle: dict[str, Any],
) -> None:
    inst = getattr(m, "I", 0)
    if inst not in (0, None):
        return  # the first instance of each sensor only
    if typ == "ATT":
        s.add("imu_roll_rad", t, m.Roll * DEG_TO_RAD, "ATT.Roll")
        s.add("imu_pitch_rad", t, m.Pitch * DEG_TO_RAD, "ATT.Pitch")
        s.add("imu_yaw_rad", t, (m.Yaw * DEG_TO_RAD) % _TWO_PI, "ATT.Yaw")
        s.add("fc_roll_cmd_rad", t, m.DesRoll * DEG_TO_RAD, "ATT.DesRoll")
        s.add("fc_pitch_cmd_rad", t, m.DesPitch * DEG_TO_RAD, "ATT.DesPitch")
    elif typ == "IMU":
        for ax in "XYZ":
            s.add(f"imu_a{ax.lower()}_mps2", t, getattr(m, f"Acc{ax}"), f"IMU.Acc{ax}")
        for ax, o in zip("XYZ", "pqr", strict=True):
            s.add(f"imu_{o}_radps", t, getattr(m, f"Gyr{ax}"), f"IMU.Gyr{ax}")
    elif typ == "MAG":
        for ax in "XYZ":
            s.add(f"mag_{ax.lower()}_gauss", t, getattr(m, f"Mag{ax}") * 1e-3, f"MAG.Mag{ax}")
    elif typ == "GPS":
        s.add("gps_lat_deg", t, m.Lat, "GPS.Lat")
        s.add("gps_lon_deg", t, m.Lng, "GPS.Lng")
        s.add("gps_alt_m", t, m.Alt, "GPS.Alt")
        c = m.GCrs * DEG_TO_RAD
        s.add("gps_vn_mps", t, m.Spd * math.cos(c), "GPS.Spd,GCrs")
        s.add("gps_ve_mps", t, m.Spd * math.sin(c), "GPS.Spd,GCrs")
        s.add("gps_vd_mps", t, m.VZ, "GPS.VZ")
        s.add("gps_satellites", t, m.NSats, "GPS.NSats")
        s.add("gps_fix_type", t, m.Status, "GPS.Status")
    elif typ == "GPA":
        s.add("gps_eph_m", t, m.HAcc, "GPA.HAcc")
        s.add("gps_epv_m", t, m.VAcc, "GPA.VAcc")
    elif typ == "BARO":
        s.add("baro_alt_m", t, alt_m_from_pressure_pa(m.Press), "BARO.Press")
    elif typ == "ARSP":
        s.add("air_diff_pressure_pa", t, m.DiffPress, "ARSP.DiffPress")
        s.add("fc_airspeed_mps", t, m.Airspeed, "ARSP.Airspeed")
    elif typ == "RCOU":
        pwm_t.append(t)
        pwm_v.append([getattr(m, f"C{i}", 0) or 0 for i in range(1, 15)])
    elif typ == "MODE":
        events.append(Event(t_s=t, kind=EventKind.fc_mode, name=str(m.Mode), data={"mode_num": int(m.ModeNum)}))
    elif typ == "MSG":
        events.append(Event(t_s=t, kind=EventKind.fc_text, name=str(m.Message)[:200]))
    elif typ == "UAVS":
        s.add("phase", t, m.Phase, "UAVS.Phase")
        s.add("mode", t, m.Mode, "UAVS.Mode")


# --------------------------------------------------------------------------------------- PX4 ULog


def _quat_to_euler(q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Hamilton quaternion (w, x, y, z), body FRD -> NED, to roll/pitch/yaw (ZYX)."""
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    roll = np.arctan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2.0 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return roll, pitch, yaw


def _check_ulog_framing(path: Path) -> None:
    """Every message's size header must lead exactly to the next one and the last end at the file's end."""
    with open(path, "rb") as f, mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as mm:
        size = len(mm)
        ofs = 16  # the file header
        if size < ofs:
            raise FlightImportError("truncated ULog: shorter than its 16-byte header")
        while ofs + 3 <= size:
            ofs += 3 + int.from_bytes(mm[ofs : ofs + 2], "little")
        if ofs != size:
            raise FlightImportError(f"truncated ULog: the last message ends {ofs - size} bytes past the end of file")


def read_ulog(path: Path, *, mapping_path: Path | None = None) -> RawLog:
    """A PX4 ULog."""
    servos = load_mapping(mapping_path).servos
    _check_ulog_framing(path)
    try:
        with _quiet():
            ulog = ULog(str(path))
    except Exception as exc:
        raise FlightImportError(f"not a readable ULog ({type(exc).__name__}: {' '.join(str(exc).split())})") from exc
    if ulog.file_corruption:
        raise FlightImportError("truncated or corrupt ULog: pyulog found a broken message")
    data: dict[str, dict[str, np.ndarray]] = {}
    for d in ulog.data_list:
        if d.multi_id == 0:
            data.setdefault(d.name, d.data)
    series: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    raw: dict[str, str] = {}

    def put(obs: str, t: np.ndarray, v: np.ndarray, name: str) -> None:
        series[obs] = (t, np.asarray(v, dtype=np.float64))
        raw[obs] = name

    att = data.get("vehicle_attitude")
    if att is None or "q[0]" not in att:
        raise FlightImportError("ULog without attitude: no vehicle_attitude topic (q)")
    t = att["timestamp"] * US_TO_S
    q = np.stack([att[f"q[{i}]"] for i in range(4)], axis=1).astype(np.float64)
    r, p, y = _quat_to_euler(q)
    put("imu_roll_rad", t, r, "vehicle_attitude.q")
    put("imu_pitch_rad", t, p, "vehicle_attitude.q")
    put("imu_yaw_rad", t, np.mod(y, _TWO_PI), "vehicle_attitude.q")
    sc = data.get("sensor_combined")
    if sc is not None:
        t = sc["timestamp"] * US_TO_S
        for i, o in enumerate("pqr"):
            put(f"imu_{o}_radps", t, sc[f"gyro_rad[{i}]"], f"sensor_combined.gyro_rad[{i}]")
        for i, ax in enumerate("xyz"):
            put(f"imu_a{ax}_mps2", t, sc[f"accelerometer_m_s2[{i}]"], f"sensor_combined.accelerometer_m_s2[{i}]")
    mag = data.get("vehicle_magnetometer")
    if mag is not None:
        t = mag["timestamp"] * US_TO_S
        for i, ax in enumerate("xyz"):
            put(f"mag_{ax}_gauss", t, mag[f"magnetometer_ga[{i}]"], f"vehicle_magnetometer.magnetometer_ga[{i}]")
    gname = "sensor_gps" if "sensor_gps" in data else "vehicle_gps_position"
    gps = data.get(gname)
    if gps is not None:
        t = gps["timestamp"] * US_TO_S
        if "latitude_deg" in gps:
            put("gps_lat_deg", t, gps["latitude_deg"], f"{gname}.latitude_deg")
            put("gps_lon_deg", t, gps["longitude_deg"], f"{gname}.longitude_deg")
            put("gps_alt_m", t, gps["altitude_msl_m"], f"{gname}.altitude_msl_m")
        else:
            put("gps_lat_deg", t, gps["lat"] * 1e-7, f"{gname}.lat")
            put("gps_lon_deg", t, gps["lon"] * 1e-7, f"{gname}.lon")
            put("gps_alt_m", t, gps["alt"] * MM_TO_M, f"{gname}.alt")
        for f, o in (
            ("vel_n_m_s", "gps_vn_mps"),
            ("vel_e_m_s", "gps_ve_mps"),
            ("vel_d_m_s", "gps_vd_mps"),
            ("eph", "gps_eph_m"),
            ("epv", "gps_epv_m"),
            ("fix_type", "gps_fix_type"),
            ("satellites_used", "gps_satellites"),
        ):
            if f in gps:
                put(o, t, gps[f], f"{gname}.{f}")
    dp = data.get("differential_pressure")
    if dp is not None:
        f = "differential_pressure_pa" if "differential_pressure_pa" in dp else "differential_pressure_filtered_pa"
        put("air_diff_pressure_pa", dp["timestamp"] * US_TO_S, dp[f], f"differential_pressure.{f}")
    asp = data.get("airspeed")
    if asp is not None:
        put(
            "fc_airspeed_mps",
            asp["timestamp"] * US_TO_S,
            asp["indicated_airspeed_m_s"],
            "airspeed.indicated_airspeed_m_s",
        )
    ad = data.get("vehicle_air_data")
    if ad is not None:
        put("baro_alt_m", ad["timestamp"] * US_TO_S, ad["baro_alt_meter"], "vehicle_air_data.baro_alt_meter")
    ao = data.get("actuator_outputs")
    if ao is not None:
        t = ao["timestamp"] * US_TO_S
        pwm = {i: ao[f"output[{i}]"].astype(np.float64) for i in range(16) if f"output[{i}]" in ao}
        for k, v in pwm_to_commands(pwm, servos).items():
            put(k, t, v, f"actuator_outputs.output[{_servo_index(k, servos)}]")
    events: list[Event] = []
    us = data.get("uavsim_status")
    if us is not None:
        t = us["timestamp"] * US_TO_S
        put("phase", t, us["phase"], "uavsim_status.phase")
        put("mode", t, us["mode"], "uavsim_status.mode")
        events += _code_events(t, us["phase"], EventKind.phase, tuple(PHASE_ORDER))
        events += _code_events(t, us["mode"], EventKind.mode, tuple(m.value for m in MODE_ORDER))[1:]
    vs = data.get("vehicle_status")
    if vs is not None and "nav_state" in vs:
        t = vs["timestamp"] * US_TO_S
        last = None
        for ti, ns in zip(t, vs["nav_state"], strict=True):
            if int(ns) != last:
                events.append(
                    Event(t_s=float(ti), kind=EventKind.fc_mode, name=str(int(ns)), data={"nav_state": int(ns)})
                )
            last = int(ns)
    for lm in ulog.logged_messages:
        events.append(Event(t_s=lm.timestamp * US_TO_S, kind=EventKind.fc_text, name=str(lm.message)[:200]))
    vehicle = {k: str(v) for k, v in ulog.msg_info_dict.items() if k in ("sys_name", "ver_hw", "ver_sw", "sys_uuid")}
    return RawLog(series=series, raw_names=raw, events=events, vehicle=vehicle)


# --------------------------------------------------------------------------------------- CSV / Parquet


def read_table(path: Path, *, fmt: str, mapping_path: Path) -> RawLog:
    """A CSV or Parquet table whose columns a mapping file names."""
    mapping: MappingFile = load_mapping(mapping_path)
    if mapping.time is None:
        raise FlightImportError(f"mapping {mapping_path}: a {fmt} file needs `time` (the time column)")
    if not mapping.columns:
        raise FlightImportError(f"mapping {mapping_path}: `columns` is empty")
    try:
        table = pq.read_table(path) if fmt == "parquet" else pcsv.read_csv(path)
    except (pa.ArrowInvalid, OSError) as exc:
        raise FlightImportError(f"not a readable {fmt} file ({' '.join(str(exc).split())[:200]})") from exc
    names = set(table.column_names)
    wanted = [mapping.time.source, *(c.source for c in mapping.columns)]
    missing = [n for n in wanted if n not in names]
    if missing:
        raise FlightImportError(f"{fmt} file lacks the mapped columns: {', '.join(missing)}")

    def col(name: str) -> np.ndarray:
        try:
            return table.column(name).to_numpy(zero_copy_only=False).astype(np.float64)
        except (ValueError, TypeError, pa.ArrowInvalid) as exc:
            raise FlightImportError(f"{fmt} column {name!r} is not numeric") from exc

    t = col(mapping.time.source) * {"s": 1.0, "ms": 1e-3, "us": 1e-6}[mapping.time.unit]
    series: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    raw: dict[str, str] = {}
    for c in mapping.columns:
        v = (col(c.source) * c.scale + c.offset) * c.factor()
        if c.observable == "imu_yaw_rad":
            v = _wrap_2pi(v)
        series[c.observable] = (t, v)
        raw[c.observable] = c.source
    missing_att = [n for n in ATTITUDE if n not in series]
    if missing_att:
        raise FlightImportError(f"{fmt} mapping gives no attitude: map {', '.join(missing_att)}")
    events: list[Event] = []
    if "phase" in series:
        events += _code_events(t, series["phase"][1], EventKind.phase, tuple(PHASE_ORDER))
    if "mode" in series:
        events += _code_events(t, series["mode"][1], EventKind.mode, tuple(m.value for m in MODE_ORDER))[1:]
    return RawLog(series=series, raw_names=raw, events=events)
