"""A campaign's output folder: `campaign.json`, `runs/<id>.parquet` (+ `.tlog` on a bench), `summary.json`,
`critical.json` (critical-amplitude searches)."""

import json
import os
from pathlib import Path
from typing import Any

from sim_worker.campaign.expand import PlannedRun
from sim_worker.specs.campaign import CampaignSpec

RUNS_DIR = "runs"
CRITICAL_FILE = "critical.json"  # the critical-amplitude searches (sim_worker.campaign.critical_runs)


def run_file(out: Path, run_id: str, suffix: str = ".parquet") -> Path:
    """Where a run's file goes."""
    return out / RUNS_DIR / f"{run_id}{suffix}"


def relative(out: Path, path: Path) -> str:
    """A run file's name as summary.json gives it (relative to the campaign folder)."""
    return path.relative_to(out).as_posix()


def prepare(out: Path, spec: CampaignSpec, plan: list[PlannedRun]) -> None:
    """Create the folder and write `campaign.json`; forget what an earlier campaign left for these runs.

    A re-run into the same folder must not assess against (or report) files of an earlier campaign.
    """
    (out / RUNS_DIR).mkdir(parents=True, exist_ok=True)
    (out / "summary.json").unlink(missing_ok=True)
    (out / CRITICAL_FILE).unlink(missing_ok=True)
    forget(out, plan)
    (out / "campaign.json").write_text(json.dumps(spec.model_dump(mode="json"), indent=2) + "\n")


def forget(out: Path, plan: list[PlannedRun]) -> None:
    """Remove files an earlier campaign left for these runs (a stale baseline must never judge a new run)."""
    for p in plan:
        run_file(out, p.id).unlink(missing_ok=True)


def write_critical(out: Path, doc: dict[str, Any]) -> None:
    """Write `critical.json` atomically."""
    tmp = out / (CRITICAL_FILE + ".tmp")
    tmp.write_text(json.dumps(doc, indent=2) + "\n")
    os.replace(tmp, out / CRITICAL_FILE)


def write_summary(out: Path, doc: dict[str, Any]) -> None:
    """Write `summary.json` atomically."""
    tmp = out / "summary.json.tmp"
    tmp.write_text(json.dumps(doc, indent=2, default=str) + "\n")
    os.replace(tmp, out / "summary.json")
