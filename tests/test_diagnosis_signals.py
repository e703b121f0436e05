"""The analysis's primitives and residuals on synthetic signals with known answers (docs/diagnosis.md §2)."""

import math

import numpy as np
import pytest

from sim_worker.diagnosis.observables import OBSERVABLES, Observables, Site
from sim_worker.diagnosis.signals import ActuatorModel, SignalStream, default_actuators, servo_columns
from sim_worker.diagnosis.windows import (
    Delay,
    HoldLast,
    Learnt,
    LowPass,
    RunLength,
    SettlingLowPass,
    WindowSlope,
    WindowStd,
    WindowSum,
)
from sim_worker.units import metres_per_degree

RNG = np.random.default_rng(7)
DT = 0.02


def _chunked(make, x: np.ndarray, sizes: list[int], *extra: np.ndarray) -> np.ndarray:
    f = make()
    out, i = [], 0
    for n in sizes:
        out.append(f(x[i : i + n], *[e[i : i + n] for e in extra]))
        i += n
    return np.concatenate(out)


@pytest.mark.parametrize(
    "make",
    [
        lambda: LowPass(tau_s=0.3, dt_s=DT),
        lambda: SettlingLowPass(tau_s=0.5, dt_s=DT),
        lambda: WindowSum(17),
        lambda: WindowStd(9),
        lambda: WindowSlope(25),
        lambda: Delay(4, fill=0.0),
    ],
)
def test_primitives_give_the_same_values_in_one_chunk_or_many(make) -> None:  # type: ignore[no-untyped-def]
    x = RNG.normal(size=500)
    whole = make()(x)
    assert np.allclose(_chunked(make, x, [1, 3, 100, 7, 250, 139]), whole, rtol=1e-10, atol=1e-10)


def test_window_slope_of_a_line_is_its_slope() -> None:
    x = 0.3 * np.arange(100) + 2.0
    s = WindowSlope(10)(x)
    assert np.all(s[:9] == 0.0) and np.allclose(s[9:], 0.3)


def test_hold_runlength_learnt() -> None:
    x = np.array([1.0, 2.0, 3.0, 4.0, 5.0])
    valid = np.array([False, True, False, False, True])
    assert HoldLast(fill=-1.0)(x, valid).tolist() == [-1.0, 2.0, 2.0, 2.0, 5.0]
    mask = np.array([1, 1, 0, 1, 1, 1, 0], dtype=bool)
    assert _chunked(RunLength, mask, [2, 3, 2]).tolist() == [1, 2, 0, 1, 2, 3, 0]
    # a learnt value is the estimate *before* each sample: NaN until the first measurement, then the mean
    est = Learnt(tau_s=10.0, dt_s=1.0)(np.array([0.0, 4.0, 6.0, 8.0]), np.array([False, True, True, True]))
    assert np.isnan(est[:2]).all() and est[2] == 4.0 and est[3] == 5.0


def test_low_pass_step_reaches_63_percent_in_one_time_constant() -> None:
    y = LowPass(tau_s=1.0, dt_s=0.001, x0=0.0)(np.ones(1001))
    assert y[999] == pytest.approx(1.0 - math.exp(-1.0), rel=1e-3)


# ------------------------------------------------------------------------------------ residuals

SITE = Site(
    launch_lat_deg=47.0,
    launch_lon_deg=8.0,
    ground_elev_m=0.0,
    target_north_m=12000.0,
    target_east_m=0.0,
    strike_radius_m=30.0,
    cruise_speed_mps=40.0,
    glide_slope_deg=5.0,
    mag_field_ned_gauss=(0.2250, 0.0118, 0.4238),
)


