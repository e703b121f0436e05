"""A flown run written as a flight log: MAVLink tlog, DataFlash `.bin`, ULog, CSV (docs/flights.md §5).

What a real vehicle would have logged: the sensed, reported and commanded channels of a run (never its
truth), each in its format's own messages, units and resolution. The importer reads them back; the round
trip is the importer's test and lets a simulated run stand in for a flight in the validation tools.
Servo commands go out as PWM through a `ChannelMap` (the same map the importer uses to read them).
"""

from __future__ import annotations

import json
import math
import struct
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.csv as pcsv
from pymavlink.dialects.v20 import common as mavlink

from sim_worker.diagnosis.observables import OBSERVABLE_BY_NAME, OBSERVABLE_NAMES
from sim_worker.flights.mapping import unit_factor
from sim_worker.flights.readers import UAV_MODE_KEY, UAV_PHASE_KEY
from sim_worker.hil.channels import ChannelMap
from sim_worker.hil.mavout import CUSTOM_MODE_OF, MODE_AUTO, MODE_TAKEOFF
from sim_worker.specs.common import MODE_ORDER, PHASE_ORDER, FlightMode, Phase
from sim_worker.units import (
    CDEG_TO_RAD,
    M_TO_CM,
    M_TO_MM,
    PA_TO_HPA,
    RAD_TO_DEG,
    S_TO_US,
    pressure_pa_from_alt_m,
)

SURFACES = (
    "cmd_front_left_aileron_rad",
    "cmd_front_right_aileron_rad",
    "cmd_left_ruddervator_rad",
    "cmd_right_ruddervator_rad",
)
WALL_BASE_S = 1_780_000_000.0  # the tlog's receive stamps start here (a fixed date: the same run, the same bytes)


def commands_to_pwm(cols: Mapping[str, np.ndarray], servos: ChannelMap, n_out: int = 16) -> np.ndarray:
    """cmd_ columns -> PWM (µs, rows x outputs), the inverse of `readers.pwm_to_commands`."""
    n = len(cols["t_s"])
    r = servos.pwm
    half = (r.max_us - r.min_us) * 0.5
    out = np.full((n, n_out), r.trim_us, dtype=np.int64)
    for name, ch in zip(SURFACES, servos.surfaces(), strict=True):
        c = np.clip(np.asarray(cols[name]) / ch.full_scale_rad, -1.0, 1.0)
        out[:, ch.index] = np.round(r.trim_us + (-c if ch.reversed else c) * half)
    th = servos.throttle
    u = np.asarray(cols["cmd_throttle_norm"], dtype=np.float64)
    c = u * 2.0 - 1.0 if th.bipolar else u
    c = -c if th.reversed else c
    u = (c + 1.0) * 0.5 if th.bipolar else c
    out[:, th.index] = np.round(r.min_us + u * (r.max_us - r.min_us))
    return out


def _pwm_float(cols: Mapping[str, np.ndarray], servos: ChannelMap, n_out: int = 16) -> np.ndarray:
    """As `commands_to_pwm` without rounding (ULog's actuator_outputs are floats)."""
    n = len(cols["t_s"])
    r = servos.pwm
    half = (r.max_us - r.min_us) * 0.5
    out = np.full((n, n_out), float(r.trim_us))
    for name, ch in zip(SURFACES, servos.surfaces(), strict=True):
        c = np.clip(np.asarray(cols[name]) / ch.full_scale_rad, -1.0, 1.0)
        out[:, ch.index] = r.trim_us + (-c if ch.reversed else c) * half
    th = servos.throttle
    out[:, th.index] = r.min_us + np.asarray(cols["cmd_throttle_norm"]) * (r.max_us - r.min_us)
    return out


def _custom_mode(phase: int, mode: int) -> int:
    fm = MODE_ORDER[mode] if 0 <= mode < len(MODE_ORDER) else FlightMode.nominal
    if fm in CUSTOM_MODE_OF:
        return CUSTOM_MODE_OF[fm]
    ph = PHASE_ORDER[phase] if 0 <= phase < len(PHASE_ORDER) else Phase.level
    return MODE_TAKEOFF if ph is Phase.launch else MODE_AUTO


# --------------------------------------------------------------------------------------- tlog


