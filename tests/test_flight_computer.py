"""The built-in flight computer flies the mission and degrades as docs/domain.md §7 says."""

import math

import numpy as np
import pytest
from support.flights import fly

from sim_worker.analysis.assess import assess_run
from sim_worker.engine.columns import MODE_NAMES, PHASE_NAMES
from sim_worker.engine.flight_computer_link import builtin_link
from sim_worker.engine.result import RunResult
from sim_worker.engine.run import run_flight
from sim_worker.fcc.computer import FlightComputer
from sim_worker.fcc.config import FlightComputerConfig
from sim_worker.specs.mission import BUILTIN_MISSIONS, REFERENCE_MISSION
from sim_worker.specs.results import Detection
from sim_worker.specs.run import ExecutionSpec, RunSpec


def _events(run: RunResult, kind: str) -> list[tuple[float, str]]:
    return [(e.t_s, e.name) for e in run.events if e.kind == kind]


def _at(run: RunResult, t_s: float) -> int:
    return int(np.searchsorted(run.columns["t_s"], t_s))


def test_baseline_flies_every_phase_in_order_and_strikes_the_target(baseline_run: RunResult) -> None:
    assert [name for _, name in _events(baseline_run, "phase")] == ["launch", "climb", "level", "glide", "terminal"]
    c = baseline_run.columns
    miss = math.hypot(c["north_m"][-1] - REFERENCE_MISSION.target_north_m, c["east_m"][-1])
    assert miss < REFERENCE_MISSION.strike_radius_m
    assert not _events(baseline_run, "mode")  # nothing degraded without a fault


def test_level_flight_holds_altitude_and_airspeed(baseline_run: RunResult) -> None:
    c = baseline_run.columns
    level = c["phase"] == PHASE_NAMES.index("level")
    t = c["t_s"][level]
    settled = t > t[0] + 30.0
    assert np.abs(c["alt_agl_m"][level][settled] - REFERENCE_MISSION.cruise_alt_agl_m).max() < 3.0
    assert np.abs(c["airspeed_mps"][level][settled] - REFERENCE_MISSION.cruise_speed_mps).max() < 2.0
    assert np.abs(c["roll_rad"][level][settled]).max() < math.radians(5.0)


def test_glide_follows_the_slope(baseline_run: RunResult) -> None:
    c = baseline_run.columns
    glide = c["phase"] == PHASE_NAMES.index("glide")
    gamma = np.arctan2(-c["vd_mps"][glide], np.hypot(c["vn_mps"][glide], c["ve_mps"][glide]))
    steady = gamma[250:]  # after the push-over
    assert abs(float(np.median(steady)) + math.radians(REFERENCE_MISSION.glide_slope_deg)) < math.radians(0.5)


def test_gps_spoofing_event_sequence(spoofed_run: RunResult) -> None:
    """GPS judged invalid -> inertial positioning -> level-flight strategy after the DR limit."""
    cfg = FlightComputerConfig()
    onset = next(e.t_s for e in spoofed_run.events if e.kind == "fault_onset")
    detections = _events(spoofed_run, "detection")
    modes = _events(spoofed_run, "mode")
    assert detections[0][1] == "gps_invalid"
    t_invalid = detections[0][0]
    assert 0.0 < t_invalid - onset <= cfg.gps_confirm_s + 0.5  # confirmed over a short time
    reason = next(e.reason for e in spoofed_run.events if e.kind == "detection")
    assert "implausible jump" in reason
    assert [m for _, m in modes] == ["inertial", "level_flight"]
    assert modes[0][0] == t_invalid
    assert abs(modes[1][0] - modes[0][0] - cfg.dr_diverged_s) < 0.05
    # the level-flight strategy: throttle to zero, pitch ~3 deg, heading held, glide to the ground
    c = spoofed_run.columns
    i = _at(spoofed_run, modes[1][0] + 10.0)
    assert c["pos_throttle_norm"][i:].max() < 0.01
    assert abs(float(np.median(c["pitch_rad"][i:])) - cfg.level_flight_pitch_rad) < math.radians(1.5)
    yaw = c["yaw_rad"][i:]
    assert np.ptp(np.unwrap(yaw)) < math.radians(10.0)
    assert spoofed_run.end_reason == "impact"
    assert {MODE_NAMES[int(m)] for m in c["mode"][i:]} == {"level_flight"}


