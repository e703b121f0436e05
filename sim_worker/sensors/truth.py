"""The true state the sensor models read, filled in place by the run engine each flight-computer tick."""

from dataclasses import dataclass


@dataclass(slots=True)
class Truth:
    """True aircraft state in SI. Attitude is body FRD w.r.t. local NED; accel is body specific force."""

    t_s: float = 0.0
    lat_deg: float = 0.0
    lon_deg: float = 0.0
    alt_msl_m: float = 0.0
    alt_agl_m: float = 0.0
    north_m: float = 0.0  # from the launch point
    east_m: float = 0.0
    vn_mps: float = 0.0  # ground velocity, NED
    ve_mps: float = 0.0
    vd_mps: float = 0.0
    roll_rad: float = 0.0
    pitch_rad: float = 0.0
    yaw_rad: float = 0.0  # true heading, [0, 2 pi)
    p_radps: float = 0.0  # body rates
    q_radps: float = 0.0
    r_radps: float = 0.0
    ax_mps2: float = 0.0  # body specific force (what an accelerometer measures)
    ay_mps2: float = 0.0
    az_mps2: float = 0.0
    airspeed_mps: float = 0.0  # true airspeed
    pressure_pa: float = 101325.0  # static pressure
    qbar_pa: float = 0.0  # dynamic pressure
    temperature_k: float = 288.15
