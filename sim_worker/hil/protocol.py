"""The PX4 simulator MAVLink API in both directions, with pymavlink's own dialect classes.

Wire units (MAVLink common.xml) <-> the packets' SI (conversion constants in `sim_worker.units`):

| message | field | wire | SI |
|---|---|---|---|
| HIL_SENSOR | x/y/zacc, x/y/zgyro, x/y/zmag | m/s², rad/s, gauss (float) | same |
| | abs_pressure, diff_pressure | hPa (float) | hPa |
| | pressure_alt, temperature | m, °C (float) | same |
| | fields_updated | HIL_SENSOR_UPDATED_FLAGS, bits 0-12 | same bits |
| HIL_GPS | lat, lon | degE7 (int32) | deg |
| | alt | mm MSL (int32) | m |
| | eph, epv | cm (uint16; 65535 unknown) | m |
| | vel, vn, ve, vd | cm/s | m/s |
| | cog | cdeg 0..35999 (65535 unknown) | rad |
| HIL_STATE_QUATERNION | attitude_quaternion | w, x, y, z (NED -> FRD) | roll/pitch/yaw rad |
| | rollspeed..yawspeed | rad/s | rad/s |
| | lat, lon, alt | degE7, mm | deg, m |
| | vx, vy, vz | cm/s NED (int16) | m/s |
| | ind/true_airspeed | cm/s (uint16) | m/s |
| | x/y/zacc | mG (int16) | m/s² |
| ATTITUDE (simulator -> FC) | roll, pitch, yaw, rates | rad, rad/s | the AHRS attitude of SensorPacket |
| HIL_ACTUATOR_CONTROLS | controls[16] | -1..1 (throttle 0..1) | rad / 0..1 by the channel map |

HIL_SENSOR has no attitude field: the reference IMU's AHRS attitude (which IMU faults act on) travels in an
ATTITUDE message sent with every HIL_SENSOR; `fields_updated` bit 31 (ours, not a MAVLink bit) is kept
on the wire so the flight computer knows whether the AHRS output is fresh.

Platform-private traffic uses standard messages: events (phase/mode/detection, from the FC) and the run
start/end (from the simulator) are JSON text `uavsim:{...}` in chunked STATUSTEXT (MAVLink 2 `id` /
`chunk_seq`); the flight computer's estimates and targets (the engine's `fc_*`/`nav_*` columns) travel in
DEBUG_FLOAT_ARRAY named `uavsim_fc`. A third-party flight computer ignores both.

The messages of every lockstep tick are packed straight from the packets (`pack_*` -> `wire.Packed`) and read
from their fields in wire order (`decode_*` take `wire.Values` or pymavlink's objects alike): the order is the
class's `ordered_fieldnames` (MAVLink sorts the base fields by size, extensions last), written out at each
function; `encode_*` give the same message as pymavlink's object.
"""

import json
import math
from typing import Any, TypeAlias

from pymavlink.dialects.v20 import common as mavlink

from sim_worker.fcc.packets import GpsPacket, SensorPacket
from sim_worker.hil.wire import Packed, wire_fields
from sim_worker.sensors.truth import Truth
from sim_worker.units import (
    CDEG_TO_RAD,
    CM_TO_M,
    DEGE7,
    M_TO_CM,
    M_TO_MM,
    MG_TO_MPS2,
    MM_TO_M,
    MPS2_TO_MG,
    RAD_TO_CDEG,
    S_TO_US,
    US_TO_S,
    wrap_2pi,
)

MAV = mavlink
MAVLinkMessage: TypeAlias = mavlink.MAVLink_message
LOCKSTEP_FLAG = mavlink.HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP
ARMED_FLAG = mavlink.MAV_MODE_FLAG_SAFETY_ARMED
HIL_FLAG = mavlink.MAV_MODE_FLAG_HIL_ENABLED
UINT16_MAX = 65535
INT16_MAX = 32767
INT32_MAX = 2**31 - 1
FC_ARRAY_NAME = "uavsim_fc"
TEXT_PREFIX = "uavsim:"
STATUSTEXT_LEN = 50
SIM_SYSID, SIM_COMPID = 1, 51  # the simulator (HIL bridge)
FC_SYSID, FC_COMPID = 1, mavlink.MAV_COMP_ID_AUTOPILOT1


