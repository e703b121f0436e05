"""The judgement on real flights: truth never reaches it, files are checked, layers agree (docs/diagnosis.md)."""

import io
import math
import zipfile
from pathlib import Path

import numpy as np
import pytest
from support.flights import fly

from sim_worker.diagnosis.calibration import calibrate
from sim_worker.diagnosis.judge import diagnose
from sim_worker.diagnosis.model import Diagnoser, DiagnoserFileError
from sim_worker.diagnosis.observables import from_run
from sim_worker.engine.columns import TRUE_COLUMNS
from sim_worker.engine.result import RunResult


@pytest.fixture(scope="module")
def rules_only(baseline_run: RunResult) -> Diagnoser:
    """Thresholds from the reference baseline, no classifier."""
    return Diagnoser(calibration=calibrate([from_run(baseline_run)]), classifier=None, name="test-rules")


def test_a_baseline_raises_no_alarm_on_its_own_calibration(baseline_run: RunResult, rules_only: Diagnoser) -> None:
    dx = diagnose(from_run(baseline_run), rules_only)
    assert not dx.detected and dx.component == "none" and dx.mode is None


def test_truth_cannot_reach_the_judgement(spoofed_run: RunResult, rules_only: Diagnoser) -> None:
    honest = diagnose(from_run(spoofed_run), rules_only)
    assert honest.detected and honest.component == "gps" and honest.mode == "gps.spoofing"
    # scramble everything the simulator knows and the sensors do not: the judgement cannot change
    rng = np.random.default_rng(0)
    cols = dict(spoofed_run.columns)
    for name in (*TRUE_COLUMNS, "fault_active"):
        cols[name] = rng.normal(size=cols[name].size) * 1e3
    scrambled = RunResult(
        spec=spoofed_run.spec,
        columns=cols,
        events=[e for e in spoofed_run.events if e.kind != "fault_onset"],
        end_reason="timeout",
        end_time_s=0.0,
    )
    assert diagnose(from_run(scrambled), rules_only) == honest


def test_spoofing_is_located_timed_and_explained(spoofed_run: RunResult, rules_only: Diagnoser) -> None:
    dx = diagnose(from_run(spoofed_run), rules_only)
    onset = next(e.t_s for e in spoofed_run.events if e.kind == "fault_onset")
    assert dx.detection_time_s is not None and 0.0 <= dx.detection_time_s - onset <= 0.5  # the next fix or two
    assert dx.channel == "lat,lon"
    jump = next(e for e in dx.evidence if e.feature == "gps_jump_n")
    assert jump.value == pytest.approx(0.05 * math.pi / 180 * 6_371_000, rel=0.02)  # 0.05 deg of latitude
    assert "gps.spoofing" in dx.summary and dx.prediction is not None


def test_a_stuck_servo_is_found_on_its_channel(rules_only: Diagnoser) -> None:
    run = fly("servo.stuck", channels=["left_ruddervator"])
    dx = diagnose(from_run(run), rules_only)
    assert (dx.component, dx.mode, dx.channel) == ("servo", "servo.stuck", "left_ruddervator")
    # without measured positions the servo residual does not exist: the judgement says what it can
    blind = diagnose(from_run(run, servo_positions_measured=False), rules_only)
    assert blind.component != "servo" or blind.channel != "left_ruddervator" or not blind.detected


def _roundtrip_bytes(dg: Diagnoser) -> bytes:
    return dg.to_bytes()


def test_a_diagnoser_file_round_trips_byte_for_byte(rules_only: Diagnoser, tmp_path: Path) -> None:
    data = _roundtrip_bytes(rules_only)
    assert data == _roundtrip_bytes(rules_only)  # fixed timestamps: the same content, the same bytes
    path = tmp_path / "d.skops"
    rules_only.save(path)
    again = Diagnoser.load(path)
    assert again.calibration.thresholds == rules_only.calibration.thresholds and again.classifier is None


