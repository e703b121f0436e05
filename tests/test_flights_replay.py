"""Open-loop replay: a run replayed through its own commands comes back exactly (docs/flights.md §5)."""

from pathlib import Path

import numpy as np
import pytest

from sim_worker.engine.result import RunResult
from sim_worker.engine.run import run_flight
from sim_worker.flights import export
from sim_worker.flights.record import FlightImportError, import_flight
from sim_worker.flights.replay import ReplayChannelMap, load_channel_map, replay_flight, replay_run
from sim_worker.specs.mission import MissionSpec
from sim_worker.specs.run import RunSpec


@pytest.fixture(scope="module")
def run30() -> RunResult:
    """30 s of the reference mission in light turbulence (the plant's own seeded turbulence is replayed too)."""
    return run_flight(RunSpec(id="r30", seed=3, mission=MissionSpec(max_duration_s=30.0, turbulence="light")))


def test_a_run_replayed_through_its_commands_reproduces_its_true_state(run30: RunResult) -> None:
    spec = run30.spec
    res, model = replay_run(run30.columns, mission=spec.mission, fdm_rate_hz=spec.execution.fdm_rate_hz, seed=spec.seed)
    assert res.reference == "truth" and res.duration_s == pytest.approx(30.0, abs=0.05)
    assert len(res.metrics) == 11
    # the same plant, the same inputs in the same order: the state comes back bit for bit (error 0.0)
    assert max(res.max_abs_error.values()) == 0.0
    assert np.array_equal(model["roll_rad"], run30.columns["roll_rad"])
    assert all(m.theil_u == 0.0 for m in res.metrics)


def test_a_wrong_channel_map_departs(run30: RunResult) -> None:
    spec = run30.spec
    swapped = ReplayChannelMap.model_validate(
        {"front_left_aileron": {"source": "cmd_front_left_aileron_rad", "scale": -1.0},
         "front_right_aileron": {"source": "cmd_front_right_aileron_rad", "scale": -1.0}}
    )  # fmt: skip
    res, _ = replay_run(run30.columns, mission=spec.mission, seed=spec.seed, channel_map=swapped)
    assert res.max_abs_error["roll_rad"] > 0.05  # reversed ailerons: the model rolls away from the record


def test_a_flight_log_of_the_run_replays_close_to_its_observables(tmp_path: Path) -> None:
    calm = run_flight(RunSpec(id="calm", mission=MissionSpec(max_duration_s=30.0)))
    p = tmp_path / "r.ulg"
    export.write_ulog(calm.columns, p)
    f = import_flight(p)
    res, _ = replay_flight(f.columns)
    assert res.reference == "observables"
    # open loop from the first logged row (sensed, noisy initial state, PWM-free float commands): close, not exact
    assert res.error_at_s["imu_pitch_rad"]["2"] < 0.02 and res.error_at_s["imu_roll_rad"]["2"] < 0.02
    assert res.max_abs_error["imu_pitch_rad"] > res.error_at_s["imu_pitch_rad"]["2"]  # and it departs with time


def test_channel_map_errors_name_the_field(run30: RunResult, tmp_path: Path) -> None:
    m = tmp_path / "map.yaml"
    m.write_text("throttle: {source: cmd_throttle_norm, scale: 1000}\n")
    with pytest.raises(FlightImportError, match=r"channel map .*: throttle\.scale: "):
        load_channel_map(m)
    m.write_text("throttle: {source: rc_throttle}\n")
    with pytest.raises(FlightImportError, match="lacks the channels the channel map names: rc_throttle"):
        replay_run(run30.columns, mission=run30.spec.mission, channel_map=load_channel_map(m))
