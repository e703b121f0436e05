"""Sensor models: noise statistics, GPS degradation with satellites, rates, latency, determinism, air data."""

from __future__ import annotations

import itertools
import math
import timeit
from dataclasses import asdict

import numpy as np
import pytest
from scipy.constants import zero_Celsius

from sim_worker.faults.catalog import resolve_fault
from sim_worker.fcc.packets import (
    ABS_PRESSURE_UPDATED,
    ACCEL_UPDATED,
    ATTITUDE_UPDATED,
    DIFF_PRESSURE_UPDATED,
    GYRO_UPDATED,
    MAG_UPDATED,
    PRESSURE_ALT_UPDATED,
    TEMPERATURE_UPDATED,
    GpsPacket,
    SensorPacket,
)
from sim_worker.sensors.config import SensorConfig
from sim_worker.sensors.gps import hdop
from sim_worker.sensors.suite import SensorSuite
from sim_worker.sensors.truth import Truth
from sim_worker.specs.faults import FaultSpec, Onset, ResolvedFault
from sim_worker.units import (
    DEG_TO_RAD,
    EARTH_RADIUS_M,
    HPA_TO_PA,
    PA_TO_HPA,
    alt_m_from_pressure_pa,
    pressure_pa_from_alt_m,
    wrap_pi,
)

FC = 50.0
DT = 1.0 / FC
LAT0, LON0 = 45.0, 7.0


def static_truth() -> Truth:
    """Level flight north-east at 400 m, constant."""
    return Truth(
        lat_deg=LAT0,
        lon_deg=LON0,
        alt_msl_m=400.0,
        vn_mps=30.0,
        ve_mps=20.0,
        vd_mps=0.0,
        roll_rad=0.1,
        pitch_rad=0.05,
        yaw_rad=1.0,
        p_radps=0.01,
        q_radps=0.02,
        r_radps=0.03,
        ax_mps2=0.5,
        ay_mps2=0.0,
        az_mps2=-9.8,
        airspeed_mps=40.0,
        qbar_pa=900.0,
        pressure_pa=pressure_pa_from_alt_m(400.0),
        temperature_k=285.0,
    )


def run(
    *,
    ticks: int,
    seed: int = 1,
    config: SensorConfig | None = None,
    faults: list[ResolvedFault] | None = None,
    truth_fn=None,
) -> tuple[list[dict], list[dict]]:
    """Sample a suite; returns per-tick sensor and GPS packet dicts."""
    suite = SensorSuite(
        config=config or SensorConfig(),
        seed=seed,
        fc_rate_hz=FC,
        duration_s=ticks * DT,
        lat0_deg=LAT0,
        lon0_deg=LON0,
        faults=faults or [],
    )
    tr, sp, gp = static_truth(), SensorPacket(), GpsPacket()
    ss, gs = [], []
    for i in range(ticks):
        tr.t_s = i * DT
        if truth_fn is not None:
            truth_fn(tr)
        suite.sample(tr, sp, gp)
        ss.append(asdict(sp))
        gs.append(asdict(gp))
    return ss, gs


QUIET_BIAS = SensorConfig(gyro_bias_dps=0.0, accel_bias_mps2=0.0)


def test_imu_noise_statistics() -> None:
    """Gyro, accel and AHRS noise std match the config (white part, bias off)."""
    c = QUIET_BIAS
    ss, _ = run(ticks=20000, config=c)
    tr = static_truth()
    arr = {k: np.array([s[k] for s in ss]) for k in ss[0]}
    checks = [
        ("xgyro_radps", tr.p_radps, c.gyro_noise_dps * DEG_TO_RAD),
        ("zgyro_radps", tr.r_radps, c.gyro_noise_dps * DEG_TO_RAD),
        ("yacc_mps2", tr.ay_mps2, c.accel_noise_mps2),
        ("roll_rad", tr.roll_rad, c.attitude_noise_deg * DEG_TO_RAD),
        ("pitch_rad", tr.pitch_rad, c.attitude_noise_deg * DEG_TO_RAD),
        ("yaw_rad", tr.yaw_rad, c.heading_noise_deg * DEG_TO_RAD),
    ]
    for key, true, sigma in checks:
        err = arr[key] - true
        assert abs(err.mean()) < 4 * sigma / math.sqrt(len(err)), key
        assert err.std() == pytest.approx(sigma, rel=0.05), key


