"""The run engine: determinism, recording, rates, ends of a run."""

import itertools
import math
import time

import numpy as np
import pytest
from pydantic import ValidationError
from support.flights import fly

from sim_worker.engine.columns import COLUMNS, MODE_NAMES, PHASE_NAMES
from sim_worker.engine.flight_computer_link import BuiltinLink, builtin_link
from sim_worker.engine.result import RunResult
from sim_worker.engine.run import IMPACT_AGL_M, run_flight
from sim_worker.fcc.packets import ActuatorCommand, GpsPacket, SensorPacket
from sim_worker.specs.mission import MissionSpec
from sim_worker.specs.run import ExecutionSpec, RunSpec
from sim_worker.specs.telemetry import TelemetryFrame
from sim_worker.units import metres_per_degree


def _same(a: RunResult, b: RunResult) -> bool:
    return all(np.array_equal(a.columns[k], b.columns[k], equal_nan=True) for k in COLUMNS)


def test_same_spec_and_seed_is_bit_identical(baseline_run: RunResult) -> None:
    again = fly()
    assert _same(baseline_run, again)
    assert [e.model_dump() for e in again.events] == [e.model_dump() for e in baseline_run.events]


def test_bit_identical_with_a_fault_too(spoofed_run: RunResult) -> None:
    assert _same(spoofed_run, fly("gps.spoofing"))


def test_another_seed_changes_the_noise_not_the_mission(baseline_run: RunResult) -> None:
    other = fly(seed=1)
    assert not _same(baseline_run, other)
    assert other.end_reason == "impact"
    # sensor noise differs...
    n = min(other.n_samples, baseline_run.n_samples)
    assert not np.array_equal(other.columns["imu_roll_rad"][:n], baseline_run.columns["imu_roll_rad"][:n])
    # ...the flight is the same mission: impact within seconds of the other seed's
    assert abs(other.end_time_s - baseline_run.end_time_s) < 5.0


def test_columns_are_si_named_time_first_at_the_record_rate(baseline_run: RunResult) -> None:
    cols = list(baseline_run.columns)
    assert cols[0] == "t_s"
    assert cols == list(COLUMNS)
    t = baseline_run.columns["t_s"]
    assert np.allclose(np.diff(t), 1.0 / 50.0)
    lengths = {v.shape for v in baseline_run.columns.values()}
    assert lengths == {(baseline_run.n_samples,)}
    unitless = {"t_s", "phase", "mode", "fault_active", "gps_satellites", "gps_fix_type"}
    suffixes = ("_s", "_m", "_mps", "_rad", "_radps", "_mps2", "_deg", "_norm", "_pa", "_gauss")
    assert all(c in unitless or c.endswith(suffixes) for c in cols), [c for c in cols if not c.endswith(suffixes)]


def test_labels_decode_to_phases_and_modes(baseline_run: RunResult) -> None:
    phases = [PHASE_NAMES[int(x)] for x in np.unique(baseline_run.columns["phase"])]
    assert phases == ["launch", "climb", "level", "glide", "terminal"]
    assert {MODE_NAMES[int(x)] for x in np.unique(baseline_run.columns["mode"])} == {"nominal"}
    assert not baseline_run.columns["fault_active"].any()


def test_record_rate_is_configurable() -> None:
    spec = RunSpec(
        mission=MissionSpec(max_duration_s=20.0), execution=ExecutionSpec(fdm_rate_hz=150, record_rate_hz=10)
    )
    r = run_flight(spec)
    assert np.allclose(np.diff(r.columns["t_s"]), 0.1)
    assert r.end_reason == "timeout" and r.n_samples == 201


def test_fdm_rate_must_hold_whole_steps() -> None:
    with pytest.raises(ValidationError, match="fc_rate_hz must divide fdm_rate_hz"):
        ExecutionSpec(fdm_rate_hz=150, fc_rate_hz=40)
    with pytest.raises(ValidationError, match="fdm_rate_hz"):
        ExecutionSpec(fdm_rate_hz=60)  # below the 120 Hz floor


def test_run_ends_at_impact_near_the_ground(baseline_run: RunResult) -> None:
    assert baseline_run.end_reason == "impact"
    assert baseline_run.events[-1].kind == "end" and baseline_run.events[-1].name == "impact"
    assert baseline_run.columns["alt_agl_m"][-1] < 2.0
    assert baseline_run.columns["alt_agl_m"][: baseline_run.n_samples - 50].min() > IMPACT_AGL_M


def test_should_stop_cancels_a_run() -> None:
    calls = {"n": 0}

    def stop() -> bool:
        calls["n"] += 1
        return calls["n"] > 4

    r = run_flight(RunSpec(), should_stop=stop, stop_poll_s=0.0)  # asked at every tick
    assert r.end_reason == "cancelled" and r.events[-1].name == "cancelled"
    assert r.end_time_s == pytest.approx(4 * 0.02)  # the fifth tick is not flown


