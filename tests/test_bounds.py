"""Every number of a spec is finite and in a physical range; a campaign's run count is bounded before expansion.

The fields come from the spec models themselves (`spec_bounds.py`), so a new numeric field is covered.
"""

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
from spec_bounds import BAD_NUMBERS, BASE, all_paths, field_name, spec_with

from sim_worker.campaign.load import MAX_RUNS_PER_CAMPAIGN, SpecError, campaign_from_data, count_runs
from sim_worker.specs.campaign import CampaignSpec
from sim_worker.specs.common import MAX_RUN_TICKS
from sim_worker.specs.run import RunSpec

PATHS = all_paths()


def test_the_base_spec_is_valid_and_every_field_path_lands_in_it() -> None:
    assert len(PATHS) > 30
    assert {"mission.max_duration_s", "faults[0].onset_time_s.max", "onset_offset_s.min"} <= {
        field_name(p) for p in PATHS
    }
    campaign_from_data(BASE)


@pytest.mark.parametrize("bad", list(BAD_NUMBERS))
@pytest.mark.parametrize("path", PATHS, ids=field_name)
def test_non_finite_and_huge_numbers_are_refused_naming_the_field(path: tuple[Any, ...], bad: str) -> None:
    # through JSON, as the API receives it (Python's json reads NaN/Infinity literals)
    data = json.loads(json.dumps(spec_with(path, BAD_NUMBERS[bad])))
    with pytest.raises(SpecError) as ei:
        campaign_from_data(data)
    assert ei.value.field == field_name(path), ei.value.line()


def test_run_spec_refuses_non_finite_numbers_and_oversized_buffers() -> None:
    with pytest.raises(ValueError, match="finite"):
        RunSpec.model_validate({"mission": {"max_duration_s": float("nan")}})
    with pytest.raises(ValueError, match="ticks"):
        RunSpec.model_validate(
            {"mission": {"max_duration_s": 3600}, "execution": {"fdm_rate_hz": 500, "fc_rate_hz": 500}}
        )
    ok = RunSpec.model_validate({"mission": {"max_duration_s": 3600}})  # 50 Hz: 180,000 ticks
    assert ok.mission.max_duration_s * ok.execution.fc_rate_hz <= MAX_RUN_TICKS


def _giant_sweep(values_per_param: int = 10, params: int = 9) -> dict[str, Any]:
    # 10^9 combinations of the nine swept parameters (the names are checked later, against the catalog)
    sweep = {f"p{i}": [float(v) for v in range(values_per_param)] for i in range(params)}
    return {"name": "giant", "phases": ["level"], "faults": [{"id": "imu.bias", "sweep": sweep}]}


def test_a_billion_run_sweep_is_counted_not_built_and_refused_naming_the_sweep() -> None:
    spec = CampaignSpec.model_validate(_giant_sweep())
    assert count_runs(spec) == 10**9 + 1  # counted from the list lengths
    with pytest.raises(SpecError) as ei:
        campaign_from_data(_giant_sweep())
    assert ei.value.field == "faults[0].sweep"
    assert "1,000,000,001 runs, more than the maximum of 10,000" in ei.value.message


def test_repetitions_named_when_they_make_the_count() -> None:
    data = {"name": "reps", "repetitions": 1000, "phases": ["level", "glide"], "faults": [{"id": "imu.bias"}] * 5}
    with pytest.raises(SpecError) as ei:
        campaign_from_data(data)
    assert ei.value.field == "repetitions" and "11,000 runs" in ei.value.message
    assert count_runs(campaign_from_data(data, max_runs=20_000)) == 11_000


def test_the_limit_is_a_parameter() -> None:
    data = {"name": "n", "phases": ["level"], "faults": [{"id": "imu.bias", "sweep": {"bias_x": [1.0, 2.0, 3.0]}}]}
    assert count_runs(campaign_from_data(data, max_runs=4)) == 4
    with pytest.raises(SpecError, match="4 runs, more than the maximum of 3"):
        campaign_from_data(data, max_runs=3)
    assert MAX_RUNS_PER_CAMPAIGN == 10_000


def test_cli_refuses_the_giant_sweep_in_one_line(tmp_path: Path) -> None:
    spec = tmp_path / "giant.json"
    spec.write_text(json.dumps(_giant_sweep()))
    r = subprocess.run(
        [sys.executable, "-m", "sim_worker.cli", "campaign", "validate", str(spec)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {spec}: faults[0].sweep: the campaign expands into")
    small = tmp_path / "small.json"
    small.write_text(json.dumps({"name": "s", "phases": ["level", "glide"], "faults": [{"id": "imu.bias"}]}))
    r = subprocess.run(
        [sys.executable, "-m", "sim_worker.cli", "campaign", "validate", str(small), "--max-runs", "2"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 2, r.stderr
    assert ": faults: the campaign expands into 3 runs, more than the maximum of 2" in r.stderr
