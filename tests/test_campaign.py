"""Campaign specs: loading, validation errors, expansion counts, seeds and reproducible random draws."""

import copy
import itertools
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from sim_worker.campaign.expand import count_runs, expand_campaign, repetition_seed
from sim_worker.campaign.load import SpecError, campaign_from_data, load_campaign, validate_campaign
from sim_worker.campaign.report import CampaignReport, build_matrix
from sim_worker.engine.result import RunResult
from sim_worker.faults.catalog import CATALOG, allowed_channels
from sim_worker.specs.campaign import CampaignSpec
from sim_worker.specs.common import Outcome
from sim_worker.specs.results import Metrics, RunSummary
from sim_worker.specs.variant import AircraftScales, AircraftVariant

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"


def spec_of(**kw: Any) -> CampaignSpec:
    data: dict[str, Any] = {"name": "t", "mission": "short", "seed": 42}
    data.update(kw)
    return campaign_from_data(data)


# --------------------------------------------------------------------------------------- examples


@pytest.mark.parametrize("name", ["reference", "sweep", "random", "smoke"])
def test_examples_load_and_expand(name: str) -> None:
    spec = load_campaign(EXAMPLES / f"{name}.yaml")
    plan = expand_campaign(spec)
    assert len(plan) == count_runs(spec) > 0
    assert len({p.id for p in plan}) == len(plan), "run ids must be unique"
    assert all(p.run.id == p.id for p in plan)


def test_reference_covers_every_catalog_fault_in_level_and_glide() -> None:
    spec = load_campaign(EXAMPLES / "reference.yaml")
    assert {f.id for f in spec.faults} == set(CATALOG)
    assert spec.baselines
    plan = expand_campaign(spec)
    cells = {(p.fault["id"], p.phase) for p in plan if p.fault is not None}
    assert cells == {(fid, ph) for fid in CATALOG for ph in ("level", "glide")}
    # reference injection = catalog defaults
    for p in plan:
        if p.fault is not None:
            entry = CATALOG[p.fault["id"]]
            assert p.fault["params"] == {d.name: d.default for d in entry.params}
            assert p.fault["channels"] == list(entry.default_channels)


def test_bad_example_names_the_field() -> None:
    with pytest.raises(SpecError) as ei:
        load_campaign(EXAMPLES / "bad.yaml")
    text = str(ei.value)
    assert "\n" not in text
    assert text.startswith(str(EXAMPLES / "bad.yaml") + ": faults[2].params.gain_x: ")
    assert "maximum" in text
    assert ei.value.field == "faults[2].params.gain_x"


# --------------------------------------------------------------------------------------- expansion


def test_expansion_count_faults_phases_sweeps_reps_baselines() -> None:
    spec = spec_of(
        repetitions=3,
        phases=["level", "glide"],
        faults=[
            {"id": "gps.spoofing"},
            {"id": "imu.bias", "sweep": {"bias_x": [1.0, 2.0, 3.0, 5.0, 8.0]}},
            {"id": "servo.damage", "phases": ["climb", "level", "glide"], "sweep": {"gain": [0.9, 0.5]}},
            {"id": "servo.jitter", "sweep": {"amplitude_deg": [1.0, 2.0], "burst_s": [0.1, 0.2, 0.3]}},
            {"id": "gps.interruption", "onset_time_s": 60.0},
        ],
    )
    plan = expand_campaign(spec)
    per_rep = 2 * 1 + 2 * 5 + 3 * 2 + 2 * (2 * 3) + 1 * 1
    assert len(plan) == 3 * per_rep + 3 == count_runs(spec)
    baselines = [p for p in plan if p.is_baseline]
    assert [b.id for b in baselines] == ["baseline-r0", "baseline-r1", "baseline-r2"]
    assert plan[:3] == baselines, "baselines first"
    # every combination of a sweep appears once per phase and repetition
    jitter = [p for p in plan if p.fault and p.fault["id"] == "servo.jitter" and p.repetition == 1]
    params = [(p.phase, (p.fault or {})["params"]) for p in jitter]
    combos = {(ph, pr["amplitude_deg"], pr["burst_s"]) for ph, pr in params}
    assert combos == set(itertools.product(["level", "glide"], [1.0, 2.0], [0.1, 0.2, 0.3]))
    absolute = [p for p in plan if p.fault and p.fault["id"] == "gps.interruption"]
    assert len(absolute) == 3 and all(p.phase == "absolute" for p in absolute)
    assert all(p.run.faults[0].onset_time_s == 60.0 and p.run.faults[0].onset_phase is None for p in absolute)


