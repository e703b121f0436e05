"""Tuning of the built-in flight computer: gains, limits and the thresholds of its degraded modes.

Every number of the control laws is here, named with its unit (`_rad_per_mps`: radians of command per m/s
of error, `_per_s`: per second, `_ratio`: dimensionless). docs/domain.md §7 describes the behaviour they tune.
"""

from pydantic import BaseModel, ConfigDict

from sim_worker.units import DEG_TO_RAD


class FlightComputerConfig(BaseModel):
    """SI throughout. Defaults are tuned for the Coyote model."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    # --- GPS validity (§7.2): the reference flight computer needs >= 8 satellites for a valid fix
    gps_min_satellites: int = 8
    gps_min_fix_type: int = 3
    gps_jump_gate_m: float = 60.0  # innovation gate: at least this, grows with eph
    gps_jump_gate_eph_ratio: float = 6.0  # ... gate = max(gps_jump_gate_m, this * eph)
    gps_timeout_s: float = 1.0
    gps_confirm_s: float = 1.0  # an invalid condition must persist this long
    gps_recover_s: float = 5.0  # valid this long to return from inertial to nominal
    dr_diverged_s: float = 30.0  # dead reckoning judged diverged after this long
    # --- IMU plausibility (§7.3)
    imu_min_accel_mps2: float = 0.5  # a dead IMU reads ~0; a pushover rarely goes below 0.05 g
    imu_max_accel_mps2: float = 80.0
    imu_max_rate_radps: float = 8.0
    imu_jump_rad: float = 0.07  # attitude step beyond gyro-predicted change
    imu_confirm_s: float = 0.2
    imu_recover_s: float = 1.0
    # --- attitude cross-checks (§7.4): a slowly diverging attitude source
    # AHRS attitude vs the integrated body rates: the attitude change the gyros do not explain, remembered
    # over `attitude_rate_tau_s` (a constant drift D settles at D * tau). A step below the limit (a bias
    # that appears at once) is the jump monitor's business, not a divergence.
    attitude_rate_tau_s: float = 60.0
    attitude_rate_limit_rad: float = 5.0 * DEG_TO_RAD
    # AHRS roll/pitch vs the gravity direction from the accelerometers, in steady flight only
    attitude_gravity_tau_s: float = 3.0
    attitude_gravity_limit_rad: float = 5.0 * DEG_TO_RAD
    steady_max_rate_radps: float = 0.02  # every body rate below this ...
    steady_max_load_error_mps2: float = 0.5  # ... specific force within this of g ...
    steady_max_speed_rate_mps2: float = 0.2  # ... and airspeed steady
    # AHRS heading vs the GPS course: the ground velocity predicted from heading, airspeed and a slowly
    # estimated wind, against the GPS velocity
    heading_wind_tau_s: float = 300.0
    heading_wind_settle_s: float = 20.0  # of fixes averaged into the wind before the course is judged
    heading_course_tau_s: float = 10.0
    heading_course_limit_rad: float = 12.0 * DEG_TO_RAD
    heading_min_groundspeed_mps: float = 10.0
    attitude_smoothing_s: float = 1.0  # the residuals are smoothed this much against sensor noise
    attitude_confirm_s: float = 2.0  # a cross-check beyond its limit this long: the IMU is diverged
    attitude_recover_s: float = 5.0  # every cross-check within half its limit this long: trusted again
    # --- level-flight strategy (§7.2)
    level_flight_pitch_rad: float = 0.0524  # about 3 deg
    level_flight_max_roll_rad: float = 0.35  # heading hold
    # --- navigation filter
    nav_pos_blend_ratio: float = 0.35  # blend per GPS update
    nav_vel_blend_ratio: float = 0.35
    alt_omega_radps: float = 0.6  # baro/inertial complementary filter bandwidth
    # --- guidance
    level_capture_margin_m: float = 15.0  # climb ends this far below the cruise altitude
    course_min_groundspeed_mps: float = 5.0  # slower: steer by heading, the GPS course is noise
    # --- lateral control
    course_to_roll_rad_per_rad: float = 1.2
    max_roll_rad: float = 0.52
    roll_kp_rad_per_rad: float = 1.1
    roll_kd_s: float = 0.12
    yaw_damper_s: float = 0.25
    turn_min_airspeed_mps: float = 10.0  # floor of the airspeed in the coordinated-turn yaw rate
    # --- longitudinal control
    alt_to_vz_per_s: float = 0.15  # (m/s) per m
    max_climb_mps: float = 6.0
    max_sink_mps: float = 6.0
    glide_max_sink_mps: float = 12.0  # glide and terminal: aiming at the target may sink faster
    glide_min_groundspeed_mps: float = 10.0
    glide_min_distance_m: float = 1.0
    vz_to_pitch_rad_per_mps: float = 0.035
    vz_ki_rad_per_m: float = 0.015
    vz_pitch_limit_rad: float = 0.3
    vz_integrator_limit_m: float = 10.0
    climb_pitch_rad: float = 0.12  # climb: pitch around this, speed by pitch
    airspeed_to_pitch_rad_per_mps: float = 0.04
    airspeed_ki_pitch_rad_per_m: float = 0.01
    speed_pitch_limit_rad: float = 0.3
    speed_pitch_integrator_limit_m: float = 15.0
    pitch_kp_rad_per_rad: float = 1.4
    pitch_ki_per_s: float = 0.4
    pitch_kd_s: float = 0.18
    pitch_loop_limit_rad: float = 0.4
    pitch_integrator_limit_rad_s: float = 0.5
    bank_pitch_up_rad: float = 0.3  # lift needed in a bank: nose up by this * (1 / cos(roll) - 1)
    bank_pitch_up_min_cos: float = 0.5
    max_pitch_rad: float = 0.35
    pitch_cmd_slew_radps: float = 0.15  # smooth phase transitions (about 9 deg/s)
    min_pitch_rad: float = -0.45
    throttle_kp_per_mps: float = 0.08
    throttle_ki_per_m: float = 0.03
    throttle_loop_limit_ratio: float = 1.0  # the speed loop's authority around the trim throttle
    throttle_integrator_limit_m: float = 20.0
    max_surface_rad: float = 0.436