def write_tlog(cols: Mapping[str, np.ndarray], path: Path, *, servos: ChannelMap | None = None) -> int:
    """The run's observable channels as a MAVLink v2 tlog, every message at every recorded row; frames written."""
    servos = servos or ChannelMap()
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    c = {k: np.asarray(v) for k, v in cols.items()}
    t = c["t_s"]
    pwm = commands_to_pwm(c, servos)
    stamp = struct.Struct(">Q")
    frames = 0
    last_hb = -math.inf
    last_cm = None
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "wb") as f:

        def put(msg: object, ts: float) -> None:
            nonlocal frames
            f.write(stamp.pack(round((WALL_BASE_S + ts) * S_TO_US)) + msg.pack(mav))  # type: ignore[attr-defined]
            frames += 1

        for i in range(t.size):
            ts = float(t[i])
            ms = round(ts * 1e3)
            us = round(ts * S_TO_US)
            phase, mode = int(c["phase"][i]), int(c["mode"][i])
            cm = _custom_mode(phase, mode)
            if ts - last_hb >= 1.0 or cm != last_cm:
                put(
                    mav.heartbeat_encode(
                        mavlink.MAV_TYPE_FIXED_WING,
                        mavlink.MAV_AUTOPILOT_GENERIC,
                        mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mavlink.MAV_MODE_FLAG_SAFETY_ARMED,
                        cm,
                        mavlink.MAV_STATE_ACTIVE,
                    ),
                    ts,
                )
                last_hb, last_cm = ts, cm
            put(mav.named_value_int_encode(ms, UAV_PHASE_KEY.encode(), phase), ts)
            put(mav.named_value_int_encode(ms, UAV_MODE_KEY.encode(), mode), ts)
            yaw = math.remainder(float(c["imu_yaw_rad"][i]), 2.0 * math.pi)
            put(
                mav.attitude_encode(
                    ms,
                    c["imu_roll_rad"][i],
                    c["imu_pitch_rad"][i],
                    yaw,
                    c["imu_p_radps"][i],
                    c["imu_q_radps"][i],
                    c["imu_r_radps"][i],
                ),
                ts,
            )
            baro = float(c["baro_alt_m"][i])
            put(
                mav.highres_imu_encode(
                    us,
                    c["imu_ax_mps2"][i],
                    c["imu_ay_mps2"][i],
                    c["imu_az_mps2"][i],
                    c["imu_p_radps"][i],
                    c["imu_q_radps"][i],
                    c["imu_r_radps"][i],
                    c["mag_x_gauss"][i],
                    c["mag_y_gauss"][i],
                    c["mag_z_gauss"][i],
                    pressure_pa_from_alt_m(baro) * PA_TO_HPA,
                    c["air_diff_pressure_pa"][i] * PA_TO_HPA,
                    baro,
                    15.0,
                    0x1FFF,
                ),
                ts,
            )
            vn, ve = float(c["gps_vn_mps"][i]), float(c["gps_ve_mps"][i])
            cog = round(math.atan2(ve, vn) % (2.0 * math.pi) / CDEG_TO_RAD) % 36000
            eph = float(c["gps_eph_m"][i])
            epv = float(c["gps_epv_m"][i]) if "gps_epv_m" in c else math.nan
            put(
                mav.gps_raw_int_encode(
                    us,
                    int(c["gps_fix_type"][i]),
                    round(c["gps_lat_deg"][i] * 1e7),
                    round(c["gps_lon_deg"][i] * 1e7),
                    round(c["gps_alt_m"][i] * M_TO_MM),
                    min(65534, round(eph * M_TO_CM)),
                    65535 if not math.isfinite(epv) else min(65534, round(epv * M_TO_CM)),
                    min(65534, round(math.hypot(vn, ve) * M_TO_CM)),
                    cog,
                    int(c["gps_satellites"][i]),
                ),
                ts,
            )
            put(
                mav.servo_output_raw_encode(
                    us % (1 << 32), 0, *(int(x) for x in pwm[i, :8]), *(int(x) for x in pwm[i, 8:16])
                ),
                ts,
            )
            if "nav_alt_agl_m" in c:
                put(
                    mav.global_position_int_encode(
                        ms,
                        round(c["gps_lat_deg"][i] * 1e7),
                        round(c["gps_lon_deg"][i] * 1e7),
                        round(c["gps_alt_m"][i] * M_TO_MM),
                        round(c["nav_alt_agl_m"][i] * M_TO_MM),
                        round(vn * M_TO_CM),
                        round(ve * M_TO_CM),
                        round(-c["nav_climb_rate_mps"][i] * M_TO_CM),
                        round(float(c["imu_yaw_rad"][i]) * RAD_TO_DEG * 100) % 36000,
                    ),
                    ts,
                )
            if "fc_alt_cmd_agl_m" in c and "nav_alt_agl_m" in c:
                put(
                    mav.nav_controller_output_encode(
                        c["fc_roll_cmd_rad"][i] * RAD_TO_DEG,
                        c["fc_pitch_cmd_rad"][i] * RAD_TO_DEG,
                        0,
                        0,
                        min(65535, round(c["fc_target_distance_m"][i])),
                        c["fc_alt_cmd_agl_m"][i] - c["nav_alt_agl_m"][i],
                        c["fc_airspeed_cmd_mps"][i] - c["fc_airspeed_mps"][i],
                        0.0,
                    ),
                    ts,
                )
            if "fc_airspeed_mps" in c:
                put(
                    mav.vfr_hud_encode(
                        c["fc_airspeed_mps"][i],
                        math.hypot(vn, ve),
                        round(float(c["imu_yaw_rad"][i]) * RAD_TO_DEG) % 360,
                        round(float(c["cmd_throttle_norm"][i]) * 100),
                        baro,
                        float(c.get("nav_climb_rate_mps", np.zeros(t.size))[i]),
                    ),
                    ts,
                )
    return frames


