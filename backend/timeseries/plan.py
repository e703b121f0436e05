"""The storage plan of a run's channels: what each one resolves, so what it is stored at (docs/timeseries.md,
"Storage plan"). Defined once here: `backend.timeseries.codec` stores by it and the determinism tests compare
the core's columns through `to_stored`, so both see the same values.

A quantised channel is stored as integer steps `round(x / step)` (read back as `from_steps`, error <= step / 2),
its rms error (step / sqrt 12) under a thousandth of the channel's noise (docs/domain.md §4,
`sim_worker/sensors/config.py`) or,
for the true state and the flight computer's own values, far below what the model resolves. Codes and counts
are stored as integers, `t_s` as its tick index on the record grid; both are exact. The true position
(`lat_deg`, `lon_deg`, `north_m`, `east_m`) stays float64 bit for bit: the impact scoring and the viewer read it.
A channel not in the plan, or one a step cannot hold exactly enough (non-finite values, out of range), is
stored lossless as float64.
"""

from dataclasses import dataclass

import numpy as np

from sim_worker.engine.columns import COLUMNS

CODE = 1.0  # the step of a code or count: integers, exact


@dataclass(frozen=True)
class Group:
    """Channels stored alike: the step (None: lossless float64) and why it is enough."""

    step: float | None
    resolves: str
    channels: tuple[str, ...]


GROUPS: tuple[Group, ...] = (
    Group(None, "uniform record grid: stored as its tick index, exact (else lossless)", ("t_s",)),
    Group(
        CODE,
        "codes and counts (docs/timeseries.md, label codes), exact",
        ("phase", "mode", "fault_active", "gps_satellites", "gps_fix_type"),
    ),
    Group(
        None,
        "true position: float64 bit for bit (impact scoring, 3D viewer)",
        ("lat_deg", "lon_deg", "north_m", "east_m"),
    ),
    Group(
        None,
        "a handful of table values (DOP table, speed targets): lossless costs almost nothing",
        ("gps_eph_m", "gps_epv_m", "fc_airspeed_cmd_mps"),
    ),
    Group(
        1e-9,
        "GNSS fix, deg: 1e-9 deg is 0.1 mm; the fix's error is UERE x HDOP, metres",
        ("gps_lat_deg", "gps_lon_deg"),
    ),
    Group(
        1e-4,
        "altitudes and distances, m: 0.1 mm; baro noise 0.17 m, GNSS vertical metres",
        (
            "alt_m",
            "alt_agl_m",
            "gps_alt_m",
            "baro_alt_m",
            "nav_north_m",
            "nav_east_m",
            "nav_alt_agl_m",
            "fc_alt_cmd_agl_m",
            "fc_target_distance_m",
        ),
    ),
    Group(
        1e-5,
        "speeds, m/s: 10 µm/s; GNSS velocity noise ~0.09 m/s, pitot 1 Pa (~0.04 m/s)",
        (
            "vn_mps",
            "ve_mps",
            "vd_mps",
            "airspeed_mps",
            "groundspeed_mps",
            "gps_vn_mps",
            "gps_ve_mps",
            "gps_vd_mps",
            "nav_climb_rate_mps",
            "fc_airspeed_mps",
        ),
    ),
    Group(
        1e-6,
        "angles, rad: 1 µrad (0.00006 deg); AHRS noise 0.1-0.2 deg (1.7e-3 rad), servo resolution ~0.1 deg",
        (
            "roll_rad",
            "pitch_rad",
            "yaw_rad",
            "alpha_rad",
            "beta_rad",
            "imu_roll_rad",
            "imu_pitch_rad",
            "imu_yaw_rad",
            "fc_roll_cmd_rad",
            "fc_pitch_cmd_rad",
            "cmd_front_left_aileron_rad",
            "cmd_front_right_aileron_rad",
            "cmd_left_ruddervator_rad",
            "cmd_right_ruddervator_rad",
            "pos_front_left_aileron_rad",
            "pos_front_right_aileron_rad",
            "pos_left_ruddervator_rad",
            "pos_right_ruddervator_rad",
        ),
    ),
    Group(
        1e-6,
        "angular rates, rad/s: 1 µrad/s; gyro noise 0.05 deg/s (8.7e-4 rad/s)",
        ("p_radps", "q_radps", "r_radps", "imu_p_radps", "imu_q_radps", "imu_r_radps"),
    ),
    Group(
        1e-5,
        "accelerations, m/s²: 10 µm/s²; accelerometer noise 0.03 m/s²",
        ("ax_mps2", "ay_mps2", "az_mps2", "imu_ax_mps2", "imu_ay_mps2", "imu_az_mps2"),
    ),
    Group(1e-6, "magnetometer, gauss: 1 µG; noise 2 mG", ("mag_x_gauss", "mag_y_gauss", "mag_z_gauss")),
    Group(1e-3, "pitot differential pressure, Pa: 1 mPa; noise 1 Pa", ("air_diff_pressure_pa",)),
    Group(
        1e-7,
        "normalised 0..1 (throttle, state of charge): 1e-7 of full scale",
        ("battery_soc_norm", "cmd_throttle_norm", "pos_throttle_norm"),
    ),
)