def test_reference_accuracies() -> None:
    """Defaults are the reference accuracy (docs/domain.md §4): attitude 0.1 deg, heading 0.2 deg."""
    c = SensorConfig()
    assert c.attitude_noise_deg == 0.1 and c.heading_noise_deg == 0.2


def test_bias_instability_adds_slow_error() -> None:
    """With bias instability on, the gyro error has a slowly varying mean (correlated part)."""
    c = SensorConfig(gyro_noise_dps=0.0, gyro_bias_dps=0.01, gyro_bias_tau_s=100.0)
    ss, _ = run(ticks=20000, config=c)
    err = np.array([s["xgyro_radps"] for s in ss]) - static_truth().p_radps
    assert 0.0 < np.abs(err).max() < 6 * 0.01 * DEG_TO_RAD
    assert np.corrcoef(err[:-1], err[1:])[0, 1] > 0.99


def test_air_data_noise_and_consistency() -> None:
    """Diff pressure and static pressure noise; pressure altitude = ISA altitude of the reported pressure."""
    c = SensorConfig()
    ss, _ = run(ticks=20000, config=c)
    tr = static_truth()
    dp = np.array([s["diff_pressure_hpa"] for s in ss]) * HPA_TO_PA - tr.qbar_pa
    assert dp.std() == pytest.approx(c.diff_pressure_noise_pa, rel=0.05)
    p = np.array([s["abs_pressure_hpa"] for s in ss]) * HPA_TO_PA - tr.pressure_pa
    assert p.std() == pytest.approx(c.baro_noise_pa, rel=0.05)
    for s in ss[:200]:
        assert s["pressure_alt_m"] == pytest.approx(
            alt_m_from_pressure_pa(s["abs_pressure_hpa"] * HPA_TO_PA), abs=1e-9
        )
        assert s["pressure_alt_m"] == pytest.approx(400.0, abs=1.5)
        assert s["temperature_c"] == pytest.approx(285.0 - zero_Celsius, abs=0.3)


def test_mag_field() -> None:
    """Body field has the earth field's magnitude; level north-facing gives the NED components."""
    c = SensorConfig(mag_noise_gauss=0.0)

    def north_level(tr: Truth) -> None:
        tr.roll_rad = tr.pitch_rad = tr.yaw_rad = 0.0

    ss, _ = run(ticks=10, config=c, truth_fn=north_level)
    s = ss[1]
    inc, dec = c.mag_inclination_deg * DEG_TO_RAD, c.mag_declination_deg * DEG_TO_RAD
    h = c.mag_field_gauss * math.cos(inc)
    assert s["xmag_gauss"] == pytest.approx(h * math.cos(dec))
    assert s["ymag_gauss"] == pytest.approx(h * math.sin(dec))
    assert s["zmag_gauss"] == pytest.approx(c.mag_field_gauss * math.sin(inc))
    ss, _ = run(ticks=10, config=c)
    norm = math.sqrt(sum(ss[1][k] ** 2 for k in ("xmag_gauss", "ymag_gauss", "zmag_gauss")))
    assert norm == pytest.approx(c.mag_field_gauss)
    # heading 90 deg: the north component appears on -y
    ss, _ = run(ticks=10, config=c, truth_fn=east_level)
    assert ss[1]["ymag_gauss"] == pytest.approx(-h * math.cos(dec), abs=1e-12)


def east_level(tr: Truth) -> None:
    """Wings level, heading east."""
    tr.roll_rad = tr.pitch_rad = 0.0
    tr.yaw_rad = math.pi / 2


def test_rates_and_fields_updated() -> None:
    """IMU/AHRS and airspeed every tick, baro and mag at 25 Hz (interleaved), GPS 5 Hz."""
    ss, gs = run(ticks=40)
    imu = ACCEL_UPDATED | GYRO_UPDATED | ATTITUDE_UPDATED | DIFF_PRESSURE_UPDATED
    baro = ABS_PRESSURE_UPDATED | PRESSURE_ALT_UPDATED | TEMPERATURE_UPDATED
    for i, s in enumerate(ss):
        u = s["fields_updated"]
        assert u & imu == imu
        assert bool(u & baro) == (i % 2 == 0) and (u & baro in (0, baro))
        assert bool(u & MAG_UPDATED) == (i % 2 == 1)
    upd = [i for i, g in enumerate(gs) if g["updated"]]
    assert upd == [5, 15, 25, 35]