def test_no_baselines() -> None:
    spec = spec_of(baselines=False, repetitions=2, faults=[{"id": "gps.spoofing"}])
    plan = expand_campaign(spec)
    assert len(plan) == 2 * 2
    assert all(p.baseline_id is None and not p.is_baseline for p in plan)


def test_seeds_shared_within_a_repetition() -> None:
    spec = spec_of(repetitions=4, faults=[{"id": "gps.spoofing"}, {"id": "servo.stuck"}])
    plan = expand_campaign(spec)
    by_id = {p.id: p for p in plan}
    seeds = set()
    for p in plan:
        assert p.run.seed == repetition_seed(42, p.repetition)
        if not p.is_baseline:
            base = by_id[p.baseline_id or ""]
            assert base.repetition == p.repetition and base.run.seed == p.run.seed
            # a fault run differs from its baseline only by the fault
            assert p.run.model_copy(update={"id": base.id, "faults": []}) == base.run
        seeds.add(p.run.seed)
    assert len(seeds) == 4, "repetitions fly different seeds"
    assert all(0 <= s < 2**63 for s in seeds)


def test_expansion_reproducible_and_seed_dependent() -> None:
    data = yaml.safe_load((EXAMPLES / "random.yaml").read_text())
    a = expand_campaign(campaign_from_data(copy.deepcopy(data)))
    b = expand_campaign(campaign_from_data(copy.deepcopy(data)))
    assert [p.model_dump() for p in a] == [p.model_dump() for p in b]
    data["seed"] = data["seed"] + 1
    c = expand_campaign(campaign_from_data(data))
    assert [p.run.seed for p in a] != [p.run.seed for p in c]
    assert [p.fault for p in a] != [p.fault for p in c]


def test_run_ids_readable() -> None:
    spec = spec_of(faults=[{"id": "gps.spoofing"}, {"id": "imu.bias", "sweep": {"bias_x": [1.0, 2.0]}}])
    ids = [p.id for p in expand_campaign(spec)]
    assert ids == [
        "baseline-r0",
        "r0-000-gps.spoofing-level",
        "r0-000-gps.spoofing-glide",
        "r0-001-imu.bias-level-s00",
        "r0-001-imu.bias-level-s01",
        "r0-001-imu.bias-glide-s00",
        "r0-001-imu.bias-glide-s01",
    ]


def test_onset_phase_and_offset() -> None:
    spec = spec_of(
        onset_offset_s=7.5,
        faults=[{"id": "gps.spoofing"}, {"id": "servo.stuck", "onset_offset_s": 2.0, "phases": ["glide"]}],
    )
    plan = [p for p in expand_campaign(spec) if not p.is_baseline]
    f0 = [p.run.faults[0] for p in plan if p.fault and p.fault["id"] == "gps.spoofing"]
    assert [(f.onset_phase, f.onset_offset_s, f.onset_time_s) for f in f0] == [
        ("level", 7.5, None),
        ("glide", 7.5, None),
    ]
    f1 = [p.run.faults[0] for p in plan if p.fault and p.fault["id"] == "servo.stuck"]
    assert [(f.onset_phase, f.onset_offset_s) for f in f1] == [("glide", 2.0)]


