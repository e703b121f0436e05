"""Helpers to fly the reference mission in tests."""

from typing import Any

from sim_worker.engine.result import RunResult
from sim_worker.engine.run import run_flight
from sim_worker.faults.catalog import resolve_fault
from sim_worker.specs.faults import FaultSpec, Onset
from sim_worker.specs.run import RunSpec


def fly(
    fault_id: str | None = None, *, phase: str = "level", offset_s: float = 10.0, seed: int = 0, **kw: Any
) -> RunResult:
    """Fly the reference mission, optionally with one catalog fault at its reference injection."""
    faults = []
    if fault_id is not None:
        spec = FaultSpec(id=fault_id, onset=Onset(phase=phase, offset_s=offset_s), **kw)
        faults = [resolve_fault(spec)]
    return run_flight(RunSpec(id=fault_id or "baseline", faults=faults, seed=seed))