def new_mav(sysid: int, compid: int) -> mavlink.MAVLink:
    """A MAVLink 2 encoder/decoder (no file: we pack and parse buffers ourselves)."""
    mav = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=compid)
    mav.robust_parsing = True
    return mav


def _i(x: float, lo: int, hi: int) -> int:
    """Round and clamp to an integer field's range (NaN -> 0)."""
    if x != x:
        return 0
    v = round(x)
    return lo if v < lo else hi if v > hi else v


def t_us(t_s: float) -> int:
    """Simulated seconds -> time_usec."""
    return round(t_s * S_TO_US)


# --------------------------------------------------------------------------------------- sensors


_HIL_SENSOR = mavlink.MAVLink_hil_sensor_message
_ATTITUDE = mavlink.MAVLink_attitude_message
_HIL_GPS = mavlink.MAVLink_hil_gps_message
_HIL_STATE = mavlink.MAVLink_hil_state_quaternion_message
_ACTUATORS = mavlink.MAVLink_hil_actuator_controls_message
_FLOAT_ARRAY = mavlink.MAVLink_debug_float_array_message


def pack_hil_sensor(s: SensorPacket) -> Packed:
    """SensorPacket -> HIL_SENSOR (all SI-compatible floats; pressure in hPa)."""
    payload = _HIL_SENSOR.unpacker.pack(  # wire order: time_usec, 13 floats, fields_updated, id (extension)
        t_us(s.time_s),
        s.xacc_mps2,
        s.yacc_mps2,
        s.zacc_mps2,
        s.xgyro_radps,
        s.ygyro_radps,
        s.zgyro_radps,
        s.xmag_gauss,
        s.ymag_gauss,
        s.zmag_gauss,
        s.abs_pressure_hpa,
        s.diff_pressure_hpa,
        s.pressure_alt_m,
        s.temperature_c,
        s.fields_updated & 0xFFFFFFFF,
        0,
    )
    return Packed(_HIL_SENSOR, payload)


def encode_hil_sensor(mav: mavlink.MAVLink, s: SensorPacket) -> MAVLinkMessage:
    """SensorPacket -> HIL_SENSOR as pymavlink's object."""
    return pack_hil_sensor(s).message()


def decode_hil_sensor(m: Any, s: SensorPacket) -> None:
    """HIL_SENSOR -> SensorPacket (attitude untouched: it comes in ATTITUDE)."""
    t, xa, ya, za, xg, yg, zg, xm, ym, zm, p_abs, p_diff, p_alt, temp, updated = wire_fields(m)[:15]
    s.time_s = t * US_TO_S
    s.xacc_mps2, s.yacc_mps2, s.zacc_mps2 = xa, ya, za
    s.xgyro_radps, s.ygyro_radps, s.zgyro_radps = xg, yg, zg
    s.xmag_gauss, s.ymag_gauss, s.zmag_gauss = xm, ym, zm
    s.abs_pressure_hpa = p_abs
    s.diff_pressure_hpa = p_diff
    s.pressure_alt_m = p_alt
    s.temperature_c = temp
    s.fields_updated = updated


def pack_ahrs(s: SensorPacket) -> Packed:
    """The AHRS attitude of SensorPacket -> ATTITUDE (rates: the same gyro as HIL_SENSOR)."""
    payload = _ATTITUDE.unpacker.pack(  # wire order as declared: time_boot_ms, roll, pitch, yaw, 3 rates
        t_us(s.time_s) // 1000 & 0xFFFFFFFF,
        s.roll_rad,
        s.pitch_rad,
        s.yaw_rad,
        s.xgyro_radps,
        s.ygyro_radps,
        s.zgyro_radps,
    )
    return Packed(_ATTITUDE, payload)


def encode_ahrs(mav: mavlink.MAVLink, s: SensorPacket) -> MAVLinkMessage:
    """The AHRS attitude as ATTITUDE, pymavlink's object."""
    return pack_ahrs(s).message()


def decode_ahrs(m: Any, s: SensorPacket) -> None:
    """ATTITUDE -> the AHRS attitude of SensorPacket."""
    s.roll_rad, s.pitch_rad, s.yaw_rad = wire_fields(m)[1:4]