def test_random_draws_within_bounds_and_varying() -> None:
    spec = spec_of(
        repetitions=12,
        onset_offset_s={"min": 2.0, "max": 40.0},
        faults=[
            {"id": "servo.stuck", "channels": "random"},
            {"random_of": ["imu.bias", "imu.drift", "imu.transient"], "channels": "random"},
            {"id": "gps.spoofing", "onset_time_s": {"min": 30.0, "max": 150.0}},
        ],
    )
    plan = [p for p in expand_campaign(spec) if not p.is_baseline]
    assert len(plan) == 12 * (2 + 2 + 1)
    offsets, times, servo_ch, modes, imu_ch = [], [], [], [], []
    for p in plan:
        f = p.run.faults[0]
        assert p.fault is not None and p.fault["id"] == f.id
        if f.onset_time_s is not None:
            times.append(f.onset_time_s)
        else:
            offsets.append(f.onset_offset_s)
        if f.id == "servo.stuck":
            assert len(f.channels) == 1 and f.channels[0] in allowed_channels("servo.stuck")
            servo_ch.append(f.channels[0])
        elif f.id.startswith("imu."):
            assert f.id in ("imu.bias", "imu.drift", "imu.transient")
            assert len(f.channels) == 1 and f.channels[0] in ("x", "y", "z")
            modes.append(f.id)
            imu_ch.append(f.channels[0])
    assert all(2.0 <= x <= 40.0 for x in offsets) and len(set(offsets)) == len(offsets)
    assert all(30.0 <= x <= 150.0 for x in times) and len(set(times)) == len(times)
    assert len(set(servo_ch)) > 1 and len(set(modes)) > 1 and len(set(imu_ch)) > 1
    assert set(p.fault["channel"] for p in plan if p.fault) >= set(servo_ch)


def test_random_draws_do_not_shift_when_repetitions_grow() -> None:
    base = {
        "onset_offset_s": {"min": 0.0, "max": 30.0},
        "faults": [{"id": "servo.stuck", "channels": "random"}],
    }
    small = {p.id: p for p in expand_campaign(spec_of(repetitions=2, **base))}
    large = {p.id: p for p in expand_campaign(spec_of(repetitions=5, **base))}
    for pid, p in small.items():
        assert large[pid] == p


# --------------------------------------------------------------------------------------- errors


def error_of(data: dict[str, Any]) -> SpecError:
    with pytest.raises(SpecError) as ei:
        campaign_from_data(data)
    assert "\n" not in str(ei.value)
    return ei.value


@pytest.mark.parametrize(
    ("faults", "field", "needle"),
    [
        ([{"id": "gps.foo"}], "faults[0].id", "unknown fault 'gps.foo' (known: gps.spoofing"),
        (
            [{"id": "gps.spoofing"}, {"random_of": ["imu.bias", "imu.nope"]}],
            "faults[1].random_of[1]",
            "unknown",
        ),
        ([{"id": "imu.bias", "params": {"bias_x": 500.0}}], "faults[0].params.bias_x", "above the maximum"),
        ([{"id": "imu.bias", "params": {"wobble": 1.0}}], "faults[0].params.wobble", "unknown parameter"),
        (
            [{"id": "imu.bias", "sweep": {"bias_x": [1.0, 2.0, 900.0]}}],
            "faults[0].sweep.bias_x[2]",
            "maximum",
        ),
        ([{"id": "imu.bias", "channels": ["q"]}], "faults[0].channels[0]", "not a channel of imu.bias"),
        ([{"id": "servo.damage", "params": {"gain": "big"}}], "faults[0].params.gain", "not a number"),
        ([{"id": "imu.bias", "params": {"signal": "tilt"}}], "faults[0].params.signal", "not one of"),
        ([{"id": "imu.bias", "random_of": ["imu.drift"]}], "faults[0]", "exactly one of id or random_of"),
        (
            [{"id": "imu.bias", "onset_offset_s": -3}],
            "faults[0].onset_offset_s",
            "greater than or equal to 0",
        ),
        ([{"id": "imu.bias", "sweep": {"bias_x": []}}], "faults[0]", "at least one value"),
        (
            [{"id": "imu.bias", "params": {"bias_x": 1.0}, "sweep": {"bias_x": [2.0]}}],
            "faults[0].sweep.bias_x",
            "",
        ),
        ([{"id": "imu.bias", "colour": "red"}], "faults[0].colour", "unknown field"),
        ([{"id": "imu.transient", "duration_s": 5.0}], "faults[0].duration_s", "width_s"),
    ],
)
def test_bad_fault_lines_name_the_field(faults: list[dict[str, Any]], field: str, needle: str) -> None:
    err = error_of({"name": "x", "faults": faults})
    assert err.field == field, str(err)
    assert needle in err.message, str(err)


