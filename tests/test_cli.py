"""The `uavsim` command line, run as a subprocess the way an operator or a CI job runs it."""

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
import yaml

from sim_worker.faults.catalog import CATALOG
from sim_worker.specs.common import OUTCOME_SEVERITY, Outcome

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
VENV_UAVSIM = ROOT / ".venv" / "bin" / "uavsim"


def uavsim_cmd() -> list[str]:
    """The installed entry point if there is one, else the same app through `python -m`."""
    found = VENV_UAVSIM if VENV_UAVSIM.exists() else shutil.which("uavsim")
    return [str(found)] if found else [sys.executable, "-m", "sim_worker.cli"]


def uavsim(*args: str, timeout: float = 600.0) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(ROOT), "COLUMNS": "120", "NO_COLOR": "1"}
    return subprocess.run(
        [*uavsim_cmd(), *args], cwd=ROOT, env=env, capture_output=True, text=True, timeout=timeout
    )


def one_error_line(proc: subprocess.CompletedProcess[str]) -> str:
    assert "Traceback" not in proc.stderr, proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("error: "), lines[0]
    return lines[0]


# --------------------------------------------------------------------------------------- catalog


def test_faults_json_lists_every_catalog_id() -> None:
    proc = uavsim("faults", "--json")
    assert proc.returncode == 0, proc.stderr
    entries = json.loads(proc.stdout)
    assert [e["id"] for e in entries] == list(CATALOG)
    for e in entries:
        assert {"id", "location", "channels", "params"} <= set(e)
        for p in e["params"]:
            assert {"name", "unit", "default", "min", "max"} <= set(p)


def test_faults_table() -> None:
    proc = uavsim("faults")
    assert proc.returncode == 0, proc.stderr
    for fid in CATALOG:
        assert fid in proc.stdout


# --------------------------------------------------------------------------------------- bad input


def test_bad_spec_one_line_exit_2() -> None:
    for sub in (["campaign", "expand"], ["campaign", "validate"], ["campaign", "run"]):
        extra = ["--out", "unused-out"] if sub[-1] == "run" else []
        proc = uavsim(*sub, "examples/bad.yaml", *extra)
        assert proc.returncode == 2, (sub, proc.stdout, proc.stderr)
        line = one_error_line(proc)
        assert re.fullmatch(
            r"error: examples/bad\.yaml: faults\[2\]\.params\.gain_x: 5(\.0)? is above the maximum 3(\.0)?",
            line,
        ), line
    assert not (ROOT / "unused-out").exists()


def test_missing_file_and_bad_yaml(tmp_path: Path) -> None:
    proc = uavsim("campaign", "expand", str(tmp_path / "nope.yaml"))
    assert proc.returncode == 2
    assert "file not found" in one_error_line(proc)
    broken = tmp_path / "broken.yaml"
    broken.write_text("name: [unclosed\n")
    proc = uavsim("campaign", "run", str(broken), "--out", str(tmp_path / "o"))
    assert proc.returncode == 2
    assert "invalid YAML" in one_error_line(proc)
    unknown = tmp_path / "unknown.yaml"
    unknown.write_text("name: u\nfaults:\n  - id: gps.foo\n")
    proc = uavsim("campaign", "expand", str(unknown))
    assert proc.returncode == 2
    assert "faults[0].id: unknown fault 'gps.foo' (known: " in one_error_line(proc)


@pytest.mark.parametrize(
    "args",
    [
        ["campaign", "run", "examples/smoke.yaml"],  # --out missing
        ["campaign", "run", "examples/smoke.yaml", "--out", "x", "--fail-on", "bogus"],
        ["campaign", "run", "examples/smoke.yaml", "--out", "x", "--workers", "0"],
        ["no-such-command"],
    ],
)
def test_usage_errors_one_line_exit_2(args: list[str]) -> None:
    proc = uavsim(*args)
    assert proc.returncode == 2, proc.stderr
    one_error_line(proc)


# --------------------------------------------------------------------------------------- expand


def test_campaign_expand_json() -> None:
    proc = uavsim("campaign", "expand", "examples/sweep.yaml", "--json")
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    assert data["count"] == len(data["runs"]) == 1 + 2 * 5 + 2 * 5 + 6
    assert data["runs"][0]["id"] == "baseline-r0" and data["runs"][0]["fault"] is None
    again = json.loads(uavsim("campaign", "expand", "examples/sweep.yaml", "--json").stdout)
    assert again == data, "expansion is reproducible"


def test_campaign_expand_table() -> None:
    proc = uavsim("campaign", "expand", "examples/smoke.yaml")
    assert proc.returncode == 0, proc.stderr
    assert "4 runs (1 baselines, 3 fault runs)" in proc.stdout


# --------------------------------------------------------------------------------------- run


@pytest.fixture(scope="module")
def smoke(tmp_path_factory: pytest.TempPathFactory) -> tuple[subprocess.CompletedProcess[str], Path]:
    out = tmp_path_factory.mktemp("smoke")
    proc = uavsim("campaign", "run", "examples/smoke.yaml", "--out", str(out), "--workers", "2", "--quiet")
    return proc, out