def test_stale_fields_hold() -> None:
    """A field not refreshed keeps its last value."""
    ss, gs = run(ticks=40)
    for i in range(1, 40):
        if not ss[i]["fields_updated"] & MAG_UPDATED:
            assert ss[i]["xmag_gauss"] == ss[i - 1]["xmag_gauss"]
        if not ss[i]["fields_updated"] & PRESSURE_ALT_UPDATED:
            assert ss[i]["pressure_alt_m"] == ss[i - 1]["pressure_alt_m"]
        if not gs[i]["updated"]:
            assert {k: v for k, v in gs[i].items() if k != "updated"} == {
                k: v for k, v in gs[i - 1].items() if k != "updated"
            }


def test_gps_latency() -> None:
    """The fix delivered at t is of the state at t - 0.1 s, stamped with its time of validity."""
    c = SensorConfig(gps_uere_m=1e-9, gps_vel_uere_mps=0.0)

    def moving(tr: Truth) -> None:
        tr.lat_deg = LAT0 + 1e-4 * tr.t_s
        tr.vn_mps = 10.0 * tr.t_s

    _, gs = run(ticks=200, config=c, truth_fn=moving)
    for i, g in enumerate(gs):
        if g["updated"]:
            t_fix = i * DT - 0.1
            assert g["time_s"] == pytest.approx(t_fix, abs=1e-12)
            assert g["lat_deg"] == pytest.approx(LAT0 + 1e-4 * t_fix, abs=1e-12)
            assert g["vn_mps"] == pytest.approx(10.0 * t_fix, abs=1e-12)


def test_hdop_calibration_and_monotone_eph() -> None:
    """HDOP(15) ~ 0.9, (12) ~ 1.1, (7) ~ 2.5; eph strictly worse with fewer satellites."""
    c = SensorConfig()
    assert 0.8 <= hdop(c, 15) <= 1.0
    assert 1.0 <= hdop(c, 12) <= 1.25
    assert 2.2 <= hdop(c, 7) <= 2.8
    eph = []
    for n in range(4, 25):
        _, gs = run(ticks=20, faults=[sats(n)])
        eph.append(next(g["eph_m"] for g in gs if g["updated"]))
    assert all(a > b for a, b in itertools.pairwise(eph))


def sats(n: int, t0: float = 0.0) -> ResolvedFault:
    """Force the satellite count from t0."""
    return resolve_fault(FaultSpec(id="gps.weak_signal", params={"satellites": n}, onset=Onset(time_s=t0)))


@pytest.mark.parametrize(("n", "fix"), [(0, 1), (3, 1), (4, 2), (5, 2), (6, 3), (7, 3), (15, 3)])
def test_fix_quality(n: int, fix: int) -> None:
    """No fix below 4 satellites, 2D with 4-5, 3D from 6."""
    _, gs = run(ticks=30, faults=[sats(n)])
    got = [g for g in gs if g["updated"]]
    assert got and all(g["fix_type"] == fix and g["satellites_visible"] == n for g in got)
    if fix == 1:
        assert all(g["lat_deg"] == 0.0 and g["eph_m"] == 99.99 for g in got)
    if fix == 2:
        assert all(g["epv_m"] == 99.99 for g in got)


def gps_errors(gs: list[dict]) -> np.ndarray:
    """North/east position errors (m) of the delivered fixes."""
    out = []
    for g in gs:
        if g["updated"]:
            n = (g["lat_deg"] - LAT0) * DEG_TO_RAD * EARTH_RADIUS_M
            e = (g["lon_deg"] - LON0) * DEG_TO_RAD * EARTH_RADIUS_M * math.cos(LAT0 * DEG_TO_RAD)
            out.append((n, e))
    return np.array(out)