STEP: dict[str, float | None] = {c: g.step for g in GROUPS for c in g.channels}
assert len(STEP) == sum(len(g.channels) for g in GROUPS), "a channel is in two groups"
assert set(STEP) == set(COLUMNS), "the plan and the engine's columns differ"
TICK = "t_s"  # stored as its index on the record grid


def step_of(name: str) -> float | None:
    """The channel's step (None: lossless); a channel not in the plan is lossless."""
    return STEP.get(name)


def scale_of(step: float) -> float | None:
    """`1 / step` when it is a whole number (a decimal step such as 1e-6), else None."""
    inv = round(1.0 / step)
    return float(inv) if inv >= 1 and abs(inv * step - 1.0) < 1e-12 else None


def quantise(values: np.ndarray, step: float) -> np.ndarray | None:
    """The integer steps of `values` (float64), or None when a step cannot hold them (non-finite, too large)."""
    if values.dtype != np.float64 or not np.all(np.isfinite(values)):
        return None
    scale = scale_of(step)
    k = np.round(values * scale) if scale is not None else np.round(values / step)
    if k.size and float(np.max(np.abs(k))) >= 2.0**52:
        return None
    return k.astype(np.int64)


def from_steps(k: np.ndarray, step: float, *, divide: bool) -> np.ndarray:
    """The float64 values of integer steps: `k / (1 / step)` for a decimal step (the double nearest the decimal
    `k * step`, so it prints short: `0.057987`), `k * step` for a tick period (the grid as recorded)."""
    kf = k.astype(np.float64)
    scale = scale_of(step) if divide else None
    return kf / scale if scale is not None else kf * step


def ticks(values: np.ndarray) -> tuple[np.ndarray, float] | None:
    """`values` as (integer ticks, period) when they sit exactly on a uniform grid `k * period`, else None."""
    if values.dtype != np.float64 or values.shape[0] < 2 or not np.all(np.isfinite(values)):
        return None
    period = float(values[1] - values[0])
    if not period > 0.0:
        return None
    k = quantise(values, period)
    if k is None or not np.array_equal((k.astype(np.float64) * period).view(np.int64), values.view(np.int64)):
        return None
    return k, period


def column(values: np.ndarray) -> np.ndarray:
    """A stored column is 1-D: the first component of a wider one."""
    arr = np.asarray(values)
    if arr.ndim != 1:
        arr = arr.reshape(arr.shape[0], -1)[:, 0] if arr.ndim > 1 else arr.reshape(1)
    return arr


def steps(name: str, values: np.ndarray, *, lossless: bool = False) -> tuple[np.ndarray, float, bool] | None:
    """The channel as (integer steps, step, divide: see `from_steps`) when the plan stores it so, else None
    (stored lossless float64): `t_s` on its grid, codes only when they are integers, quantised channels unless
    `lossless`."""
    if name == TICK:
        grid = ticks(values)
        return None if grid is None else (grid[0], grid[1], False)
    step = step_of(name)
    if step is None or (lossless and step != CODE):
        return None
    k = quantise(values, step)
    if k is None:
        return None
    if step == CODE and not np.array_equal(k.astype(np.float64).view(np.int64), values.view(np.int64)):
        return None  # a code that is not an integer: kept as it is
    return k, step, True


def to_stored(columns: dict[str, np.ndarray], *, lossless: bool = False) -> dict[str, np.ndarray]:
    """The columns as they are stored (and `load_columns` returns them): what the determinism checks compare.
    `lossless`: stored bit for bit (a baseline, an imported flight: `backend.timeseries.service.store_columns`)."""
    out: dict[str, np.ndarray] = {}
    for name, values in columns.items():
        arr = column(values)
        planned = steps(name, arr, lossless=lossless)
        out[name] = arr if planned is None else from_steps(planned[0], planned[1], divide=planned[2])
    return out
