"""The attitude cross-checks of the built-in flight computer (docs/domain.md §7.4) on synthetic signals:
what each check sees, what it ignores, and when it trips."""

import math

import pytest

from sim_worker.fcc.config import FlightComputerConfig
from sim_worker.fcc.monitor import AttitudeCrossCheck
from sim_worker.fcc.packets import GpsPacket, SensorPacket
from sim_worker.units import DEG_TO_RAD, G0_MPS2

DT = 0.02
CFG = FlightComputerConfig()


def body_rates(roll: float, pitch: float, d_roll: float, d_pitch: float, d_yaw: float) -> tuple[float, float, float]:
    """Euler angle rates -> body rates (the inverse of the kinematics the check integrates)."""
    sr, cr, sp, cp = math.sin(roll), math.cos(roll), math.sin(pitch), math.cos(pitch)
    return d_roll - d_yaw * sp, d_pitch * cr + d_yaw * cp * sr, -d_pitch * sr + d_yaw * cp * cr


def level_accel(roll: float, pitch: float) -> tuple[float, float, float]:
    """Specific force in unaccelerated flight: -g in body axes."""
    return (
        G0_MPS2 * math.sin(pitch),
        -G0_MPS2 * math.sin(roll) * math.cos(pitch),
        -G0_MPS2 * math.cos(roll) * math.cos(pitch),
    )


def fly(
    seconds: float,
    *,
    attitude=lambda t: (0.0, 0.03, 0.0),  # (roll, pitch, yaw) of the aircraft at t
    ahrs_error=lambda t: (0.0, 0.0, 0.0),  # what the AHRS adds
    accel=None,  # specific force at t (default: unaccelerated flight)
    airspeed_mps: float = 40.0,
    wind=(0.0, 0.0),  # north, east
    gyro_bias=(0.0, 0.0, 0.0),
    check: AttitudeCrossCheck | None = None,
) -> tuple[AttitudeCrossCheck, float | None, str]:
    """Feed the check for `seconds`; returns it, the time of the first verdict and the verdict."""
    chk = check or AttitudeCrossCheck(dt_s=DT, config=CFG)
    first: float | None = None
    verdict = ""
    for k in range(round(seconds / DT)):
        t = k * DT
        roll, pitch, yaw = attitude(t)
        nxt = attitude(t + 1e-4)
        rates = body_rates(roll, pitch, *((n - a) / 1e-4 for n, a in zip(nxt, (roll, pitch, yaw), strict=True)))
        er = ahrs_error(t)
        fx, fy, fz = accel(t) if accel is not None else level_accel(roll, pitch)
        s = SensorPacket(
            time_s=t,
            roll_rad=roll + er[0],
            pitch_rad=pitch + er[1],
            yaw_rad=yaw + er[2],
            xgyro_radps=rates[0] + gyro_bias[0],
            ygyro_radps=rates[1] + gyro_bias[1],
            zgyro_radps=rates[2] + gyro_bias[2],
            xacc_mps2=fx,
            yacc_mps2=fy,
            zacc_mps2=fz,
        )
        fix = k % 10 == 0  # 5 Hz
        air = airspeed_mps * math.cos(pitch)
        g = GpsPacket(
            time_s=t,
            fix_type=3,
            vn_mps=air * math.cos(yaw) + wind[0],
            ve_mps=air * math.sin(yaw) + wind[1],
            updated=fix,
        )
        v = chk.update(s, g, airspeed_mps=airspeed_mps, gps_trusted=True, launched=True)
        if v and first is None:
            first, verdict = t, v
    return chk, first, verdict


def test_consistent_manoeuvres_leave_every_residual_near_zero() -> None:
    """Rolling, pitching and turning, the AHRS agreeing with the gyros: the rate check stays quiet."""
    chk, first, _ = fly(120.0, attitude=lambda t: (0.4 * math.sin(0.3 * t), 0.03 + 0.1 * math.sin(0.2 * t), 0.2 * t))
    assert first is None
    assert chk.peaks["rate"] < 0.05, chk.peaks


