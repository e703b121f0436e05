"""A run is a flight outcome only when its state stayed finite and every planned fault became active.

Also the cause of the "same seed, different run" report (issue 11, item 3): JSBSim's brushless motor leaves its
outputs uninitialised until its first frame, and the battery, which runs before propulsion, integrated
whatever the heap held there. With an infinity there the state of charge was NaN from t = 0 and the motor cut.
"""

import ctypes
import json
import math
from pathlib import Path

import numpy as np
import pytest

from sim_worker.analysis.assess import assess_run
from sim_worker.analysis.integrity import STATE_COLUMNS, RunRefused, refusal
from sim_worker.campaign.load import campaign_from_data
from sim_worker.campaign.runner import run_campaign
from sim_worker.engine.result import RunResult
from sim_worker.engine.run import run_flight
from sim_worker.faults.catalog import resolve_fault
from sim_worker.model.fdm import initialize, open_exec
from sim_worker.specs.faults import FaultSpec, Onset
from sim_worker.specs.mission import MissionSpec
from sim_worker.specs.run import RunSpec

SHORT = MissionSpec(name="tiny", max_duration_s=12.0)


def _init(fdm: object) -> None:
    initialize(fdm, lat_deg=47.0, lon_deg=8.0, alt_msl_m=100.0, ground_elev_m=0.0, heading_rad=0.0, airspeed_mps=28.0)


def _poison_heap_with_infinities() -> None:
    """Leave freed heap chunks of every small size full of +inf, as an earlier computation might."""
    libc = ctypes.CDLL(None)
    libc.malloc.restype = ctypes.c_void_p
    libc.malloc.argtypes = [ctypes.c_size_t]
    libc.free.argtypes = [ctypes.c_void_p]
    pattern = np.full(256, np.inf).tobytes()
    chunks = []
    for size in range(96, 2048, 16):
        for _ in range(32):
            p = libc.malloc(size)
            ctypes.memmove(p, pattern[:size], size)
            chunks.append(p)
    for p in chunks:
        libc.free(p)


def test_engine_outputs_are_defined_before_the_first_frame_whatever_the_heap_held() -> None:
    _poison_heap_with_infinities()
    fdm = open_exec()
    assert fdm["propulsion/engine[0]/power-hp"] == 0.0
    assert fdm["propulsion/engine[0]/current-a"] == 0.0
    _init(fdm)
    assert fdm["systems/battery/soc-norm"] == 1.0
    assert fdm["systems/battery/energy-used-wh"] == 0.0


def test_battery_stays_finite_when_the_first_frame_power_is_infinite() -> None:
    # the battery's own guard: a selection on the first frame, not a product (0 x inf = NaN, kept forever)
    fdm = open_exec()
    fdm["propulsion/engine[0]/power-hp"] = math.inf  # what uninitialised memory held in the failing run
    _init(fdm)
    fdm["fcs/throttle-cmd-norm"] = 1.0
    for _ in range(150):
        fdm.run()
    soc = fdm["systems/battery/soc-norm"]
    assert math.isfinite(soc) and 0.99 < soc < 1.0  # one second at full power: about 0.4 Wh of 100
    assert fdm["fcs/throttle-pos-norm"] > 0.9  # the motor is not cut


@pytest.fixture(scope="module")
def short_run() -> RunResult:
    """12 s of the reference launch and climb, a servo fault 4 s in."""
    fault = resolve_fault(FaultSpec(id="servo.stuck", onset=Onset(time_s=4.0)))
    return run_flight(RunSpec(id="short", mission=SHORT, faults=[fault], seed=5))


def _copy(run: RunResult) -> RunResult:
    return RunResult(
        spec=run.spec,
        columns={k: v.copy() for k, v in run.columns.items()},
        events=list(run.events),
        end_reason=run.end_reason,
        end_time_s=run.end_time_s,
    )


def test_a_finite_run_with_its_fault_active_is_assessed(short_run: RunResult) -> None:
    assert refusal(short_run) is None
    outcome, _ = assess_run(run=short_run, baseline=None, mission=SHORT)
    assert outcome.value != "error"


@pytest.mark.parametrize("channel", ["battery_soc_norm", "alt_m", "pos_throttle_norm"])
def test_non_finite_state_is_refused_naming_channel_and_time(short_run: RunResult, channel: str) -> None:
    run = _copy(short_run)
    i = 100  # t = 2 s at 50 Hz
    run.columns[channel][i:] = np.nan
    with pytest.raises(RunRefused) as ei:
        assess_run(run=run, baseline=None, mission=SHORT)
    assert f"state channel {channel} is not finite from t = {run.columns['t_s'][i]:.2f} s" in ei.value.reason


def test_the_earliest_bad_channel_is_named_first(short_run: RunResult) -> None:
    run = _copy(short_run)
    run.columns["airspeed_mps"][300:] = np.inf
    run.columns["battery_soc_norm"][:] = np.nan
    reason = refusal(run)
    assert reason is not None and "battery_soc_norm is not finite from t = 0.00 s" in reason
    assert "and 1 more: airspeed_mps" in reason


def test_non_finite_sensed_values_are_not_state(short_run: RunResult) -> None:
    # what the flight computer saw may be anything a sensor fault made of it; the aircraft state may not
    run = _copy(short_run)
    assert "imu_roll_rad" not in STATE_COLUMNS
    run.columns["imu_roll_rad"][:] = np.nan
    assert refusal(run) is None


def test_fault_that_never_started_is_refused() -> None:
    # planned in the glide, but the 12 s mission ends in the climb: the fault never flew
    fault = resolve_fault(FaultSpec(id="servo.damage", onset=Onset(phase="glide", offset_s=10.0)))
    run = run_flight(RunSpec(id="never", mission=SHORT, faults=[fault], seed=5))
    assert not [e for e in run.events if e.kind == "fault_onset"]
    with pytest.raises(RunRefused) as ei:
        assess_run(run=run, baseline=None, mission=SHORT)
    reason = ei.value.reason
    assert "fault servo.damage planned in phase glide + 10 s never became active" in reason
    assert "t = 12.02 s, timeout, in phase climb" in reason


def test_cli_campaign_reports_a_refused_run_as_error_with_its_reason(tmp_path: Path) -> None:
    spec = campaign_from_data(
        {
            "name": "refusal",
            "mission": {"name": "tiny", "max_duration_s": 12.0},
            "seed": 1,
            "phases": ["climb", "glide"],
            "onset_offset_s": 2.0,
            "faults": [{"id": "servo.stuck"}],
        }
    )
    report = run_campaign(spec=spec, out_dir=tmp_path, workers=1, progress=False)
    by_phase = {r.phase: r for r in report.runs if r.fault is not None}
    assert by_phase["climb"].outcome.value != "error" and by_phase["climb"].error is None
    glide = by_phase["glide"]
    assert glide.outcome.value == "error"
    assert glide.error is not None and glide.error.startswith("not a flight outcome: fault servo.stuck planned")
    assert report.matrix["servo.stuck"] == {"climb": by_phase["climb"].outcome.value, "glide": "error"}
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["matrix"]["servo.stuck"]["glide"] == "error"
    assert report.exit_code() == 1  # a run errored