def _obs(cols: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The observable channels among a run's columns (what a vehicle logs), as float arrays."""
    return {k: np.asarray(v, dtype=np.float64) for k, v in cols.items() if k in OBSERVABLE_NAMES}


# --------------------------------------------------------------------------------------- DataFlash

# ArduPilot's own layouts (name, format, columns) for the messages we write; UAVS is uavsim's phase/mode
DF_FORMATS: dict[str, tuple[int, str, str]] = {
    "ATT": (1, "QccccCCCCB", "TimeUS,DesRoll,Roll,DesPitch,Pitch,DesYaw,Yaw,ErrRP,ErrYaw,AEKF"),
    "IMU": (2, "QBffffffIIfBBHH", "TimeUS,I,GyrX,GyrY,GyrZ,AccX,AccY,AccZ,EG,EA,T,GH,AH,GHz,AHz"),
    "MAG": (3, "QBhhhhhhhhhBI", "TimeUS,I,MagX,MagY,MagZ,OfsX,OfsY,OfsZ,MOX,MOY,MOZ,Health,S"),
    "GPS": (4, "QBBIHBcLLeffffB", "TimeUS,I,Status,GMS,GWk,NSats,HDop,Lat,Lng,Alt,Spd,GCrs,VZ,Yaw,U"),
    "GPA": (5, "QBCCCCfBIH", "TimeUS,I,VDop,HAcc,VAcc,SAcc,YAcc,VV,SMS,Delta"),
    "BARO": (6, "QBfffcfIffB", "TimeUS,I,Alt,Press,Temp,CRt,SMS,Offset,GndTemp,Health"),
    "ARSP": (7, "QBffcffBBffB", "TimeUS,I,Airspeed,DiffPress,Temp,RawPress,Offset,U,H,Hp,TR,Pri"),
    "RCOU": (8, "QHHHHHHHHHHHHHH", "TimeUS,C1,C2,C3,C4,C5,C6,C7,C8,C9,C10,C11,C12,C13,C14"),
    "MODE": (9, "QMBB", "TimeUS,Mode,ModeNum,Rsn"),
    "MSG": (10, "QZ", "TimeUS,Message"),
    "UAVS": (11, "QBB", "TimeUS,Phase,Mode"),
}
_DF_STRUCT = {"a": "64s", "b": "b", "B": "B", "h": "h", "H": "H", "i": "i", "I": "I", "f": "f", "n": "4s",
              "N": "16s", "Z": "64s", "c": "h", "C": "H", "e": "i", "E": "I", "L": "i", "d": "d", "M": "B",
              "q": "q", "Q": "Q"}  # fmt: skip
_DF_HEAD = b"\xa3\x95"


def _df_struct(fmt: str) -> struct.Struct:
    return struct.Struct("<" + "".join(_DF_STRUCT[ch] for ch in fmt))


def write_dataflash(cols: Mapping[str, np.ndarray], path: Path, *, servos: ChannelMap | None = None) -> int:
    """The run's observables as an ArduPilot DataFlash binary log (FMT first); messages written."""
    servos = servos or ChannelMap()
    c = _obs(cols)
    t = c["t_s"]
    pwm = commands_to_pwm(c, servos, n_out=14)
    structs = {name: _df_struct(f) for name, (_, f, _) in DF_FORMATS.items()}
    fmt_struct = _df_struct("BBnNZ")
    out = bytearray()
    count = 0

    def put(name: str, *values: object) -> None:
        nonlocal count
        mid = DF_FORMATS[name][0]
        out.extend(_DF_HEAD + bytes([mid]) + structs[name].pack(*values))
        count += 1

    out.extend(
        _DF_HEAD
        + b"\x80"
        + fmt_struct.pack(128, 3 + fmt_struct.size, b"FMT", b"BBnNZ", b"Type,Length,Name,Format,Columns")
    )
    for name, (mid, f, labels) in DF_FORMATS.items():
        out.extend(
            _DF_HEAD
            + b"\x80"
            + fmt_struct.pack(mid, 3 + structs[name].size, name.encode(), f.encode(), labels.encode())
        )
    last_mode = None
    for i in range(t.size):
        us = round(float(t[i]) * S_TO_US)
        roll, pitch = c["imu_roll_rad"][i] * RAD_TO_DEG, c["imu_pitch_rad"][i] * RAD_TO_DEG
        yaw = (c["imu_yaw_rad"][i] * RAD_TO_DEG) % 360.0
        droll = c.get("fc_roll_cmd_rad", c["imu_roll_rad"])[i] * RAD_TO_DEG
        dpitch = c.get("fc_pitch_cmd_rad", c["imu_pitch_rad"])[i] * RAD_TO_DEG
        put(
            "ATT",
            us,
            round(droll * 100),
            round(roll * 100),
            round(dpitch * 100),
            round(pitch * 100),
            round(yaw * 100) % 36000,
            round(yaw * 100) % 36000,
            0,
            0,
            1,
        )
        put(
            "IMU",
            us,
            0,
            c["imu_p_radps"][i],
            c["imu_q_radps"][i],
            c["imu_r_radps"][i],
            c["imu_ax_mps2"][i],
            c["imu_ay_mps2"][i],
            c["imu_az_mps2"][i],
            0,
            0,
            25.0,
            1,
            1,
            400,
            400,
        )
        put("MAG", us, 0, *(round(c[f"mag_{a}_gauss"][i] * 1e3) for a in "xyz"), 0, 0, 0, 0, 0, 0, 1, 0)
        vn, ve = float(c["gps_vn_mps"][i]), float(c["gps_ve_mps"][i])
        put(
            "GPS",
            us,
            0,
            int(c["gps_fix_type"][i]),
            0,
            0,
            int(c["gps_satellites"][i]),
            100,
            round(c["gps_lat_deg"][i] * 1e7),
            round(c["gps_lon_deg"][i] * 1e7),
            round(c["gps_alt_m"][i] * 100),
            math.hypot(vn, ve),
            math.degrees(math.atan2(ve, vn)) % 360.0,
            float(c.get("gps_vd_mps", t * 0)[i]),
            0.0,
            1,
        )
        epv = float(c["gps_epv_m"][i]) if "gps_epv_m" in c else 99.99
        put(
            "GPA",
            us,
            0,
            100,
            min(65535, round(c["gps_eph_m"][i] * 100)),
            min(65535, round(epv * 100)),
            50,
            0,
            1,
            0,
            200,
        )
        p = pressure_pa_from_alt_m(float(c["baro_alt_m"][i]))
        put("BARO", us, 0, float(c["baro_alt_m"][i] - c["baro_alt_m"][0]), p, 15.0, 0, 0, 0, 0.0, 15.0, 1)
        put(
            "ARSP",
            us,
            0,
            float(c.get("fc_airspeed_mps", t * 0)[i]),
            c["air_diff_pressure_pa"][i],
            1500,
            c["air_diff_pressure_pa"][i],
            0.0,
            1,
            1,
            1.0,
            0.0,
            1,
        )
        put("RCOU", us, *(int(x) for x in pwm[i]))
        phase, mode = int(c["phase"][i]), int(c["mode"][i])
        put("UAVS", us, phase, mode)
        cm = _custom_mode(phase, mode)
        if cm != last_mode:
            put("MODE", us, cm, cm, 10)
            last_mode = cm
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(bytes(out))
    return count


# --------------------------------------------------------------------------------------- ULog

_ULOG_TYPES = {"int8_t": "b", "uint8_t": "B", "int16_t": "h", "uint16_t": "H", "int32_t": "i", "uint32_t": "I",
               "int64_t": "q", "uint64_t": "Q", "float": "f", "double": "d", "bool": "?", "char": "c"}  # fmt: skip
# PX4 topic layouts (the fields we fill; PX4 has more); uavsim_status is uavsim's phase/mode
ULOG_TOPICS: dict[str, list[tuple[str, str]]] = {
    "vehicle_attitude": [("uint64_t", "timestamp"), ("float[4]", "q")],
    "sensor_combined": [("uint64_t", "timestamp"), ("float[3]", "gyro_rad"), ("float[3]", "accelerometer_m_s2")],
    "vehicle_magnetometer": [("uint64_t", "timestamp"), ("float[3]", "magnetometer_ga")],
    "sensor_gps": [("uint64_t", "timestamp"), ("int32_t", "lat"), ("int32_t", "lon"), ("int32_t", "alt"),
                   ("float", "eph"), ("float", "epv"), ("float", "vel_n_m_s"), ("float", "vel_e_m_s"),
                   ("float", "vel_d_m_s"), ("uint8_t", "fix_type"), ("uint8_t", "satellites_used")],
    "differential_pressure": [("uint64_t", "timestamp"), ("float", "differential_pressure_pa")],
    "airspeed": [("uint64_t", "timestamp"), ("float", "indicated_airspeed_m_s")],
    "vehicle_air_data": [("uint64_t", "timestamp"), ("float", "baro_alt_meter")],
    "actuator_outputs": [("uint64_t", "timestamp"), ("uint32_t", "noutputs"), ("float[16]", "output")],
    "vehicle_status": [("uint64_t", "timestamp"), ("uint8_t", "nav_state")],
    "uavsim_status": [("uint64_t", "timestamp"), ("uint8_t", "phase"), ("uint8_t", "mode")],
}  # fmt: skip


def _ulog_struct(fields: list[tuple[str, str]]) -> struct.Struct:
    code = "<"
    for typ, _ in fields:
        base, _, n = typ.partition("[")
        count = int(n[:-1]) if n else 1
        code += f"{count}{_ULOG_TYPES[base]}" if count > 1 else _ULOG_TYPES[base]
    return struct.Struct(code)


def _ulog_msg(kind: bytes, body: bytes) -> bytes:
    return struct.pack("<HB", len(body), kind[0]) + body


def euler_to_quat(roll: np.ndarray, pitch: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """ZYX Euler angles -> Hamilton quaternion (w, x, y, z), body FRD -> NED (PX4's vehicle_attitude.q)."""
    cr, sr = np.cos(roll / 2), np.sin(roll / 2)
    cp, sp = np.cos(pitch / 2), np.sin(pitch / 2)
    cy, sy = np.cos(yaw / 2), np.sin(yaw / 2)
    return np.stack(
        [cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
         cr * cp * sy - sr * sp * cy], axis=1)  # fmt: skip


def write_ulog(cols: Mapping[str, np.ndarray], path: Path, *, servos: ChannelMap | None = None) -> int:
    """The run's observables as a PX4 ULog (file format version 1, docs.px4.io "ULog File Format")."""
    servos = servos or ChannelMap()
    c = _obs(cols)
    t = c["t_s"]
    n = t.size
    ts = np.round(t * S_TO_US).astype(np.int64) + 1_000_000  # PX4 stamps from boot; the log starts 1 s in
    out = bytearray(b"ULog\x01\x12\x35" + b"\x01" + struct.pack("<Q", int(ts[0])))
    out += _ulog_msg(b"B", bytes(8) + bytes(8) + bytes(24))  # flag bits: no compat/incompat flags, no appendix
    info_key = b"char[6] sys_name"
    out += _ulog_msg(b"I", bytes([len(info_key)]) + info_key + b"uavsim")
    structs = {}
    for name, fields in ULOG_TOPICS.items():
        out += _ulog_msg(b"F", (name + ":" + "".join(f"{ty} {fn};" for ty, fn in fields)).encode())
        structs[name] = _ulog_struct(fields)
    ids = {name: i for i, name in enumerate(ULOG_TOPICS)}
    for name, i in ids.items():
        out += _ulog_msg(b"A", struct.pack("<BH", 0, i) + name.encode())
    q = euler_to_quat(c["imu_roll_rad"], c["imu_pitch_rad"], c["imu_yaw_rad"])
    pwm = _pwm_float(c, servos)
    zeros = np.zeros(n)
    count = 0
    last_ns = None

    def put(name: str, *values: object) -> None:
        nonlocal out, count
        out += _ulog_msg(b"D", struct.pack("<H", ids[name]) + structs[name].pack(*values))
        count += 1

    for i in range(n):
        s = int(ts[i])
        put("vehicle_attitude", s, *q[i])
        put(
            "sensor_combined",
            s,
            c["imu_p_radps"][i],
            c["imu_q_radps"][i],
            c["imu_r_radps"][i],
            c["imu_ax_mps2"][i],
            c["imu_ay_mps2"][i],
            c["imu_az_mps2"][i],
        )
        put("vehicle_magnetometer", s, c["mag_x_gauss"][i], c["mag_y_gauss"][i], c["mag_z_gauss"][i])
        put(
            "sensor_gps",
            s,
            round(c["gps_lat_deg"][i] * 1e7),
            round(c["gps_lon_deg"][i] * 1e7),
            round(c["gps_alt_m"][i] * M_TO_MM),
            c["gps_eph_m"][i],
            c.get("gps_epv_m", zeros)[i],
            c["gps_vn_mps"][i],
            c["gps_ve_mps"][i],
            c.get("gps_vd_mps", zeros)[i],
            int(c["gps_fix_type"][i]),
            int(c["gps_satellites"][i]),
        )
        put("differential_pressure", s, c["air_diff_pressure_pa"][i])
        if "fc_airspeed_mps" in c:
            put("airspeed", s, c["fc_airspeed_mps"][i])
        put("vehicle_air_data", s, c["baro_alt_m"][i])
        put("actuator_outputs", s, 16, *pwm[i])
        phase, mode = int(c["phase"][i]), int(c["mode"][i])
        put("uavsim_status", s, phase, mode)
        ns = 3 if mode == 0 else 0  # PX4 nav_state: 3 AUTO_MISSION, 0 MANUAL (the computer's fallback)
        if ns != last_ns:
            put("vehicle_status", s, ns)
            last_ns = ns
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(bytes(out))
    return count


# --------------------------------------------------------------------------------------- CSV


def write_csv(cols: Mapping[str, np.ndarray], path: Path, mapping_path: Path) -> int:
    """The run's observables as a CSV whose columns carry other tools' names and units, plus its mapping file.

    Angles in degrees, speeds in knots, pressure in hPa: the mapping file says so, the importer converts back.
    """
    c = _obs(cols)
    alt_units = {"rad": "deg", "m/s": "kt", "Pa": "hPa", "rad/s": "deg/s", "gauss": "mgauss"}
    table: dict[str, np.ndarray] = {"time_ms": np.round(c["t_s"] * 1e3)}
    columns = []
    for name, v in c.items():
        if name == "t_s":
            continue
        unit = OBSERVABLE_BY_NAME[name].unit
        src_unit = alt_units.get(unit, unit)
        table[f"src_{name}"] = v / unit_factor(src_unit, unit)
        columns.append({"source": f"src_{name}", "observable": name, "unit": src_unit})
    pcsv.write_csv(pa.table(table), path)
    mapping_path.write_text(json.dumps({"time": {"source": "time_ms", "unit": "ms"}, "columns": columns}, indent=2))
    return int(c["t_s"].size)