def test_should_stop_is_polled_by_wall_time_not_by_ticks() -> None:
    asked: list[float] = []

    def stop() -> bool:
        asked.append(time.monotonic())
        return False

    r = run_flight(RunSpec(mission=MissionSpec(max_duration_s=120.0)), should_stop=stop, stop_poll_s=0.2)
    assert r.end_reason == "timeout"
    gaps = np.diff(asked)
    assert asked and np.all(gaps >= 0.2)  # never more often than asked, whatever the pacing
    assert len(asked) <= 1 + r.wall_time_s / 0.2  # ... and 6000 ticks did not mean 240 polls


def test_a_raising_run_closes_its_link() -> None:
    class Link(BuiltinLink):
        closed = 0

        def step(self, sensor: SensorPacket, gps: GpsPacket, cmd: ActuatorCommand) -> bool:
            if sensor.time_s >= 1.0:
                raise ConnectionResetError("the flight computer went away")
            return super().step(sensor, gps, cmd)

        def close(self) -> None:
            Link.closed += 1

    spec = RunSpec(mission=MissionSpec(max_duration_s=5.0))
    link = Link(computer=builtin_link(spec=spec, fc_rate_hz=50.0).fc)
    with pytest.raises(ConnectionResetError):
        run_flight(spec, link=link)
    assert Link.closed == 1


def test_frames_are_streamed_at_the_asked_rate() -> None:
    frames: list[TelemetryFrame] = []
    run_flight(RunSpec(mission=MissionSpec(max_duration_s=10.0)), on_frame=frames.append, frame_rate_hz=25.0)
    assert 245 <= len(frames) <= 252
    f = TelemetryFrame.model_validate(frames[-1].model_dump(mode="json"))  # the contract object survives JSON
    assert f.phase == "climb" and f.alt_agl_m > 20.0 and f.run_id == "run"
    # the map's live tracks: the GPS fix and the estimate lie near the true position on a fault-free flight
    # (metres, after 10 s of climb: within the receiver's error and the estimator's drift)
    assert f.gps_lat_deg is not None and f.gps_lon_deg is not None and f.nav_north_m is not None
    k_lat, k_lon = metres_per_degree(lat0_deg=f.lat_deg)
    assert abs(f.gps_lat_deg - f.lat_deg) * k_lat < 15.0 and abs(f.gps_lon_deg - f.lon_deg) * k_lon < 15.0
    assert f.nav_east_m is not None and math.hypot(f.nav_north_m - f.north_m, f.nav_east_m - f.east_m) < 15.0
    assert f.north_m > 200.0  # the aircraft moved: the checks above compare moving positions
    # before the first fix (fix_type < 2) the frame carries no GPS position rather than 0°, 0°
    assert all((x.gps_lat_deg is None) == (x.gps_fix_type < 2) for x in frames)


def test_frames_limited_on_the_wall_clock_are_skipped_not_delayed() -> None:
    """`frame_max_wall_hz`: a frame due sooner than that on the wall clock is not built; the rest are the
    sim-rate frames unchanged (a subset, in order), and the flight itself is the same."""
    spec = RunSpec(mission=MissionSpec(max_duration_s=10.0))
    every: list[TelemetryFrame] = []
    full = run_flight(spec, on_frame=every.append, frame_rate_hz=25.0)
    stamps: list[float] = []
    some: list[TelemetryFrame] = []

    def keep(f: TelemetryFrame) -> None:
        stamps.append(time.monotonic())
        some.append(f)

    limited = run_flight(spec, on_frame=keep, frame_rate_hz=25.0, frame_max_wall_hz=20.0)
    assert 1 <= len(some) < len(every)  # hundreds of times real time: 10 simulated seconds are not 250 frames
    assert all(b - a >= 1.0 / 20.0 for a, b in itertools.pairwise(stamps))
    by_t = {f.t_s: f for f in every}
    assert all(f == by_t[f.t_s] for f in some)
    assert all(np.array_equal(full.columns[k], limited.columns[k], equal_nan=True) for k in full.columns)


def test_realtime_pacing_follows_the_wall_clock() -> None:
    spec = RunSpec(mission=MissionSpec(max_duration_s=2.0), execution=ExecutionSpec(pacing="realtime"))
    r = run_flight(spec)
    # paced: the run cannot finish before its simulated time has passed on the wall clock
    assert r.wall_time_s >= 2.0
    assert {"jitter_p50_s", "jitter_p99_s", "jitter_max_s", "overruns"} <= set(r.extra)
