"""Damage classes and metrics against the baseline (docs/domain.md §8), on the flown reference runs."""

import math

import numpy as np
import pytest
from support.flights import fly

from sim_worker.analysis import assess as A
from sim_worker.analysis.assess import assess_run
from sim_worker.engine.result import RunResult
from sim_worker.specs.common import Outcome
from sim_worker.specs.mission import REFERENCE_MISSION
from sim_worker.specs.results import Event


def _copy(run: RunResult) -> RunResult:
    return RunResult(
        spec=run.spec,
        columns={k: v.copy() for k, v in run.columns.items()},
        events=list(run.events),
        end_reason=run.end_reason,
        end_time_s=run.end_time_s,
    )


def _with_onset(run: RunResult, t_s: float) -> RunResult:
    r = _copy(run)
    r.events.append(Event(t_s=t_s, kind="fault_onset", name="test.fault"))
    r.events.sort(key=lambda e: e.t_s)
    return r


def test_baseline_against_itself_is_nominal(baseline_run: RunResult) -> None:
    outcome, m = assess_run(run=_with_onset(baseline_run, 100.0), baseline=baseline_run, mission=REFERENCE_MISSION)
    assert outcome is Outcome.nominal
    assert m.peak_roll_dev_rad == 0.0 and m.altitude_lost_m == 0.0 and m.impact
    assert m.miss_distance_m is not None and m.miss_distance_m < REFERENCE_MISSION.strike_radius_m


def test_attitude_out_of_envelope_for_the_hold_time_is_lost_control(baseline_run: RunResult) -> None:
    run = _with_onset(baseline_run, 100.0)
    i = int(np.searchsorted(run.columns["t_s"], 150.0))
    hold = round(A.LOST_HOLD_S * 50)
    run.columns["roll_rad"][i : i + hold + 1] = A.LOST_ROLL_RAD + 0.01
    assert assess_run(run=run, baseline=baseline_run, mission=REFERENCE_MISSION)[0] is Outcome.lost_control
    # one sample short of the hold time is an excursion, not a loss of control
    run2 = _with_onset(baseline_run, 100.0)
    run2.columns["roll_rad"][i : i + hold - 1] = A.LOST_ROLL_RAD + 0.01
    assert assess_run(run=run2, baseline=baseline_run, mission=REFERENCE_MISSION)[0] is Outcome.degraded


def test_impact_off_target_is_mission_failed(baseline_run: RunResult) -> None:
    run = _with_onset(baseline_run, 100.0)
    run.columns["north_m"][-1] = REFERENCE_MISSION.target_north_m - REFERENCE_MISSION.strike_radius_m - 1.0
    run.columns["east_m"][-1] = REFERENCE_MISSION.target_east_m
    outcome, m = assess_run(run=run, baseline=baseline_run, mission=REFERENCE_MISSION)
    assert outcome is Outcome.mission_failed
    assert m.miss_distance_m is not None and m.miss_distance_m > REFERENCE_MISSION.strike_radius_m


def test_no_impact_is_mission_failed(baseline_run: RunResult) -> None:
    run = _with_onset(baseline_run, 100.0)
    run.end_reason = "timeout"
    assert assess_run(run=run, baseline=baseline_run, mission=REFERENCE_MISSION)[0] is Outcome.mission_failed


def test_visible_but_harmless_effect_is_degraded(baseline_run: RunResult) -> None:
    run = _with_onset(baseline_run, 100.0)
    i = int(np.searchsorted(run.columns["t_s"], 120.0))
    run.columns["pitch_rad"][i] += A.DEGRADED_ATTITUDE_DEV_RAD * 1.5
    outcome, m = assess_run(run=run, baseline=baseline_run, mission=REFERENCE_MISSION)
    assert outcome is Outcome.degraded
    assert m.peak_pitch_dev_rad == pytest.approx(A.DEGRADED_ATTITUDE_DEV_RAD * 1.5)


def test_metrics_of_gps_spoofing(spoofed_run: RunResult, baseline_run: RunResult) -> None:
    outcome, m = assess_run(run=spoofed_run, baseline=baseline_run, mission=REFERENCE_MISSION)
    assert outcome is Outcome.mission_failed
    assert m.detection_time_s is not None and 0.0 < m.detection_time_s < 2.0
    assert m.mode_changes == 2
    assert m.miss_distance_m is not None and m.miss_distance_m > 500.0
    assert m.distance_after_fault_m is not None and m.distance_after_fault_m > 1000.0
    assert m.altitude_lost_m is not None and m.altitude_lost_m > 50.0


def test_reference_injections_give_the_expected_classes(baseline_run: RunResult) -> None:
    """Physics as physics: what each reference fault in level flight does to this aircraft."""
    expect = {
        "gps.weak_signal": {Outcome.nominal},
        "imu.bias": {Outcome.degraded},
        "baro.bias": {Outcome.mission_failed},
        "servo.stuck": {Outcome.lost_control},
    }
    for fid, allowed in expect.items():
        run = fly(fid)
        outcome, m = assess_run(run=run, baseline=baseline_run, mission=REFERENCE_MISSION)
        assert outcome in allowed, (fid, outcome, m)
    stuck = fly("servo.stuck")
    _, m = assess_run(run=stuck, baseline=baseline_run, mission=REFERENCE_MISSION)
    assert m.max_abs_roll_rad > A.LOST_ROLL_RAD and m.detection_time_s is None
    assert math.isfinite(m.peak_rate_radps)
