"""The boundary between simulation and flight computer.

These packets carry what MAVLink's HIL_SENSOR, HIL_GPS and HIL_ACTUATOR_CONTROLS carry (in SI units;
the MAVLink link scales them), plus the AHRS attitude the reference IMU reports (docs/domain.md §4). Anything that
can fill and read them, the built-in flight computer or a MAVLink bridge to an external one, can fly.
Plain slotted dataclasses: they are filled 50+ times a second on the hot path.
"""

from dataclasses import dataclass, field

# HIL_SENSOR.fields_updated bits (MAVLink HIL_SENSOR_UPDATED_FLAGS)
ACCEL_UPDATED = 0b111
GYRO_UPDATED = 0b111000
MAG_UPDATED = 0b111000000
ABS_PRESSURE_UPDATED = 1 << 9
DIFF_PRESSURE_UPDATED = 1 << 10
PRESSURE_ALT_UPDATED = 1 << 11
TEMPERATURE_UPDATED = 1 << 12
ATTITUDE_UPDATED = 1 << 31  # ours: the AHRS attitude fields (not a MAVLink HIL_SENSOR bit)


@dataclass(slots=True)
class SensorPacket:
    """HIL_SENSOR (+ AHRS attitude). Body frame FRD; accel is specific force."""

    time_s: float = 0.0
    xacc_mps2: float = 0.0
    yacc_mps2: float = 0.0
    zacc_mps2: float = 0.0
    xgyro_radps: float = 0.0
    ygyro_radps: float = 0.0
    zgyro_radps: float = 0.0
    xmag_gauss: float = 0.0
    ymag_gauss: float = 0.0
    zmag_gauss: float = 0.0
    abs_pressure_hpa: float = 0.0
    diff_pressure_hpa: float = 0.0
    pressure_alt_m: float = 0.0
    temperature_c: float = 0.0
    roll_rad: float = 0.0
    pitch_rad: float = 0.0
    yaw_rad: float = 0.0
    fields_updated: int = 0


@dataclass(slots=True)
class GpsPacket:
    """HIL_GPS in SI. fix_type as MAVLink GPS_FIX_TYPE (0-1 no fix, 2 2D, 3 3D, ...)."""

    time_s: float = 0.0
    fix_type: int = 0
    lat_deg: float = 0.0
    lon_deg: float = 0.0
    alt_m: float = 0.0
    eph_m: float = 99.99
    epv_m: float = 99.99
    vel_mps: float = 0.0
    vn_mps: float = 0.0
    ve_mps: float = 0.0
    vd_mps: float = 0.0
    cog_rad: float = 0.0
    satellites_visible: int = 0
    updated: bool = False  # a new fix arrived with this tick


@dataclass(slots=True)
class ActuatorCommand:
    """HIL_ACTUATOR_CONTROLS in SI: surface commands in rad (trailing edge down +), throttle 0..1."""

    time_s: float = 0.0
    front_left_aileron_rad: float = 0.0
    front_right_aileron_rad: float = 0.0
    left_ruddervator_rad: float = 0.0
    right_ruddervator_rad: float = 0.0
    throttle_norm: float = 0.0
    armed: bool = True
    extra: list[float] = field(default_factory=list)  # remaining HIL controls, passed through