def test_campaign_run_writes_summary_and_parquet(
    smoke: tuple[subprocess.CompletedProcess[str], Path],
) -> None:
    import pyarrow.parquet as pq

    proc, out = smoke
    assert "Traceback" not in proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert (out / "campaign.json").exists()
    runs = summary["runs"]
    assert len(runs) == 4
    errored = [r for r in runs if r["outcome"] == "error"]
    assert not errored, errored[0]["error"] if errored else ""
    assert proc.returncode in (0, 3) and proc.returncode == 0, proc.stderr
    for r in runs:
        assert r["outcome"] in {o.value for o in Outcome}
        assert {"id", "fault", "phase", "seed", "outcome", "metrics"} <= set(r)
        table = pq.read_table(out / r["timeseries"])
        assert table.column_names[0] == "t_s"
        assert table.num_rows > 10
        t = table.column("t_s").to_numpy()
        assert (t[1:] > t[:-1]).all()
    base = [r for r in runs if r["fault"] is None]
    assert len(base) == 1
    fault_runs = [r for r in runs if r["fault"] is not None]
    assert all(r["baseline_id"] == base[0]["id"] and r["seed"] == base[0]["seed"] for r in fault_runs)
    assert set(summary["matrix"]) == {"gps.spoofing", "imu.bias", "servo.damage"}
    for fid, row in summary["matrix"].items():
        assert set(row) == {"level"}
        assert summary["matrix_counts"][fid]["level"] == {row["level"]: 1}
    assert sum(summary["counts"].values()) == 4


def _expected_fail_on(runs: list[dict[str, Any]], cls: str) -> int:
    if any(r["outcome"] == "error" for r in runs):
        return 1
    level = OUTCOME_SEVERITY[Outcome(cls)]
    return 3 if any(OUTCOME_SEVERITY[Outcome(r["outcome"])] >= level for r in runs) else 0


@pytest.mark.parametrize("cls", ["degraded", "lost_control", "error"])
def test_fail_on_exit_codes(
    smoke: tuple[subprocess.CompletedProcess[str], Path], cls: str, tmp_path: Path
) -> None:
    proc = uavsim(
        "campaign", "run", "examples/smoke.yaml", "--out", str(tmp_path), "--quiet", "--fail-on", cls
    )
    assert "Traceback" not in proc.stderr
    runs = json.loads((tmp_path / "summary.json").read_text())["runs"]
    assert proc.returncode == _expected_fail_on(runs, cls), proc.stderr
    if proc.returncode == 3:
        assert f"fail-on {cls}:" in proc.stderr


def test_campaign_rerun_is_reproducible(
    smoke: tuple[subprocess.CompletedProcess[str], Path], tmp_path: Path
) -> None:
    _, out = smoke
    proc = uavsim(
        "campaign", "run", "examples/smoke.yaml", "--out", str(tmp_path), "--quiet", "--workers", "1"
    )
    assert "Traceback" not in proc.stderr
    first = json.loads((out / "summary.json").read_text())
    again = json.loads((tmp_path / "summary.json").read_text())
    strip = ("wall_time_s",)
    for a, b in zip(first["runs"], again["runs"], strict=True):
        assert {k: v for k, v in a.items() if k not in strip} == {
            k: v for k, v in b.items() if k not in strip
        }
    assert first["matrix"] == again["matrix"]


def test_run_error_is_reported_not_fatal(tmp_path: Path) -> None:
    data = yaml.safe_load((EXAMPLES / "smoke.yaml").read_text())
    data["aircraft"] = "no_such_aircraft"
    data["faults"] = data["faults"][:1]
    spec = tmp_path / "broken_aircraft.yaml"
    spec.write_text(yaml.safe_dump(data))
    proc = uavsim("campaign", "run", str(spec), "--out", str(tmp_path / "o"), "--quiet")
    assert proc.returncode == 1
    assert "Traceback" not in proc.stderr
    runs = json.loads((tmp_path / "o" / "summary.json").read_text())["runs"]
    assert len(runs) == 2
    assert all(r["outcome"] == "error" and r["error"] for r in runs)


# --------------------------------------------------------------------------------------- validate


def test_validate_trim_json() -> None:
    proc = uavsim("validate", "trim", "--json")
    assert "Traceback" not in proc.stderr
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)
    assert report["points"] and all(p["trim"]["converged"] for p in report["points"])


def test_validate_step_response_reports_model_beside_reference() -> None:
    proc = uavsim("validate", "step-response", "--json")
    assert "Traceback" not in proc.stderr
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    assert data["reference"] == {"overshoot_pct": 23.15, "settling_time_s": 55.382, "steady_state_error": 0.0}
    assert {"overshoot_pct", "settling_time_s", "steady_state_error"} <= set(data["model"])
    # the flown response settles onto the commanded altitude (within a metre: sensor noise)
    assert data["model"]["settling_time_s"] is not None
    assert abs(data["model"]["steady_state_error"]) < 1.0