def test_gps_below_8_satellites_is_invalid_but_12_is_fine() -> None:
    weak = fly("gps.weak_signal")
    weaker = fly("gps.weaker_signal")
    assert not _events(weak, "detection")
    assert weak.columns["gps_satellites"].max() <= 16 and weak.columns["gps_satellites"][-100:].max() == 12
    det = next(e for e in weaker.events if e.kind == "detection")
    assert det.name == "gps_invalid" and "too few satellites" in det.reason


def test_imu_loss_holds_the_last_deflections_and_keeps_speed_control() -> None:
    run = fly("imu.disconnection")
    cfg = FlightComputerConfig()
    onset = next(e.t_s for e in run.events if e.kind == "fault_onset")
    mode = next(e for e in run.events if e.kind == "mode")
    assert mode.name == "imu_hold"
    assert 0.0 < mode.t_s - onset <= cfg.imu_confirm_s + 0.05
    c = run.columns
    i0, i1 = _at(run, onset + 0.1), run.n_samples
    for ch in ("front_left_aileron_rad", "front_right_aileron_rad", "left_ruddervator_rad", "right_ruddervator_rad"):
        held = c[f"cmd_{ch}"][i0:i1]
        assert np.ptp(held) == 0.0, ch  # exactly held
    assert np.ptp(c["cmd_throttle_norm"][i0:i1]) > 0.05  # speed control still acts on the throttle


def test_servo_faults_are_not_reported_to_the_flight_computer() -> None:
    run = fly("servo.bias")
    assert not _events(run, "mode") and not _events(run, "detection")
    c = run.columns
    onset = next(e.t_s for e in run.events if e.kind == "fault_onset")
    i = _at(run, onset + 20.0)
    # the actual deflection is 2 deg below the command on every surface (after the servo lag)
    for ch in ("front_left_aileron_rad", "left_ruddervator_rad"):
        offset = c[f"pos_{ch}"][i:i + 500] - c[f"cmd_{ch}"][i:i + 500]
        assert abs(float(np.median(offset)) - math.radians(-2.0)) < math.radians(0.2)


# ------------------------------------------------------------------ a diverging attitude source (docs/domain.md §7.4)


def _fly_watched(spec: RunSpec) -> tuple[RunResult, FlightComputer]:
    """Fly with a built-in flight computer we keep a handle on (to read its cross-checks)."""
    link = builtin_link(spec=spec, fc_rate_hz=spec.execution.fc_rate_hz)
    return run_flight(spec, link=link), link.fc


def test_a_drifting_attitude_is_caught_and_the_deflections_held(baseline_run: RunResult) -> None:
    """imu.drift at its reference injection (roll and yaw, 0.25 deg/s for 40 s): the monitor of dead and
    jumping outputs sees nothing, the cross-check sees the attitude the gyros do not explain."""
    run = fly("imu.drift")
    onset = next(e.t_s for e in run.events if e.kind == "fault_onset")
    end = next(e.t_s for e in run.events if e.kind == "fault_end")
    det = [e for e in run.events if e.kind == "detection"]
    assert [e.name for e in det][:1] == [Detection.imu_diverged], det
    t_det = det[0].t_s
    # slow: well after the onset (not a jump), before the drift window ends (10 deg at its end)
    assert 10.0 < t_det - onset < end - onset
    assert "gyros do not explain" in det[0].reason or "gravity direction" in det[0].reason
    mode = next(e for e in run.events if e.kind == "mode")
    assert mode.name == "imu_hold" and mode.t_s == t_det and "diverging" in mode.reason
    # the drift ends, the AHRS snaps back (a jump): the cross-checks start afresh and trust it again
    back = [e for e in det if e.name == Detection.imu_valid]
    cfg = FlightComputerConfig()
    assert back and end < back[0].t_s <= end + cfg.attitude_recover_s + 0.1, (back, end)
    c = run.columns
    i0, i1 = _at(run, t_det + 0.05), _at(run, back[0].t_s)
    for ch in ("front_left_aileron_rad", "front_right_aileron_rad", "left_ruddervator_rad", "right_ruddervator_rad"):
        assert np.ptp(c[f"cmd_{ch}"][i0:i1]) == 0.0, ch  # held exactly, as for a lost IMU
        assert np.ptp(c[f"cmd_{ch}"][i1:]) > 0.0, ch  # flown again afterwards
    assert np.ptp(c["cmd_throttle_norm"][i0:i1]) > 0.01  # speed control kept
    # the drift was real when it was caught: the AHRS roll was off the true roll by about the limit
    off = abs(c["imu_roll_rad"][i0] - c["roll_rad"][i0])
    assert 0.5 * cfg.attitude_rate_limit_rad < off < 3.0 * cfg.attitude_rate_limit_rad
    _, m = assess_run(run=run, baseline=baseline_run, mission=REFERENCE_MISSION)
    assert m.detection_time_s == pytest.approx(t_det - onset)