@pytest.mark.parametrize(
    ("data", "field", "needle"),
    [
        ({"name": "x", "mission": "mars"}, "mission", "unknown mission 'mars'"),
        ({"name": "x", "repetitions": 0}, "repetitions", "greater than or equal to 1"),
        ({"name": "x", "phases": ["cruise"]}, "phases[0]", "level"),
        ({"name": "x", "phases": []}, "phases", "at least 1"),
        ({"name": "x", "seed": -1}, "seed", "greater than or equal to 0 (got -1)"),
        ({"faults": []}, "name", "required"),
        ({"name": "x", "onset_offset_s": {"min": 5, "max": 1}}, "onset_offset_s", "max must be >= min"),
        ({"name": "x", "execution": {"fdm_rate_hz": 150, "fc_rate_hz": 40}}, "execution", "fc_rate_hz"),
        ({"name": "x", "variant": {"variant": "v", "scales": {"cmq": 1.1}}}, "variant.scales.cmq", "unknown field"),
        (
            {"name": "x", "variant": {"variant": "v", "scales": {"pitch_damping": 9}}},
            "variant.scales.pitch_damping",
            "less than or equal to 5 (got 9)",
        ),
        ({"name": "x", "variant": {"variant": "v", "base": "cub"}}, "variant.base", "the campaign flies 'coyote'"),
        ({"name": "x", "variant": {"variant": "a b"}}, "variant.variant", "pattern"),
        ({"name": "x", "variant": {"scales": {}}}, "variant.variant", "required"),
    ],
)
def test_bad_campaign_fields(data: dict[str, Any], field: str, needle: str) -> None:
    err = error_of(data)
    assert err.field == field, str(err)
    assert needle in err.message or needle in str(err), str(err)


def test_file_errors(tmp_path: Path) -> None:
    with pytest.raises(SpecError, match="file not found"):
        load_campaign(tmp_path / "missing.yaml")
    bad_yaml = tmp_path / "broken.yaml"
    bad_yaml.write_text("name: x\nfaults:\n  - id: gps.spoofing\n   phases: [level\n")
    with pytest.raises(SpecError) as ei:
        load_campaign(bad_yaml)
    assert str(ei.value).startswith(f"{bad_yaml}: line ") and "invalid YAML" in str(ei.value)
    bad_json = tmp_path / "broken.json"
    bad_json.write_text('{"name": "x",, }')
    with pytest.raises(SpecError, match="invalid JSON"):
        load_campaign(bad_json)
    empty = tmp_path / "empty.yaml"
    empty.write_text("")
    with pytest.raises(SpecError, match="mapping"):
        load_campaign(empty)


def test_json_spec_and_validate_campaign(tmp_path: Path) -> None:
    p = tmp_path / "c.json"
    p.write_text(json.dumps({"name": "j", "faults": [{"id": "servo.loose"}]}))
    spec = load_campaign(p)
    assert spec.faults[0].id == "servo.loose"
    # validate_campaign works on a spec built from a JSON body (pydantic only, no catalog yet)
    raw = CampaignSpec.model_validate({"name": "j", "faults": [{"id": "servo.loose", "params": {"gain": 2.0}}]})
    with pytest.raises(SpecError) as ei:
        validate_campaign(raw)
    assert ei.value.field == "faults[0].params.gain"


