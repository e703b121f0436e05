"""Tuning of the built-in flight computer: gains, limits and the thresholds of its degraded modes."""

from pydantic import BaseModel, ConfigDict


class FlightComputerConfig(BaseModel):
    """Gains are SI (rad per rad, rad per m, ...). Defaults are tuned for the Coyote model."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    # GPS validity (SPEC §7): the reference flight computer needs >= 8 satellites for a valid fix.
    gps_min_satellites: int = 8
    gps_min_fix_type: int = 3
    gps_jump_gate_m: float = 60.0  # innovation gate: min metres, grows with eph
    gps_jump_gate_eph: float = 6.0  # ... gate = max(gps_jump_gate_m, this * eph)
    gps_timeout_s: float = 1.0
    gps_confirm_s: float = 1.0  # an invalid condition must persist this long
    gps_recover_s: float = 5.0  # valid this long to return from inertial to nominal
    dr_diverged_s: float = 30.0  # dead reckoning judged diverged after this long
    # IMU plausibility
    imu_min_accel_mps2: float = 0.5  # a dead IMU reads ~0; a pushover rarely goes below 0.05 g
    imu_max_accel_mps2: float = 80.0
    imu_max_rate_radps: float = 8.0
    imu_jump_rad: float = 0.07  # attitude step beyond gyro-predicted change
    imu_confirm_s: float = 0.2
    imu_recover_s: float = 1.0
    # level-flight strategy
    level_flight_pitch_rad: float = 0.0524  # about 3 deg
    # navigation filter
    nav_pos_gain: float = 0.35  # blend per GPS update
    nav_vel_gain: float = 0.35
    alt_omega_radps: float = 0.6  # baro/inertial complementary filter bandwidth
    # lateral guidance and control
    course_to_roll: float = 1.2
    max_roll_rad: float = 0.52
    roll_kp: float = 1.1
    roll_kd: float = 0.12
    yaw_damper: float = 0.25
    # longitudinal guidance and control
    alt_to_vz: float = 0.15  # (m/s) per m
    max_climb_mps: float = 6.0
    max_sink_mps: float = 6.0
    vz_to_pitch: float = 0.035  # rad per m/s of vertical-speed error
    vz_ki: float = 0.015
    airspeed_to_pitch: float = 0.04  # climb: speed by pitch
    airspeed_ki_pitch: float = 0.01
    pitch_kp: float = 1.4
    pitch_ki: float = 0.4
    pitch_kd: float = 0.18
    max_pitch_rad: float = 0.35
    pitch_cmd_slew_radps: float = 0.15  # smooth phase transitions (about 9 deg/s)
    min_pitch_rad: float = -0.45
    throttle_kp: float = 0.08
    throttle_ki: float = 0.03
    max_surface_rad: float = 0.436
