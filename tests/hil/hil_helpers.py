"""Helpers for the HIL tests: the virtual flight computer in a subprocess, runs flown both ways."""

import subprocess
import sys
from pathlib import Path

from sim_worker.analysis.assess import assess_run
from sim_worker.engine.result import RunResult
from sim_worker.engine.run import run_flight
from sim_worker.faults.catalog import resolve_fault
from sim_worker.hil.px4 import Px4SimServer
from sim_worker.specs.common import Outcome
from sim_worker.specs.faults import FaultSpec, Onset
from sim_worker.specs.mission import BUILTIN_MISSIONS
from sim_worker.specs.run import RunSpec

SHORT = BUILTIN_MISSIONS["short"]
ROOT = Path(__file__).resolve().parents[2]


def start_fcc(port: int, *extra: str) -> subprocess.Popen[bytes]:
    """`uavsim fcc --connect tcp:127.0.0.1:PORT` as a separate process."""
    cmd = [sys.executable, "-m", "sim_worker.cli", "fcc", "--connect", f"tcp:127.0.0.1:{port}", "-q", *extra]
    return subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)


def stop(proc: subprocess.Popen[bytes]) -> None:
    """End a helper process we started."""
    if proc.poll() is None:
        proc.kill()
    proc.wait(timeout=10)


def run_spec(fault_id: str | None = None, *, mission=SHORT, phase: str = "level", offset_s: float = 5.0) -> RunSpec:
    """A run of `mission`, optionally with one catalog fault at its reference injection."""
    faults = []
    if fault_id is not None:
        faults = [resolve_fault(FaultSpec(id=fault_id, onset=Onset(phase=phase, offset_s=offset_s)))]
    return RunSpec(id=fault_id or "baseline", mission=mission, faults=faults)


def fly_hil(server: Px4SimServer, spec: RunSpec, **kw) -> RunResult:
    """Fly `spec` through the server's flight computer."""
    return run_flight(spec, link=server.link(spec), **kw)


def outcome(run: RunResult, baseline: RunResult | None) -> Outcome:
    """The outcome class of a run against its baseline."""
    return assess_run(run=run, baseline=baseline, mission=run.spec.mission)[0]