# --------------------------------------------------------------------------------------- matrix


def _summary(pid: str, fid: str | None, phase: str | None, outcome: Outcome) -> RunSummary:
    fault = None if fid is None else {"id": fid, "location": "sensor", "channel": "x", "params": {}}
    return RunSummary(id=pid, fault=fault, phase=phase, seed=0, outcome=outcome, metrics=Metrics())


def test_matrix_worst_outcome_and_counts() -> None:
    runs = [
        _summary("b", None, None, Outcome.nominal),
        _summary("1", "imu.bias", "level", Outcome.nominal),
        _summary("2", "imu.bias", "level", Outcome.lost_control),
        _summary("3", "imu.bias", "level", Outcome.degraded),
        _summary("4", "imu.bias", "glide", Outcome.degraded),
        _summary("5", "gps.spoofing", "glide", Outcome.mission_failed),
        _summary("6", "gps.spoofing", "level", Outcome.error),
    ]
    matrix, cells, counts = build_matrix(runs)
    assert matrix == {
        "imu.bias": {"level": "lost_control", "glide": "degraded"},
        "gps.spoofing": {"level": "error", "glide": "mission_failed"},
    }
    assert list(matrix["gps.spoofing"]) == ["level", "glide"], "columns in flight order"
    assert cells["imu.bias"]["level"] == {"nominal": 1, "degraded": 1, "lost_control": 1}
    assert counts["nominal"] == 2 and counts["error"] == 1 and sum(counts.values()) == len(runs)

    spec = spec_of()
    report = CampaignReport(spec=spec, runs=runs)
    assert report.exit_code() == 1  # a run errored
    ok = CampaignReport(spec=spec, runs=[r for r in runs if r.outcome != Outcome.error])
    assert ok.exit_code() == 0
    assert ok.exit_code(Outcome.lost_control) == 3
    assert ok.exit_code(Outcome.mission_failed) == 3
    calm = CampaignReport(spec=spec, runs=runs[:2])
    assert calm.exit_code(Outcome.degraded) == 0
    assert math.isclose(len(ok.runs_at_or_worse(Outcome.degraded)), 4)


# --------------------------------------------------------------------------------------- runner (fake flight)


@pytest.fixture
def fake_core(monkeypatch: pytest.MonkeyPatch) -> list[tuple[str, str | None, int | None]]:
    """A thread pool and a fake run_flight/assess_run: tests the runner's orchestration alone."""
    import threading
    import time
    from concurrent.futures import ThreadPoolExecutor

    import numpy as np

    from sim_worker import pipeline
    from sim_worker.campaign import runner
    from sim_worker.engine.result import RunResult
    from sim_worker.specs.results import EndReason, Event

    calls: list[tuple[str, str | None, int | None]] = []
    lock = threading.Lock()

    def fake_flight(spec: Any) -> RunResult:
        if spec.faults and spec.faults[0].id == "servo.stuck":
            raise RuntimeError("boom in the flight")
        if not spec.faults and spec.aircraft == "broken_baseline":
            raise RuntimeError("baseline boom")
        if spec.faults:
            time.sleep(0.05)  # baselines finish first, or not: both paths must give the same answer
        t = np.arange(0.0, 10.0, 0.02)
        cols = {
            "alt_m": np.full_like(t, 100.0 + len(spec.faults)),
            "t_s": t,
            "mode": np.zeros(t.size, np.int8),
        }
        return RunResult(
            spec=spec, columns=cols, events=[Event(t_s=1.0, kind="phase", name="level")], end_reason=EndReason.impact
        )

    def fake_assess(*, run: Any, baseline: Any, mission: Any) -> tuple[Outcome, Metrics]:
        with lock:
            calls.append(
                (
                    run.spec.id,
                    baseline.spec.id if baseline is not None else None,
                    baseline and baseline.spec.seed,
                )
            )
        if not run.spec.faults:
            return Outcome.nominal, Metrics(flight_time_s=float(run.columns["t_s"][-1]))
        assert baseline is None or baseline.spec.seed == run.spec.seed
        out = Outcome.degraded if run.spec.faults[0].id == "imu.bias" else Outcome.mission_failed
        return out, Metrics(miss_distance_m=12.5)

    monkeypatch.setattr(pipeline, "run_flight", fake_flight)
    monkeypatch.setattr(pipeline, "assess_run", fake_assess)
    monkeypatch.setattr(runner, "_make_pool", lambda n: ThreadPoolExecutor(max_workers=n))
    return calls