def test_a_constant_drift_trips_the_rate_check_when_predicted() -> None:
    """A drift D settles at D * tau; it crosses the limit L at -tau * ln(1 - L / (D tau)), plus the smoothing."""
    d = 0.25 * DEG_TO_RAD
    pulling = lambda t: (0.0, 0.0, -1.2 * G0_MPS2)  # noqa: E731 (1.2 g: never steady, the gravity check stays out)
    chk, first, verdict = fly(60.0, accel=pulling, ahrs_error=lambda t: (d * t, 0.0, 0.0))
    tau, lim = CFG.attitude_rate_tau_s, CFG.attitude_rate_limit_rad
    expected = -tau * math.log(1.0 - lim / (d * tau)) + CFG.attitude_smoothing_s
    assert first is not None and first == pytest.approx(expected, abs=1.0)
    assert verdict.startswith("roll +") and "gyros do not explain" in verdict
    assert chk.grav == [0.0, 0.0]


def test_a_step_below_the_limit_decays_away() -> None:
    chk, first, _ = fly(200.0, ahrs_error=lambda t: (0.0, 0.0, 0.8 * CFG.attitude_rate_limit_rad if t > 10 else 0.0))
    assert first is None
    assert 0.7 < chk.peaks["rate"] < 0.8  # it was seen ...
    assert chk.ratios()[0] < 0.1  # ... and forgotten


def test_the_gravity_check_sees_an_offset_in_steady_flight_only() -> None:
    off = 1.2 * CFG.attitude_gravity_limit_rad
    # rotating all the time (turning at 0.1 rad/s): never steady, the gravity check never updates
    chk, _, _ = fly(60.0, attitude=lambda t: (0.0, 0.03, 0.1 * t), ahrs_error=lambda t: (0.0, off, 0.0))
    assert chk.grav == [0.0, 0.0]
    # steady flight: the offset is found (it grew slowly: the rate check forgets it meanwhile)
    chk, first, verdict = fly(40.0, ahrs_error=lambda t: (min(t / 20.0, 1.0) * off, 0.0, 0.0))
    assert first is not None and "gravity direction" in verdict and verdict.startswith("roll")


def test_a_gentle_coordinated_turn_is_not_an_attitude_error() -> None:
    """In a coordinated turn the accelerometers feel no bank; the turn rate says how much there is."""
    bank = 3.0 * DEG_TO_RAD
    v = 40.0
    psi_dot = G0_MPS2 * math.tan(bank) / v
    n = 1.0 / math.cos(bank)  # load factor, along body z
    chk, first, _ = fly(
        60.0, attitude=lambda t: (bank, 0.0, psi_dot * t), accel=lambda t: (0.0, 0.0, -G0_MPS2 * n), airspeed_mps=v
    )
    assert abs(chk.grav[0]) < 0.1 * CFG.attitude_gravity_limit_rad  # steady, updated, and agreeing
    assert first is None


def test_the_heading_check_learns_the_wind_and_catches_a_heading_error_the_gyros_share() -> None:
    """An AHRS whose heading integrates a biased yaw gyro: gyros and heading agree (the rate check is blind),
    the GPS course does not."""
    wind = (5.0, -12.0)
    chk, first, _ = fly(200.0, attitude=lambda t: (0.0, 0.03, 0.3), wind=wind)
    assert first is None and chk.peaks["heading"] < 0.05 and chk.wind is not None
    assert chk.wind == pytest.approx(wind, abs=0.1)
    bias = 0.1 * DEG_TO_RAD
    chk.prev_rates = (0.0, 0.0, bias)  # the biased gyro from here on (its first sample was not)
    chk, first, verdict = fly(
        300.0,
        attitude=lambda t: (0.0, 0.03, 0.3),
        wind=wind,
        ahrs_error=lambda t: (0.0, 0.0, bias * t),
        gyro_bias=(0.0, 0.0, bias),
        check=chk,
    )
    assert chk.peaks["rate"] < 0.2, chk.peaks
    assert first is not None and verdict.startswith("heading") and "GPS course" in verdict


def test_agreement_needs_every_check_within_half_its_limit() -> None:
    chk, _, _ = fly(10.0, ahrs_error=lambda t: (0.0, 1.0 * DEG_TO_RAD, 0.0))
    assert chk.agrees() and chk.peaks["gravity"] > 0.0
    chk.grav[1] = 0.6 * CFG.attitude_gravity_limit_rad
    assert not chk.agrees()
    chk.reset()
    assert chk.agrees() and chk.grav == [0.0, 0.0] and chk.peaks["gravity"] > 0.0  # the peaks survive a reset
