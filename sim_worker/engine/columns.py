"""The recorded columns of a run, in order. SI units in every name; `t_s` first.

Groups: true state (no prefix), what the flight computer saw (`imu_`, `mag_`, `gps_`, `air_`, `baro_`), its
estimates and targets (`nav_`, `fc_`), its servo commands (`cmd_`), the servos' actual positions (`pos_`),
and labels (`phase`, `mode`, `fault_active`) that make each row a labelled fault-data sample.
"""

from sim_worker.specs.common import MODE_ORDER, PHASE_ORDER

TRUE_COLUMNS: tuple[str, ...] = (
    "lat_deg",
    "lon_deg",
    "north_m",
    "east_m",
    "alt_m",
    "alt_agl_m",
    "vn_mps",
    "ve_mps",
    "vd_mps",
    "roll_rad",
    "pitch_rad",
    "yaw_rad",
    "p_radps",
    "q_radps",
    "r_radps",
    "ax_mps2",
    "ay_mps2",
    "az_mps2",
    "airspeed_mps",
    "groundspeed_mps",
    "alpha_rad",
    "beta_rad",
    "battery_soc_norm",
)
SENSED_COLUMNS: tuple[str, ...] = (
    "imu_roll_rad",
    "imu_pitch_rad",
    "imu_yaw_rad",
    "imu_p_radps",
    "imu_q_radps",
    "imu_r_radps",
    "imu_ax_mps2",
    "imu_ay_mps2",
    "imu_az_mps2",
    "mag_x_gauss",
    "mag_y_gauss",
    "mag_z_gauss",
    "gps_lat_deg",
    "gps_lon_deg",
    "gps_alt_m",
    "gps_vn_mps",
    "gps_ve_mps",
    "gps_vd_mps",
    "gps_satellites",
    "gps_fix_type",
    "gps_eph_m",
    "gps_epv_m",
    "air_diff_pressure_pa",
    "baro_alt_m",
)
FC_COLUMNS: tuple[str, ...] = (
    "nav_north_m",
    "nav_east_m",
    "nav_alt_agl_m",
    "nav_climb_rate_mps",
    "fc_airspeed_mps",
    "fc_roll_cmd_rad",
    "fc_pitch_cmd_rad",
    "fc_airspeed_cmd_mps",
    "fc_alt_cmd_agl_m",
    "fc_target_distance_m",
)
SERVO_NAMES: tuple[str, ...] = (
    "front_left_aileron_rad",
    "front_right_aileron_rad",
    "left_ruddervator_rad",
    "right_ruddervator_rad",
    "throttle_norm",
)
CMD_COLUMNS: tuple[str, ...] = tuple(f"cmd_{n}" for n in SERVO_NAMES)
POS_COLUMNS: tuple[str, ...] = tuple(f"pos_{n}" for n in SERVO_NAMES)
LABEL_COLUMNS: tuple[str, ...] = ("phase", "mode", "fault_active")

COLUMNS: tuple[str, ...] = (
    "t_s",
    *LABEL_COLUMNS,
    *TRUE_COLUMNS,
    *SENSED_COLUMNS,
    *FC_COLUMNS,
    *CMD_COLUMNS,
    *POS_COLUMNS,
)
COLUMN_INDEX: dict[str, int] = {name: i for i, name in enumerate(COLUMNS)}

# Integer-coded label columns: code -> name (also written into the Parquet metadata).
PHASE_NAMES: tuple[str, ...] = tuple(p.value for p in PHASE_ORDER)
MODE_NAMES: tuple[str, ...] = tuple(m.value for m in MODE_ORDER)
