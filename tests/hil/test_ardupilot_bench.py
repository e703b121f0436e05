"""docs/hil.md §2 as a test: the smoke campaign on the example ArduPilot bench, with the ArduPlane stand-in as
`arduplane` on PATH (test scaffolding; the bench starts it per run exactly as it starts ArduPlane SITL)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from ardupilot_helpers import EXAMPLES, ROOT, STANDIN

pytestmark = pytest.mark.timeout(600)


def test_docs_steps_reach_every_fault_onset_of_the_smoke_campaign(tmp_path: Path) -> None:
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    wrapper = bin_dir / "arduplane"
    wrapper.write_text(f'#!/bin/sh\nexec "{sys.executable}" "{STANDIN}" "$@"\n')  # exec: SITL's parent is the bench
    wrapper.chmod(0o755)
    env = {**os.environ, "PATH": f"{bin_dir}{os.pathsep}{os.environ['PATH']}", "PYTHONPATH": str(ROOT)}
    # docs/hil.md §2, step 2 (run here from a scratch directory, so SITL's data/sitl lands there)
    cmd = [sys.executable, "-m", "sim_worker.cli", "hil", "campaign", str(EXAMPLES / "smoke.yaml"),
           "--bench", str(EXAMPLES / "hil-ardupilot.yaml"), "--out", "data/hil-arduplane"]
    proc = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=560)
    assert proc.returncode == 0, proc.stderr[-3000:]
    summary = json.loads((tmp_path / "data" / "hil-arduplane" / "summary.json").read_text())
    runs = summary["runs"]
    assert len(runs) == 4 and all(r["error"] is None for r in runs), [r["error"] for r in runs]
    for r in runs:
        kinds = [(e["kind"], e["name"]) for e in r["events"]]
        assert ("fc_launch", "launch") in kinds  # launched from the tube by an armed ArduPlane in AUTO
        assert ("phase", "level") in kinds  # ArduPlane's own mission item 2
        if r["fault"] is not None:
            assert ("fault_onset", r["fault"]["id"]) in kinds, r["id"]
            onset = next(e["t_s"] for e in r["events"] if e["kind"] == "fault_onset")
            level = next(e["t_s"] for e in r["events"] if e["kind"] == "phase" and e["name"] == "level")
            assert onset == pytest.approx(level + 5.0, abs=0.01)  # smoke.yaml: 5 s into level
    spoof = next(r for r in runs if r["fault"] and r["fault"]["id"] == "gps.spoofing")
    assert {"SIM_GPS1_GLTCH_X", "SIM_GPS1_GLTCH_Y"} <= {e["name"] for e in spoof["events"] if e["kind"] == "fc_param"}
    log = (tmp_path / "data" / "sitl" / "arduplane.log").read_text()
    assert log.count("Waiting for connection") == 4  # a fresh SITL per run, each waiting on SERIAL0
    for r in summary["bench"]["runs"]:
        assert (tmp_path / "data" / "hil-arduplane" / r["tlog"]).stat().st_size > 1000  # the bench's MAVLink