# --------------------------------------------------------------------------------------- GPS


def pack_hil_gps(g: GpsPacket) -> Packed:
    """GpsPacket -> HIL_GPS (degE7, mm, cm, cm/s, cdeg)."""
    cog = _i(wrap_2pi(g.cog_rad) * RAD_TO_CDEG, 0, 36000) % 36000
    payload = _HIL_GPS.unpacker.pack(  # wire order: time_usec, lat, lon, alt, eph .. cog, fix_type, satellites,
        t_us(g.time_s),  # then the extensions id and yaw (0: not given)
        _i(g.lat_deg * DEGE7, -INT32_MAX, INT32_MAX),
        _i(g.lon_deg * DEGE7, -INT32_MAX, INT32_MAX),
        _i(g.alt_m * M_TO_MM, -INT32_MAX, INT32_MAX),
        _i(g.eph_m * M_TO_CM, 0, UINT16_MAX),
        _i(g.epv_m * M_TO_CM, 0, UINT16_MAX),
        _i(g.vel_mps * M_TO_CM, 0, UINT16_MAX - 1),
        _i(g.vn_mps * M_TO_CM, -INT16_MAX, INT16_MAX),
        _i(g.ve_mps * M_TO_CM, -INT16_MAX, INT16_MAX),
        _i(g.vd_mps * M_TO_CM, -INT16_MAX, INT16_MAX),
        cog,
        max(0, min(255, int(g.fix_type))),
        max(0, min(255, int(g.satellites_visible))),
        0,
        0,
    )
    return Packed(_HIL_GPS, payload)


def encode_hil_gps(mav: mavlink.MAVLink, g: GpsPacket) -> MAVLinkMessage:
    """GpsPacket -> HIL_GPS as pymavlink's object."""
    return pack_hil_gps(g).message()


def decode_hil_gps(m: Any, g: GpsPacket) -> None:
    """HIL_GPS -> GpsPacket in SI; marks it updated."""
    t, lat, lon, alt, eph, epv, vel, vn, ve, vd, cog, fix_type, satellites = wire_fields(m)[:13]
    g.time_s = t * US_TO_S
    g.fix_type = fix_type
    g.lat_deg = lat / DEGE7
    g.lon_deg = lon / DEGE7
    g.alt_m = alt * MM_TO_M
    g.eph_m = eph * CM_TO_M
    g.epv_m = epv * CM_TO_M
    g.vel_mps = vel * CM_TO_M
    g.vn_mps = vn * CM_TO_M
    g.ve_mps = ve * CM_TO_M
    g.vd_mps = vd * CM_TO_M
    g.cog_rad = cog * CDEG_TO_RAD if cog != UINT16_MAX else 0.0
    g.satellites_visible = satellites
    g.updated = True


# --------------------------------------------------------------------------------------- ground truth