def test_a_pitch_drift_is_caught_too() -> None:
    run = fly("imu.drift", channels=["y"], params={"rate_y": 0.25})
    det = next(e for e in run.events if e.kind == "detection")
    assert det.name == Detection.imu_diverged and "pitch" in det.reason


def test_a_slow_drift_is_caught_against_gravity() -> None:
    """0.1 deg/s: too slow for the rate cross-check's memory (D * tau = 6 deg settles slowly), the
    accelerometers' gravity direction in steady flight catches it."""
    run = fly("imu.drift", channels=["x"], params={"rate_x": 0.1}, duration_s=120.0)
    det = next(e for e in run.events if e.kind == "detection")
    assert det.name == Detection.imu_diverged and "gravity direction" in det.reason and "roll" in det.reason


def test_a_bias_step_is_left_to_the_jump_monitor() -> None:
    """A bias that appears at once (3 deg roll, 5 deg yaw) is not a divergence: flown through, as before."""
    run = fly("imu.bias")
    assert not [e for e in run.events if e.kind in ("detection", "mode")]


FAULT_FREE = [
    ("reference", 0, None, 50.0, "none"),
    ("reference", 1, (0.0, -15.0), 50.0, "none"),
    ("short", 2, None, 50.0, "none"),
    ("short", 3, (10.0, 10.0), 50.0, "none"),
    ("short", 1, None, 250.0, "none"),
    # the shift campaign's weather: in moderate turbulence the first fix after launch put the wind estimate
    # 10 m/s off, and a fault-free flight tripped the course check (-12 deg) and went down (docs/domain.md §7.4)
    ("short", 7, (6.96, 3.94), 50.0, "moderate"),
    ("reference", 4, (-1.0, -7.9), 50.0, "moderate"),
]


@pytest.mark.parametrize(("mission", "seed", "wind", "fc_rate_hz", "turbulence"), FAULT_FREE)
def test_no_false_divergence_in_fault_free_flight(
    mission: str, seed: int, wind: tuple[float, float] | None, fc_rate_hz: float, turbulence: str
) -> None:
    """No trip, and every cross-check stays below half its limit (the margin turbulence will take)."""
    m = BUILTIN_MISSIONS[mission].model_copy(update={"turbulence": turbulence})
    if wind is not None:
        m = m.model_copy(update={"wind_north_mps": wind[0], "wind_east_mps": wind[1]})
    ex = ExecutionSpec(fdm_rate_hz=max(150.0, fc_rate_hz), fc_rate_hz=fc_rate_hz)
    run, fc = _fly_watched(RunSpec(mission=m, seed=seed, execution=ex))
    assert run.end_reason == "impact"
    assert not [e for e in run.events if e.kind in ("detection", "mode")]
    peaks = fc.attitude_check.peaks
    assert max(peaks.values()) < 0.5, peaks
    assert min(peaks.values()) > 0.0, peaks  # every check did look
