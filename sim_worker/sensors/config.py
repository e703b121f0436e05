"""Sensor noise figures and rates. Defaults: a small UAV with MEMS IMU/AHRS, plain (non-RTK) GNSS."""

from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field

Pos = Annotated[float, Field(gt=0.0)]
NonNeg = Annotated[float, Field(ge=0.0)]


class SensorConfig(BaseModel):
    """Rates (Hz, integer divisors of the FC rate) and 1-sigma noise figures of every sensor."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    # rates
    imu_rate_hz: Pos = 50.0
    airspeed_rate_hz: Pos = 50.0
    baro_rate_hz: Pos = 25.0
    mag_rate_hz: Pos = 25.0
    gps_rate_hz: Pos = 5.0
    gps_latency_s: NonNeg = Field(default=0.1, description="the fix delivered is of the state this long ago")

    # IMU / AHRS (docs/domain.md §4 reference accuracy: attitude 0.1 deg, heading 0.2 deg)
    gyro_noise_dps: NonNeg = Field(default=0.05, description="white noise per sample, deg/s")
    gyro_bias_dps: NonNeg = Field(default=0.01, description="bias instability (Gauss-Markov sigma), deg/s")
    gyro_bias_tau_s: Pos = 300.0
    accel_noise_mps2: NonNeg = Field(default=0.03, description="white noise per sample, m/s²")
    accel_bias_mps2: NonNeg = Field(default=0.005, description="bias instability (Gauss-Markov sigma), m/s²")
    accel_bias_tau_s: Pos = 300.0
    attitude_noise_deg: NonNeg = Field(default=0.1, description="AHRS roll/pitch, deg")
    heading_noise_deg: NonNeg = Field(default=0.2, description="AHRS yaw, deg")

    # air data
    diff_pressure_noise_pa: NonNeg = Field(default=1.0, description="pitot differential pressure, Pa")
    baro_noise_pa: NonNeg = Field(default=2.0, description="static pressure, Pa (about 0.17 m)")
    temperature_noise_k: NonNeg = 0.05

    # magnetometer: earth field of a mid-latitude site
    mag_noise_gauss: NonNeg = 0.002
    mag_field_gauss: Pos = 0.48
    mag_inclination_deg: Annotated[float, Field(ge=-90.0, le=90.0)] = 62.0
    mag_declination_deg: Annotated[float, Field(ge=-180.0, le=180.0)] = 3.0

    # GNSS receiver: eph = UERE * HDOP(n), HDOP(n) = a + b / (n - 3); VDOP = ratio * HDOP
    gps_satellites: Annotated[int, Field(ge=0, le=40)] = 15
    gps_satellites_wander: Annotated[int, Field(ge=0, le=5)] = 1
    gps_satellites_dwell_s: Pos = Field(default=40.0, description="mean time between satellite-count changes")
    gps_uere_m: Pos = Field(default=2.5, description="user equivalent range error, 1 sigma")
    gps_hdop_a: NonNeg = 0.1
    gps_hdop_b: Pos = 9.6
    gps_vdop_ratio: Pos = 1.5
    gps_error_tau_s: Pos = Field(default=60.0, description="correlation time of the position error")
    gps_vel_uere_mps: NonNeg = Field(default=0.1, description="velocity error per unit HDOP, 1 sigma")
    gps_min_sats_fix: Annotated[int, Field(ge=1)] = 4  # below: no fix
    gps_min_sats_3d: Annotated[int, Field(ge=1)] = 6  # below (and >= min fix): 2D fix, altitude held
