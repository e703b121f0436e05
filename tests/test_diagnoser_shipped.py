"""The shipped diagnoser is what `make diagnoser` builds, bit for bit (docs/diagnosis.md §3.3).

`make diagnoser` flies examples/diagnosis-train.yaml (about 500 runs: minutes, not seconds) and trains on it;
the file it writes must be byte-identical to the committed one, so anyone can check where the shipped model
came from and rebuild it.
"""

import hashlib
import os
import subprocess
from pathlib import Path

import pytest

from sim_worker.diagnosis.shipped import DEFAULT_PATH

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
@pytest.mark.timeout(2400)  # about 500 runs: beside the rest of the suite on 2 cores it passes the default 900 s
def test_make_diagnoser_rebuilds_the_shipped_file(tmp_path: Path) -> None:
    out = tmp_path / "rebuilt.skops"
    env = {**os.environ, "DIAGNOSER_OUT": str(out), "DIAGNOSER_RUNS": str(tmp_path / "any-folder-name")}
    proc = subprocess.run(
        ["make", "--no-print-directory", "diagnoser"], cwd=ROOT, env=env, capture_output=True, text=True, timeout=1800
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    rebuilt, shipped = out.read_bytes(), DEFAULT_PATH.read_bytes()
    assert hashlib.sha256(rebuilt).hexdigest() == hashlib.sha256(shipped).hexdigest(), (
        "the shipped diagnoser is not what make diagnoser builds: run `make diagnoser` and commit the file"
    )