def test_runner_orchestration(fake_core: list[Any], tmp_path: Path) -> None:
    import pyarrow.parquet as pq

    from sim_worker.campaign.runner import run_campaign
    from sim_worker.engine.parquet import read_run_parquet

    spec = spec_of(
        repetitions=2,
        faults=[{"id": "imu.bias"}, {"id": "gps.spoofing"}, {"id": "servo.stuck"}],
    )
    report = run_campaign(spec=spec, out_dir=tmp_path, workers=2, progress=False)
    plan = expand_campaign(spec)
    assert [r.id for r in report.runs] == [p.id for p in plan]
    by_id = {r.id: r for r in report.runs}
    assert by_id["baseline-r0"].outcome == Outcome.nominal
    assert by_id["r1-000-imu.bias-glide"].outcome == Outcome.degraded
    assert by_id["r0-001-gps.spoofing-level"].metrics.miss_distance_m == 12.5
    stuck = [r for r in report.runs if r.fault and r.fault["id"] == "servo.stuck"]
    assert len(stuck) == 4 and all(r.outcome == Outcome.error and "boom" in (r.error or "") for r in stuck)
    # every fault run was assessed against the baseline of its repetition
    assessed = {c[0]: c[1] for c in fake_core}
    for r in report.runs:
        if r.fault and r.outcome != Outcome.error:
            assert assessed[r.id] == f"baseline-r{r.repetition}"
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["matrix"] == {
        "imu.bias": {"level": "degraded", "glide": "degraded"},
        "gps.spoofing": {"level": "mission_failed", "glide": "mission_failed"},
        "servo.stuck": {"level": "error", "glide": "error"},
    }
    assert summary["matrix_counts"]["imu.bias"]["level"] == {"degraded": 2}
    assert summary["counts"]["error"] == 4 and summary["n_runs"] == len(plan)
    assert json.loads((tmp_path / "campaign.json").read_text())["name"] == "t"
    assert report.exit_code() == 1
    # parquet: t_s first, spec and events in the metadata
    table = pq.read_table(tmp_path / "runs" / "r0-000-imu.bias-level.parquet")
    assert table.column_names == ["t_s", "alt_m", "mode"]
    back = read_run_parquet(tmp_path / "runs" / "r0-000-imu.bias-level.parquet")
    assert back.spec == plan[2].run and back.events[0].name == "level" and back.end_reason == "impact"
    assert back.columns["mode"].dtype == np.int8
    assert not (tmp_path / "runs" / "r0-002-servo.stuck-level.parquet").exists()


