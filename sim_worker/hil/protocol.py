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
"""

import json
import math
from typing import Any, TypeAlias

from pymavlink.dialects.v20 import common as mavlink

from sim_worker.fcc.packets import GpsPacket, SensorPacket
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


def encode_hil_sensor(mav: mavlink.MAVLink, s: SensorPacket) -> MAVLinkMessage:
    """SensorPacket -> HIL_SENSOR (all SI-compatible floats; pressure in hPa)."""
    return mav.hil_sensor_encode(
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
    )


def decode_hil_sensor(m: Any, s: SensorPacket) -> None:
    """HIL_SENSOR -> SensorPacket (attitude untouched: it comes in ATTITUDE)."""
    s.time_s = m.time_usec * US_TO_S
    s.xacc_mps2, s.yacc_mps2, s.zacc_mps2 = m.xacc, m.yacc, m.zacc
    s.xgyro_radps, s.ygyro_radps, s.zgyro_radps = m.xgyro, m.ygyro, m.zgyro
    s.xmag_gauss, s.ymag_gauss, s.zmag_gauss = m.xmag, m.ymag, m.zmag
    s.abs_pressure_hpa = m.abs_pressure
    s.diff_pressure_hpa = m.diff_pressure
    s.pressure_alt_m = m.pressure_alt
    s.temperature_c = m.temperature
    s.fields_updated = m.fields_updated


def encode_ahrs(mav: mavlink.MAVLink, s: SensorPacket) -> MAVLinkMessage:
    """The AHRS attitude of SensorPacket -> ATTITUDE (rates: the same gyro as HIL_SENSOR)."""
    return mav.attitude_encode(
        t_us(s.time_s) // 1000 & 0xFFFFFFFF,
        s.roll_rad,
        s.pitch_rad,
        s.yaw_rad,
        s.xgyro_radps,
        s.ygyro_radps,
        s.zgyro_radps,
    )


def decode_ahrs(m: Any, s: SensorPacket) -> None:
    """ATTITUDE -> the AHRS attitude of SensorPacket."""
    s.roll_rad, s.pitch_rad, s.yaw_rad = m.roll, m.pitch, m.yaw


# --------------------------------------------------------------------------------------- GPS


def encode_hil_gps(mav: mavlink.MAVLink, g: GpsPacket) -> MAVLinkMessage:
    """GpsPacket -> HIL_GPS (degE7, mm, cm, cm/s, cdeg)."""
    cog = _i(wrap_2pi(g.cog_rad) * RAD_TO_CDEG, 0, 36000) % 36000
    return mav.hil_gps_encode(
        t_us(g.time_s),
        max(0, min(255, int(g.fix_type))),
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
        max(0, min(255, int(g.satellites_visible))),
    )


def decode_hil_gps(m: Any, g: GpsPacket) -> None:
    """HIL_GPS -> GpsPacket in SI; marks it updated."""
    g.time_s = m.time_usec * US_TO_S
    g.fix_type = m.fix_type
    g.lat_deg = m.lat / DEGE7
    g.lon_deg = m.lon / DEGE7
    g.alt_m = m.alt * MM_TO_M
    g.eph_m = m.eph * CM_TO_M
    g.epv_m = m.epv * CM_TO_M
    g.vel_mps = m.vel * CM_TO_M
    g.vn_mps = m.vn * CM_TO_M
    g.ve_mps = m.ve * CM_TO_M
    g.vd_mps = m.vd * CM_TO_M
    g.cog_rad = m.cog * CDEG_TO_RAD if m.cog != UINT16_MAX else 0.0
    g.satellites_visible = m.satellites_visible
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


def encode_hil_state(mav: mavlink.MAVLink, tr: Truth) -> MAVLinkMessage:
    """Ground truth -> HIL_STATE_QUATERNION."""
    return mav.hil_state_quaternion_encode(
        t_us(tr.t_s),
        quaternion_from_euler(tr.roll_rad, tr.pitch_rad, tr.yaw_rad),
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


def decode_hil_state(m: Any) -> dict[str, float]:
    """HIL_STATE_QUATERNION -> SI (for checks and peers)."""
    roll, pitch, yaw = euler_from_quaternion(m.attitude_quaternion)
    return {
        "t_s": m.time_usec * US_TO_S,
        "roll_rad": roll,
        "pitch_rad": pitch,
        "yaw_rad": yaw,
        "p_radps": m.rollspeed,
        "q_radps": m.pitchspeed,
        "r_radps": m.yawspeed,
        "lat_deg": m.lat / DEGE7,
        "lon_deg": m.lon / DEGE7,
        "alt_msl_m": m.alt * MM_TO_M,
        "vn_mps": m.vx * CM_TO_M,
        "ve_mps": m.vy * CM_TO_M,
        "vd_mps": m.vz * CM_TO_M,
        "airspeed_mps": m.true_airspeed * CM_TO_M,
        "ax_mps2": m.xacc * MG_TO_MPS2,
        "ay_mps2": m.yacc * MG_TO_MPS2,
        "az_mps2": m.zacc * MG_TO_MPS2,
    }


# --------------------------------------------------------------------------------------- actuators


def encode_actuators(
    mav: mavlink.MAVLink, *, t_s: float, controls: list[float], armed: bool, lockstep: bool
) -> MAVLinkMessage:
    """Normalised outputs -> HIL_ACTUATOR_CONTROLS (mode carries the armed flag, flags the lockstep bit)."""
    mode = HIL_FLAG | (ARMED_FLAG if armed else 0)
    return mav.hil_actuator_controls_encode(t_us(t_s), controls, mode, LOCKSTEP_FLAG if lockstep else 0)


def actuators_armed(m: Any) -> bool:
    """The armed flag of a HIL_ACTUATOR_CONTROLS."""
    return bool(m.mode & ARMED_FLAG)


def actuators_lockstep(m: Any) -> bool:
    """The lockstep flag of a HIL_ACTUATOR_CONTROLS."""
    return bool(m.flags & LOCKSTEP_FLAG)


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


def encode_fc_array(mav: mavlink.MAVLink, *, t_s: float, values: "tuple[float, ...] | list[float]") -> MAVLinkMessage:
    """The FC's recorded estimates/targets -> DEBUG_FLOAT_ARRAY `uavsim_fc` (float32)."""
    data = [float(v) for v in values] + [0.0] * (58 - len(values))
    return mav.debug_float_array_encode(t_us(t_s), FC_ARRAY_NAME.encode(), 0, data)