def _steady_log(n: int = 3000, *, roll_rate_radps: float = 0.0) -> dict[str, np.ndarray]:
    """A consistent log of straight flight north at 40 m/s, 400 m (optionally rolling at a constant rate)."""
    t = np.arange(n) * DT
    c: dict[str, np.ndarray] = {o.name: np.zeros(n) for o in OBSERVABLES}
    c["t_s"] = t
    c["imu_roll_rad"] = roll_rate_radps * t
    c["imu_p_radps"] = np.full(n, roll_rate_radps)
    c["imu_az_mps2"] = np.full(n, -9.80665)
    c["baro_alt_m"] = 400.0 + 0.001 * ((np.arange(n) // 2) % 2)  # a live baro at 25 Hz: every sample new
    c["air_diff_pressure_pa"] = np.full(n, 0.5 * 1.225 * 40.0**2 * (1 - 0.0065 * 400 / 288.15) ** 4.2559)
    k_lat, _ = metres_per_degree(lat0_deg=47.0)
    # GPS at 5 Hz, held between fixes, consistent with its velocity
    fix = np.arange(n) // 10  # a new fix every 10 samples (5 Hz), held in between
    c["gps_lat_deg"] = 47.0 + 40.0 * fix * 10 * DT / k_lat
    c["gps_lon_deg"] = np.full(n, 8.0)
    c["gps_alt_m"] = np.full(n, 400.0) + 1e-4 * fix  # tiny changes: each fix is new
    c["gps_vn_mps"] = np.full(n, 40.0)
    c["gps_satellites"] = np.full(n, 15.0)
    c["gps_fix_type"] = np.full(n, 3.0)
    c["gps_eph_m"] = np.full(n, 2.25)
    c["phase"] = np.full(n, 2.0)
    mn, me, md = SITE.mag_field_ned_gauss  # type: ignore[misc]
    c["mag_x_gauss"], c["mag_y_gauss"], c["mag_z_gauss"] = np.full(n, mn), np.full(n, me), np.full(n, md)
    if roll_rate_radps:
        phi = c["imu_roll_rad"]
        c["mag_y_gauss"] = np.cos(phi) * me + np.sin(phi) * md
        c["mag_z_gauss"] = -np.sin(phi) * me + np.cos(phi) * md
    return c


def _stream(c: dict[str, np.ndarray]) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    return SignalStream(site=SITE, dt_s=DT).push(c)


def test_consistent_sensors_give_zero_residuals() -> None:
    res, _ = _stream(_steady_log(roll_rate_radps=0.05))
    valid = res["valid"] > 0
    for a in "xyz":
        assert np.max(np.abs(res[f"ahrs_gyro_{a}"][valid])) < 1e-12
    for a in "xyz":
        assert np.max(np.abs(res[f"mag_{a}"][valid])) < 1e-9
    assert np.max(np.abs(res["gps_jump_n"])) < 1e-6 and np.max(np.abs(res["gps_jump_e"])) < 1e-6


def test_an_attitude_step_shows_once_at_its_size() -> None:
    c = _steady_log()
    c["imu_roll_rad"] = np.where(c["t_s"] >= 30.0, math.radians(3.0), 0.0)
    res, stat = _stream(c)
    k = int(np.searchsorted(c["t_s"], 30.0))
    assert res["ahrs_gyro_x"][k] == pytest.approx(math.radians(3.0))
    assert np.count_nonzero(np.abs(res["ahrs_gyro_x"]) > 1e-9) == 1
    # an 8 s window sees the step for 8 s, then both of its ends are biased and it is gone
    drift = stat["ahrs_drift_x"]
    assert drift[k + 100] == pytest.approx(math.radians(3.0)) and drift[k + 450] == pytest.approx(0.0, abs=1e-12)


def test_a_gps_position_jump_is_the_jump_and_a_baro_step_is_the_step() -> None:
    c = _steady_log()
    k_lat, _ = metres_per_degree(lat0_deg=47.0)
    jump_at = c["t_s"] >= 40.0
    c["gps_lat_deg"] = c["gps_lat_deg"] + np.where(jump_at, 500.0 / k_lat, 0.0)
    c["baro_alt_m"] = c["baro_alt_m"] + np.where(c["t_s"] >= 45.0, 20.0, 0.0)
    res, stat = _stream(c)
    assert np.max(res["gps_jump_n"]) == pytest.approx(500.0, abs=1e-3)
    assert np.max(stat["baro_step"]) == pytest.approx(20.0, abs=2e-3)


def test_servo_residual_is_zero_for_the_healthy_model_and_the_fit_recovers_a_gain() -> None:
    model = default_actuators()["front_left_aileron"]
    n = 2000
    cmd = 0.05 * np.sin(np.arange(n) * 0.05) + 0.01 * RNG.normal(size=n)
    pos = np.zeros(n)
    for k in range(1, n):  # the healthy actuator, and a damaged one (gain 0.8) after sample 1000
        gain = 0.8 if k > 1000 else 1.0
        prev = cmd[k - 2] if k > 1 else cmd[0]
        pos[k] = model.a * pos[k - 1] + gain * (model.b1 * (prev if k - 2 >= 0 else cmd[0]) + model.b0 * cmd[k - 1])
    c = _steady_log(n)
    cname, pname = servo_columns("front_left_aileron")
    c[cname], c[pname] = cmd, pos
    res, _ = _stream(c)
    e = res["servo_front_left_aileron"]
    ok = res["servo_ok_front_left_aileron"] > 0
    assert np.max(np.abs(e[:1000][ok[:1000]])) < 1e-12
    sl = slice(1100, n)
    x, y = res["servo_x_front_left_aileron"][sl], res["servo_y_front_left_aileron"][sl]
    assert np.polyfit(x, y, 1)[0] == pytest.approx(0.8, abs=1e-6)


def test_the_documented_actuator_matches_jsbsim(baseline_run) -> None:  # type: ignore[no-untyped-def]
    cmd, pos = baseline_run.columns["cmd_left_ruddervator_rad"], baseline_run.columns["pos_left_ruddervator_rad"]
    fitted = ActuatorModel.fit(pos=pos[100:], cmd=cmd[100:])
    documented = default_actuators()["left_ruddervator"]
    assert fitted.a == pytest.approx(documented.a, abs=1e-4)
    assert fitted.b0 == pytest.approx(documented.b0, abs=1e-4)
    assert fitted.b1 == pytest.approx(documented.b1, abs=1e-4)


def test_observables_refuse_the_truth() -> None:
    from sim_worker.diagnosis.observables import TruthLeakError
    from sim_worker.specs.results import Event

    c = {k: v for k, v in _steady_log(10).items() if not k.startswith("pos_")}
    with pytest.raises(TruthLeakError, match="roll_rad"):
        Observables(columns={**c, "roll_rad": np.zeros(10)}, site=SITE)
    with pytest.raises(TruthLeakError, match="fault_active"):
        Observables(columns={**c, "fault_active": np.zeros(10)}, site=SITE)
    with pytest.raises(TruthLeakError, match="fault_onset"):
        Observables(columns=c, site=SITE, events=(Event(t_s=1.0, kind="fault_onset", name="imu.bias"),))
    with pytest.raises(ValueError, match="not flagged"):
        Observables(columns={**c, "pos_throttle_norm": np.zeros(10)}, site=SITE)
    obs = Observables(columns=c, site=SITE)
    with pytest.raises(ValueError):
        obs["imu_roll_rad"][0] = 1.0  # read-only: the analysis cannot write into its input


def test_every_feature_and_statistic_is_documented() -> None:
    from pathlib import Path

    from sim_worker.diagnosis.calibration import stat_family
    from sim_worker.diagnosis.features import FAMILIES, FEATURE_DOC

    doc = (Path(__file__).resolve().parents[1] / "docs" / "diagnosis.md").read_text()
    families = {stat_family(n) for n in _stream(_steady_log(300))[1]}
    assert families <= set(FAMILIES)  # every detection statistic feeds the features
    missing = [f for f in FAMILIES if f"`{f}" not in doc]
    assert not missing, missing
    # the per-family features follow one pattern; every other feature has its own row in the list
    singles = [n for n in FEATURE_DOC if not any(n.startswith(f + "_") for f in FAMILIES)]
    undocumented = [n for n in singles if f"| `{n}` |" not in doc]
    assert not undocumented, undocumented


# ------------------------------------------------------------------------------------ segment features


def _observables(c: dict[str, np.ndarray], positions: bool = True) -> Observables:
    cols = {k: v for k, v in c.items() if positions or not k.startswith("pos_")}
    return Observables(columns=cols, site=SITE, servo_positions_measured=positions, fdm_rate_hz=150.0)


def _servo_log(gain: float = 1.0, stuck_at_s: float | None = None, n: int = 4000) -> dict[str, np.ndarray]:
    """A steady log whose front-left aileron follows its (jittery) command through the documented actuator."""
    model = default_actuators()["front_left_aileron"]
    c = _steady_log(n)
    cmd = 0.02 * np.sin(np.arange(n) * 0.07) + 0.004 * RNG.normal(size=n)
    t = c["t_s"]
    pos = np.zeros(n)
    for k in range(1, n):
        g = gain if t[k] >= 40.0 else 1.0
        pos[k] = model.a * pos[k - 1] + g * (model.b1 * cmd[max(k - 2, 0)] + model.b0 * cmd[k - 1])
        if stuck_at_s is not None and t[k] >= stuck_at_s:
            pos[k] = pos[k - 1]
    for ch in ("front_left_aileron", "front_right_aileron", "left_ruddervator", "right_ruddervator", "throttle"):
        cname, pname = servo_columns(ch)
        c[cname] = np.zeros(n) if ch != "front_left_aileron" else cmd
        c[pname] = np.zeros(n) if ch != "front_left_aileron" else pos
    return c


def test_segment_features_of_a_servo_with_a_known_gain_and_a_stuck_one() -> None:
    from sim_worker.diagnosis.calibration import calibrate
    from sim_worker.diagnosis.detect import analyse
    from sim_worker.diagnosis.features import segment_features

    cal = calibrate([_observables(_servo_log())])
    damaged = _observables(_servo_log(gain=0.8))
    seg = segment_features(damaged, analyse(damaged, cal))
    assert seg is not None and seg.servo_channel == "front_left_aileron"
    assert seg.values["servo_gain"] == pytest.approx(0.8, abs=0.01)  # k of u_m = k u_c
    assert abs(seg.values["servo_offset"]) < 0.05 and seg.values["servo_frozen"] == 0.0
    stuck = _observables(_servo_log(stuck_at_s=40.0))
    seg = segment_features(stuck, analyse(stuck, cal))
    assert seg is not None and seg.values["servo_frozen"] == 1.0 and seg.values["servo_moves_per_s"] == 0.0
    assert seg.values["servo_gain"] == pytest.approx(0.0, abs=0.01)


def test_segment_features_of_an_attitude_step_and_a_spike() -> None:
    from sim_worker.diagnosis.calibration import calibrate
    from sim_worker.diagnosis.detect import analyse
    from sim_worker.diagnosis.features import segment_features

    cal = calibrate([_observables(_servo_log())])
    for width_s, returns in ((None, False), (0.1, True)):
        c = _servo_log()
        t = c["t_s"]
        on = (t >= 40.0) if width_s is None else (t >= 40.0) & (t < 40.0 + width_s)
        c["imu_roll_rad"] = c["imu_roll_rad"] + np.where(on, math.radians(3.0), 0.0)
        obs = _observables(c)
        seg = segment_features(obs, analyse(obs, cal))
        assert seg is not None and seg.imu_axis == "x"
        if returns:  # a spike: the disagreement came back to where it was
            assert seg.values["imu_return"] > 0.95 and seg.values["imu_jump_events"] >= 1
        else:  # a bias: a 3 deg step that stays
            assert seg.values["imu_step_rad"] == pytest.approx(math.radians(3.0), rel=0.01)
            assert seg.values["imu_return"] < 0.05 and seg.values["imu_growth_rad"] < math.radians(0.1)