def test_files_that_are_not_diagnosers_are_refused(rules_only: Diagnoser, tmp_path: Path) -> None:
    import skops.io as sio

    bad = tmp_path / "bad.skops"
    bad.write_bytes(b"\x80\x04 a pickle is never loaded")
    with pytest.raises(DiagnoserFileError, match="not a skops diagnoser file"):
        Diagnoser.load(bad)
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        z.writestr("hello.txt", "a zip, not a skops archive")
    bad.write_bytes(buf.getvalue())
    with pytest.raises(DiagnoserFileError, match="not a skops diagnoser file"):
        Diagnoser.load(bad)
    from sklearn.pipeline import Pipeline
    from sklearn.preprocessing import FunctionTransformer

    bad.write_bytes(sio.dumps({"format": "uavsim-diagnoser/1", "x": Pipeline([("f", FunctionTransformer(print))])}))
    with pytest.raises(DiagnoserFileError, match="refused"):
        Diagnoser.load(bad)
    bad.write_bytes(sio.dumps({"format": "something-else/9"}))
    with pytest.raises(DiagnoserFileError, match="format"):
        Diagnoser.load(bad)
    with pytest.raises(DiagnoserFileError, match="No such file"):
        Diagnoser.load(tmp_path / "missing.skops")


def test_the_online_detector_finds_what_the_offline_analysis_finds(
    spoofed_run: RunResult, rules_only: Diagnoser
) -> None:
    from sim_worker.diagnosis.online import OnlineMonitor

    offline = diagnose(from_run(spoofed_run), rules_only)
    monitor = OnlineMonitor(spec=spoofed_run.spec, diagnoser=rules_only)
    n = spoofed_run.n_samples
    events = []
    for start in range(0, n, 137):  # uneven chunks, as the engine pushes them
        chunk = {k: v[start : start + 137] for k, v in spoofed_run.columns.items()}
        ev = monitor.push(chunk)
        if ev is not None:
            events.append((start, ev))
    assert len(events) == 1  # reported once
    start, ev = events[0]
    assert ev.kind == "diagnosis" and ev.t_s == offline.detection_time_s
    # ... as soon as the rows holding it (and its trigger window) arrived
    assert spoofed_run.columns["t_s"][start] <= ev.t_s + 0.5 + 137 * 0.02
    # the same first evidence: the statistics that decided are the offline judgement's
    assert list(ev.data["triggers"])[:2] == [e.feature for e in offline.evidence[:2]]


def test_the_direct_forest_probabilities_equal_scikit_learns() -> None:
    from sim_worker.diagnosis.shipped import default_diagnoser

    dg = default_diagnoser()
    x = np.random.default_rng(3).normal(size=(20, dg.classifier.n_features_in_))
    for row in x:
        mine = np.array(list(dg.predict_proba(row).values()))
        assert np.allclose(mine, dg.classifier.predict_proba(row.reshape(1, -1))[0], rtol=0.0, atol=1e-12)


def test_the_engine_feeds_the_online_detector_while_it_flies(rules_only: Diagnoser) -> None:
    from sim_worker.diagnosis.online import OnlineMonitor
    from sim_worker.engine.run import run_flight

    plain = fly("gps.spoofing")
    spec = plain.spec
    seen: list = []
    watched = run_flight(spec, monitor=OnlineMonitor(spec=spec, diagnoser=rules_only), on_event=seen.append)
    # the flight itself is unchanged, bit for bit; the detection is one more event, reported once
    assert all(np.array_equal(watched.columns[k], plain.columns[k], equal_nan=True) for k in plain.columns)
    assert [e.kind for e in watched.events if e.kind == "diagnosis"] == ["diagnosis"]
    detections = [e for e in seen if e.kind == "diagnosis"]
    assert len(detections) == 1
    assert detections[0].t_s == diagnose(from_run(plain), rules_only).detection_time_s
    # `on_event` got every event of the run once (the live view), the flight's own in time order, `end` last
    key = [(e.t_s, e.kind, e.name) for e in seen]
    assert sorted(key) == sorted((e.t_s, e.kind, e.name) for e in watched.events)
    flight = [e.t_s for e in seen if e.kind != "diagnosis"]
    assert flight == sorted(flight) and seen[-1].kind == "end"
    assert any(e.kind == "fault_onset" for e in seen) and any(e.kind == "phase" for e in seen)


@pytest.mark.parametrize(
    ("fault", "kw"),
    [
        ("servo.stuck", {"channels": ["right_ruddervator"]}),
        ("baro.bias", {}),
        ("mag.bias", {"channels": ["x"], "params": {"bias_x": 0.1}}),
        ("gps.interruption", {}),
        ("imu.disconnection", {}),
    ],
)
def test_rules_and_classifier_agree_on_clear_cases(fault: str, kw: dict) -> None:
    from sim_worker.diagnosis.shipped import default_diagnoser

    dx = diagnose(from_run(fly(fault, seed=5, **kw)), default_diagnoser())
    assert dx.layers.rules == dx.layers.classifier == dx.mode == fault, dx.layers
    assert dx.layers.agree is True and dx.probabilities[fault] == max(dx.probabilities.values())