def test_runner_without_baselines_and_failed_baseline(fake_core: list[Any], tmp_path: Path) -> None:
    from sim_worker.campaign.runner import run_campaign

    spec = spec_of(baselines=False, faults=[{"id": "imu.bias"}])
    report = run_campaign(spec=spec, out_dir=tmp_path / "a", workers=1, progress=False)
    assert [r.outcome for r in report.runs] == [Outcome.degraded, Outcome.degraded]
    assert report.exit_code() == 0 and report.exit_code(Outcome.degraded) == 3
    assert report.exit_code(Outcome.mission_failed) == 0

    # the baseline fails: the campaign goes on, its fault runs are assessed without a baseline
    spec = spec_of(aircraft="broken_baseline", faults=[{"id": "imu.bias"}])
    report = run_campaign(spec=spec, out_dir=tmp_path / "b", workers=2, progress=False)
    assert [r.outcome for r in report.runs] == [Outcome.error, Outcome.degraded, Outcome.degraded]
    assert "baseline boom" in (report.runs[0].error or "")
    assert {c[0]: c[1] for c in fake_core if c[0] != "baseline-r0"} == {
        "r0-000-imu.bias-level": None,
        "r0-000-imu.bias-glide": None,
    }


def test_sample_flies_a_seeded_subset_of_each_repetition() -> None:
    raw = {
        "name": "sampled",
        "mission": "short",
        "repetitions": 3,
        "sample": 4,
        "phases": ["climb", "level", "glide"],
        "faults": [{"id": "servo.stuck"}, {"id": "imu.bias", "sweep": {"bias_x": [1.0, 2.0, 3.0]}}],
    }
    spec = CampaignSpec.model_validate(raw)
    plan = expand_campaign(spec)
    assert len(plan) == count_runs(spec) == 3 * (4 + 1)
    full = {p.id: p for p in expand_campaign(CampaignSpec.model_validate({**raw, "sample": None}))}
    fault_ids = [p.id for p in plan if not p.is_baseline]
    assert len(set(fault_ids)) == len(fault_ids) == 12
    # a sampled run is the very run the full design plans (same draws), and repetitions sample differently
    assert all(full[p.id] == p for p in plan)
    picks = [sorted(i.split("-", 1)[1] for i in fault_ids if i.startswith(f"r{r}-")) for r in range(3)]
    assert len({tuple(p) for p in picks}) > 1
    assert expand_campaign(spec) == plan


# ---------------------------------------------------------------------------------- aircraft variant


def test_a_campaign_without_a_variant_plans_exactly_the_documented_model(baseline_run: RunResult) -> None:
    """Without `variant` the planned runs have no scales: a baseline planned at seed 0 is the very spec the
    shared fixture flew (RunSpec(seed=0), the reference mission), so the default model's runs stay bit for bit."""
    plan = expand_campaign(campaign_from_data({"name": "t", "faults": [{"id": "gps.spoofing"}]}))
    assert all(p.run.aircraft_scales is None for p in plan)
    same = plan[0].run.model_copy(update={"id": baseline_run.spec.id, "seed": baseline_run.spec.seed})
    assert same == baseline_run.spec
    assert same.model_dump_json() == baseline_run.spec.model_dump_json()


def test_a_variant_flies_every_run_of_the_campaign_and_changes_nothing_else() -> None:
    variant: dict[str, Any] = {
        "variant": "perturbed-fit",
        "base": "coyote",
        "scales": {"pitch_damping": 1.3, "elevator_power": 0.8},
        "fitted_from": "sha256:ab",
        "intervals": {"pitch_damping": {"value": 1.3, "sigma": 0.01, "low": 1.28, "high": 1.32}},
    }
    plain = expand_campaign(spec_of(faults=[{"id": "gps.spoofing"}]))
    fitted = expand_campaign(spec_of(faults=[{"id": "gps.spoofing"}], variant=variant))
    assert len(plain) == len(fitted) == 3
    for a, b in zip(plain, fitted, strict=True):
        assert b.run.aircraft_scales is not None
        assert b.run.aircraft_scales.model_dump() == {**AircraftScales().model_dump(), **variant["scales"]}
        assert b.run.model_copy(update={"aircraft_scales": None}) == a.run
    # a variant file as `uavsim validate fit --out` writes it loads into the spec as it is
    assert spec_of(variant=variant).variant == AircraftVariant.model_validate(variant)