def quaternion_from_euler(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """ZYX Euler angles (rad) -> quaternion (w, x, y, z), body FRD w.r.t. NED."""
    cr, sr = math.cos(roll * 0.5), math.sin(roll * 0.5)
    cp, sp = math.cos(pitch * 0.5), math.sin(pitch * 0.5)
    cy, sy = math.cos(yaw * 0.5), math.sin(yaw * 0.5)
    return (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )


def euler_from_quaternion(q: "tuple[float, ...] | list[float]") -> tuple[float, float, float]:
    """Quaternion (w, x, y, z) -> ZYX Euler angles (rad); yaw in [0, 2 pi)."""
    w, x, y, z = q
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return roll, pitch, wrap_2pi(yaw)


def pack_hil_state(tr: Truth) -> Packed:
    """Ground truth -> HIL_STATE_QUATERNION."""
    payload = _HIL_STATE.unpacker.pack(  # wire order as declared, the quaternion's 4 floats after time_usec
        t_us(tr.t_s),
        *quaternion_from_euler(tr.roll_rad, tr.pitch_rad, tr.yaw_rad),
        tr.p_radps,
        tr.q_radps,
        tr.r_radps,
        _i(tr.lat_deg * DEGE7, -INT32_MAX, INT32_MAX),
        _i(tr.lon_deg * DEGE7, -INT32_MAX, INT32_MAX),
        _i(tr.alt_msl_m * M_TO_MM, -INT32_MAX, INT32_MAX),
        _i(tr.vn_mps * M_TO_CM, -INT16_MAX, INT16_MAX),
        _i(tr.ve_mps * M_TO_CM, -INT16_MAX, INT16_MAX),
        _i(tr.vd_mps * M_TO_CM, -INT16_MAX, INT16_MAX),
        _i(tr.airspeed_mps * M_TO_CM, 0, UINT16_MAX),  # no separate IAS in Truth: TAS for both
        _i(tr.airspeed_mps * M_TO_CM, 0, UINT16_MAX),
        _i(tr.ax_mps2 * MPS2_TO_MG, -INT16_MAX, INT16_MAX),
        _i(tr.ay_mps2 * MPS2_TO_MG, -INT16_MAX, INT16_MAX),
        _i(tr.az_mps2 * MPS2_TO_MG, -INT16_MAX, INT16_MAX),
    )
    return Packed(_HIL_STATE, payload)


def encode_hil_state(mav: mavlink.MAVLink, tr: Truth) -> MAVLinkMessage:
    """Ground truth -> HIL_STATE_QUATERNION as pymavlink's object."""
    return pack_hil_state(tr).message()


def decode_hil_state(m: Any) -> dict[str, float]:
    """HIL_STATE_QUATERNION -> SI (for checks and peers)."""
    t, qw, qx, qy, qz, p, q, r, lat, lon, alt, vx, vy, vz, _ias, tas, xacc, yacc, zacc = wire_fields(m)
    roll, pitch, yaw = euler_from_quaternion((qw, qx, qy, qz))
    return {
        "t_s": t * US_TO_S,
        "roll_rad": roll,
        "pitch_rad": pitch,
        "yaw_rad": yaw,
        "p_radps": p,
        "q_radps": q,
        "r_radps": r,
        "lat_deg": lat / DEGE7,
        "lon_deg": lon / DEGE7,
        "alt_msl_m": alt * MM_TO_M,
        "vn_mps": vx * CM_TO_M,
        "ve_mps": vy * CM_TO_M,
        "vd_mps": vz * CM_TO_M,
        "airspeed_mps": tas * CM_TO_M,
        "ax_mps2": xacc * MG_TO_MPS2,
        "ay_mps2": yacc * MG_TO_MPS2,
        "az_mps2": zacc * MG_TO_MPS2,
    }


# --------------------------------------------------------------------------------------- actuators


def pack_actuators(*, t_s: float, controls: list[float], armed: bool, lockstep: bool) -> Packed:
    """Normalised outputs (16) -> HIL_ACTUATOR_CONTROLS (mode carries the armed flag, flags the lockstep bit)."""
    mode = HIL_FLAG | (ARMED_FLAG if armed else 0)
    flags = LOCKSTEP_FLAG if lockstep else 0
    return Packed(_ACTUATORS, _ACTUATORS.unpacker.pack(t_us(t_s), flags, *controls, mode))  # wire order


def encode_actuators(
    mav: mavlink.MAVLink, *, t_s: float, controls: list[float], armed: bool, lockstep: bool
) -> MAVLinkMessage:
    """HIL_ACTUATOR_CONTROLS as pymavlink's object."""
    return pack_actuators(t_s=t_s, controls=controls, armed=armed, lockstep=lockstep).message()


def decode_actuators(m: Any) -> tuple[list[float], bool, bool]:
    """HIL_ACTUATOR_CONTROLS -> its 16 outputs, the armed flag, the lockstep flag."""
    f = wire_fields(m)  # time_usec, flags, controls[16], mode
    return list(f[2:18]), bool(f[18] & ARMED_FLAG), bool(f[1] & LOCKSTEP_FLAG)


# --------------------------------------------------------------------------------------- heartbeats


def encode_heartbeat(mav: mavlink.MAVLink, *, armed: bool = True, autopilot: bool = False) -> MAVLinkMessage:
    """HEARTBEAT: a fixed-wing (the FC, or the MAVLink-out vehicle) or the simulator bridge."""
    if autopilot:
        base = HIL_FLAG | mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (ARMED_FLAG if armed else 0)
        return mav.heartbeat_encode(
            mavlink.MAV_TYPE_FIXED_WING, mavlink.MAV_AUTOPILOT_GENERIC, base, 0, mavlink.MAV_STATE_ACTIVE
        )
    return mav.heartbeat_encode(mavlink.MAV_TYPE_GENERIC, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, mavlink.MAV_STATE_ACTIVE)


# --------------------------------------------------------------------------------------- text and arrays


def encode_text(mav: mavlink.MAVLink, text: str, *, text_id: int, severity: int = 6) -> list[MAVLinkMessage]:
    """Text of any length -> chunked STATUSTEXT (same `id`, `chunk_seq` 0.., a short chunk ends it)."""
    raw = text.encode("utf-8", "replace")
    chunks = [raw[i : i + STATUSTEXT_LEN] for i in range(0, len(raw), STATUSTEXT_LEN)] or [b""]
    if len(chunks[-1]) == STATUSTEXT_LEN:
        chunks.append(b"")  # a full last chunk would not be terminated
    if len(chunks) == 1:
        text_id = 0  # fits one message: no chunking
    return [mav.statustext_encode(severity, c, text_id, seq) for seq, c in enumerate(chunks)]


class TextAssembler:
    """Reassembles chunked STATUSTEXT into whole texts."""

    def __init__(self) -> None:
        self._parts: dict[tuple[int, int], list[bytes]] = {}

    def feed(self, m: Any) -> str | None:
        """One STATUSTEXT; the whole text when this chunk completes it."""
        raw = m.text.encode("utf-8", "replace") if isinstance(m.text, str) else bytes(m.text)
        raw = raw.split(b"\0", 1)[0]
        tid = getattr(m, "id", 0)
        if not tid:
            return raw.decode("utf-8", "replace")
        key = (m.get_srcSystem(), tid)
        parts = self._parts.setdefault(key, [])
        if m.chunk_seq == 0:
            parts.clear()
        parts.append(raw)
        if len(raw) < STATUSTEXT_LEN:
            del self._parts[key]
            return b"".join(parts).decode("utf-8", "replace")
        return None


def private_text(obj: dict[str, Any]) -> str:
    """A platform message as STATUSTEXT payload."""
    return TEXT_PREFIX + json.dumps(obj, separators=(",", ":"))


def parse_private(text: str) -> dict[str, Any] | None:
    """The JSON of a platform message, or None for ordinary text."""
    if not text.startswith(TEXT_PREFIX):
        return None
    try:
        obj = json.loads(text[len(TEXT_PREFIX) :])
    except ValueError:
        return None
    return obj if isinstance(obj, dict) else None


_FC_ARRAY_NAME = FC_ARRAY_NAME.encode()
_FLOAT_ARRAY_LEN = _FLOAT_ARRAY.array_lengths[_FLOAT_ARRAY.ordered_fieldnames.index("data")]  # 58


def pack_fc_array(*, t_s: float, values: "tuple[float, ...] | list[float]") -> Packed:
    """The FC's recorded estimates/targets -> DEBUG_FLOAT_ARRAY `uavsim_fc` (float32)."""
    pad = (0.0,) * (_FLOAT_ARRAY_LEN - len(values))
    payload = _FLOAT_ARRAY.unpacker.pack(t_us(t_s), 0, _FC_ARRAY_NAME, *values, *pad)  # time, array_id, name, data
    return Packed(_FLOAT_ARRAY, payload)


def encode_fc_array(mav: mavlink.MAVLink, *, t_s: float, values: "tuple[float, ...] | list[float]") -> MAVLinkMessage:
    """DEBUG_FLOAT_ARRAY `uavsim_fc` as pymavlink's object."""
    return pack_fc_array(t_s=t_s, values=values).message()


def decode_fc_array(m: Any, n: int) -> tuple[float, ...] | None:
    """The first `n` values of a DEBUG_FLOAT_ARRAY named `uavsim_fc` (None for any other array)."""
    f = wire_fields(m)  # time_usec, array_id, name, data[58]
    name = f[2]
    if isinstance(name, bytes):
        name = name.rstrip(b"\0").decode("utf-8", "replace")
    return tuple(f[3 : 3 + n]) if name == FC_ARRAY_NAME else None
