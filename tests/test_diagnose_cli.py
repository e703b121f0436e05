"""`uavsim diagnose run|train|evaluate|features` as an operator or a CI job runs them (docs/diagnosis.md §6)."""

import json
from pathlib import Path

import pytest
from test_cli import one_error_line, uavsim

# Two repetitions of three faults on the short mission, level flight: a campaign folder in about 20 s.
SPEC = """
name: diagnose-cli
mission: short
seed: 77
repetitions: 2
phases: [level]
onset_offset_s: 8.0
faults:
  - {id: servo.stuck, channels: [left_ruddervator]}
  - {id: gps.spoofing}
  - {id: baro.bias}
"""


@pytest.fixture(scope="module")
def campaign(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("diagnose")
    spec = root / "spec.yaml"
    spec.write_text(SPEC)
    out = root / "out"
    proc = uavsim("campaign", "run", str(spec), "--out", str(out), "--quiet")
    assert proc.returncode == 0, proc.stderr
    return out


def test_run_prints_the_judgement_as_json(campaign: Path) -> None:
    summary = json.loads((campaign / "summary.json").read_text())
    stuck = next(r for r in summary["runs"] if r["fault"] and r["fault"]["id"] == "servo.stuck")
    proc = uavsim("diagnose", "run", str(campaign / stuck["timeseries"]), "--json")
    assert proc.returncode == 0, proc.stderr
    dx = json.loads(proc.stdout)
    for key in (
        "detected",
        "component",
        "mode",
        "channel",
        "detection_time_s",
        "probabilities",
        "evidence",
        "prediction",
    ):
        assert key in dx
    assert (dx["component"], dx["mode"], dx["channel"]) == ("servo", "servo.stuck", "left_ruddervator")
    # the campaign's own summary carries the same judgement, made by the run pipeline
    assert stuck["diagnosis"]["mode"] == dx["mode"] and stuck["diagnosis"]["detection_time_s"] == dx["detection_time_s"]
    assert stuck["signature"]  # it differs from its baseline
    # ... and the damage effect beside it, against the airframe's limits and its baseline's figures
    dmg = stuck["damage"]
    assert {lim["name"] for lim in dmg["limits"]} >= {"airspeed", "load factor, positive"}
    assert dmg["baseline_platform"] is not None and dmg["mission"]["assessed_at"] in ("detection", "onset")


def test_train_writes_a_diagnoser_that_evaluate_reads(campaign: Path, tmp_path: Path) -> None:
    model = tmp_path / "tiny.skops"
    proc = uavsim("diagnose", "train", str(campaign), "--out", str(model), "--name", "tiny")
    assert proc.returncode == 0, proc.stderr
    assert "calibrated on 2 baselines" in proc.stdout and model.stat().st_size > 0
    proc = uavsim("diagnose", "evaluate", str(campaign), "--model", str(model), "--json")
    assert proc.returncode == 0, proc.stderr
    figures = json.loads(proc.stdout)
    for key in (
        "runs",
        "with_signature",
        "component_accuracy",
        "mode_accuracy",
        "channel_accuracy",
        "detection_delay_s",
        "false_alarms",
        "fault_free_hours",
        "confusion_mode",
    ):
        assert key in figures
    assert figures["runs"] == 8 and figures["diagnoser"] == "tiny"
    assert set(figures["detection_delay_s"]) >= {"p50", "p90"}
    assert figures["false_alarms"] == 0  # its own calibration flights


def test_bad_inputs_are_one_error_line(campaign: Path, tmp_path: Path) -> None:
    bad = tmp_path / "bad.skops"
    bad.write_bytes(b"not a model")
    run = next((campaign / "runs").glob("*.parquet"))
    proc = uavsim("diagnose", "run", str(run), "--model", str(bad))
    assert proc.returncode == 2 and "--model" in one_error_line(proc) and "not a skops" in proc.stderr
    proc = uavsim("diagnose", "run", str(tmp_path / "missing.parquet"))
    assert proc.returncode == 2 and "no such file" in one_error_line(proc)
    proc = uavsim("diagnose", "evaluate", str(tmp_path))
    assert proc.returncode == 2 and "not a campaign output folder" in one_error_line(proc)


def test_features_lists_every_feature() -> None:
    from sim_worker.diagnosis.features import FEATURE_NAMES

    proc = uavsim("diagnose", "features", "--json")
    assert proc.returncode == 0 and list(json.loads(proc.stdout)) == list(FEATURE_NAMES)