def test_gps_error_std_scales_with_satellites() -> None:
    """Position error std ~ eph/sqrt(2) per axis; larger at 7 than at 12 than at 15 satellites."""
    c = SensorConfig(gps_error_tau_s=1.0)
    stds = {}
    for n in (15, 12, 7):
        _, gs = run(ticks=50000, config=c, faults=[sats(n)], seed=2)
        err = gps_errors(gs)
        eph = c.gps_uere_m * hdop(c, n)
        stds[n] = err.std(axis=0)
        assert stds[n] == pytest.approx([eph / math.sqrt(2)] * 2, rel=0.08)
    assert (stds[7] > 2 * stds[15]).all() and (stds[12] > stds[15]).all()


def test_gps_error_is_correlated() -> None:
    """The default position error wanders (Gauss-Markov, ~1 min), it is not white."""
    _, gs = run(ticks=20000)
    err = gps_errors(gs)[:, 0]
    assert np.corrcoef(err[:-1], err[1:])[0, 1] > 0.95


def test_satellites_wander_slowly() -> None:
    """Nominal 15, +-1, changing rarely."""
    _, gs = run(ticks=60000)
    n = np.array([g["satellites_visible"] for g in gs if g["updated"]])
    assert set(n.tolist()) <= {14, 15, 16} and n[0] == 15
    changes = np.count_nonzero(np.diff(n))
    assert 3 <= changes <= 120  # 20 min, mean dwell 40 s


def test_gps_velocity_and_course() -> None:
    """Ground speed and course from the NED velocity."""
    _, gs = run(ticks=100)
    for g in gs:
        if g["updated"]:
            assert g["vel_mps"] == pytest.approx(math.hypot(30.0, 20.0), abs=1.0)
            assert wrap_pi(g["cog_rad"] - math.atan2(20.0, 30.0)) == pytest.approx(0.0, abs=0.05)
            assert g["fix_type"] == 3 and g["satellites_visible"] == 15


def test_determinism() -> None:
    """Same seed: identical bit for bit; other seed: different."""
    a = run(ticks=500, seed=7)
    b = run(ticks=500, seed=7)
    c = run(ticks=500, seed=8)
    assert a == b
    assert a[0] != c[0] and a[1] != c[1]


def test_noise_repeats_beyond_duration() -> None:
    """Sampling past duration_s keeps working (noise reused)."""
    suite = SensorSuite(
        config=SensorConfig(), seed=0, fc_rate_hz=FC, duration_s=1.0, lat0_deg=LAT0, lon0_deg=LON0
    )
    tr, sp, gp = static_truth(), SensorPacket(), GpsPacket()
    for i in range(500):
        tr.t_s = i * DT
        suite.sample(tr, sp, gp)
    assert sp.roll_rad == pytest.approx(0.1, abs=0.01) and gp.fix_type == 3


def test_bad_rate_refused() -> None:
    """A sensor rate that does not divide the FC rate is refused."""
    with pytest.raises(ValueError, match="baro_rate_hz"):
        SensorSuite(
            config=SensorConfig(baro_rate_hz=30.0),
            seed=0,
            fc_rate_hz=FC,
            duration_s=1.0,
            lat0_deg=LAT0,
            lon0_deg=LON0,
        )


def test_sample_is_cheap() -> None:
    """A few microseconds per tick without faults (loose bound for slow CI machines)."""
    suite = SensorSuite(
        config=SensorConfig(), seed=0, fc_rate_hz=FC, duration_s=100.0, lat0_deg=LAT0, lon0_deg=LON0
    )
    tr, sp, gp = static_truth(), SensorPacket(), GpsPacket()
    n = 20000
    per_tick = min(timeit.repeat(lambda: suite.sample(tr, sp, gp), number=n, repeat=3)) / n
    assert per_tick < 20e-6


def test_pressure_helpers_roundtrip() -> None:
    """ISA helpers (used by baro and baro.bias) invert each other."""
    for h in (0.0, 150.0, 400.0, 3000.0):
        assert alt_m_from_pressure_pa(pressure_pa_from_alt_m(h)) == pytest.approx(h, abs=1e-6)
    assert PA_TO_HPA * HPA_TO_PA == 1.0
