"""Fly a campaign's critical-amplitude searches (docs/campaigns.md).

Each round of `run_searches` becomes one plan: every wanted amplitude x every repetition, in request order,
judged against the repetition baselines the campaign flew first (`baseline-r<r>`). `fly_plan` flies it (the
local runner's pool); results are read back in plan order, so the probes, the brackets and `summary.json`
do not depend on the number of workers.
"""

import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np

from sim_worker.campaign.critical import CellSearch, ProbeRequest, ProbeRuns, run_searches
from sim_worker.campaign.expand import PlannedRun, line_phases, probe_run
from sim_worker.campaign.output import forget
from sim_worker.faults import catalog
from sim_worker.specs.campaign import CampaignFault, CampaignSpec
from sim_worker.specs.critical import CriticalReport
from sim_worker.specs.faults import FaultSpec, Onset, ParamUnit
from sim_worker.specs.results import RunSummary

_IMU_SIGNAL_UNITS = {"attitude": "deg", "rate": "deg/s", "accel": "m/s²"}


def param_unit(line: CampaignFault) -> str:
    """The searched parameter's unit; for an IMU fault the one of the signal it hits (attitude: deg)."""
    assert line.id is not None and line.critical is not None
    entry = catalog.CATALOG[line.id]
    pdef = next(p for p in entry.params if p.name == line.critical.param)
    if pdef.unit in (ParamUnit.by_imu_signal, ParamUnit.by_imu_signal_per_s):
        fs = FaultSpec(
            id=line.id,
            channels=None if line.channels == "random" else line.channels,
            params={**line.params, line.critical.param: line.critical.lower},
            onset=Onset(time_s=0.0),
        )
        signal = str(catalog.resolve_fault(fs, rng=np.random.default_rng(0)).params.get("signal"))
        unit = _IMU_SIGNAL_UNITS.get(signal)
        if unit is not None:
            return unit + ("/s" if pdef.unit is ParamUnit.by_imu_signal_per_s else "")
    return pdef.unit.value


def search_cells(spec: CampaignSpec) -> list[CellSearch]:
    """One search per critical line x phase, in line then mission-phase order as written."""
    cells = []
    for li, line in enumerate(spec.faults):
        if line.critical is None:
            continue
        assert line.id is not None
        if isinstance(line.channels, list):
            channels = list(line.channels)
        elif line.channels == "random":
            channels = ["random"]
        else:
            channels = list(catalog.CATALOG[line.id].default_channels)
        unit = param_unit(line)
        for phase in line_phases(spec, line):
            cells.append(
                CellSearch(
                    line.critical,
                    line=li,
                    fault=line.id,
                    channels=channels,
                    unit=unit,
                    phase=phase.value if phase is not None else "absolute",
                    repetitions=spec.repetitions,
                )
            )
    return cells


def _phase_index(spec: CampaignSpec, cell: CellSearch) -> int:
    phases = line_phases(spec, spec.faults[cell.line])
    return next(i for i, p in enumerate(phases) if (p.value if p is not None else "absolute") == cell.phase)


FlyPlan = Callable[[list[PlannedRun]], dict[str, RunSummary]]  # a plan -> its summaries by run id


def run_critical(
    *, spec: CampaignSpec, out: Path, fly_plan: FlyPlan, baseline_runs: int, progress: bool = False
) -> tuple[CriticalReport, list[RunSummary]]:
    """Search every critical line x phase; returns the report and the probe runs' summaries in flown order."""
    cells = search_cells(spec)
    flown: list[RunSummary] = []

    def fly(batch: list[ProbeRequest]) -> list[ProbeRuns]:
        plans = [
            [
                probe_run(
                    spec,
                    line_index=cells[req.cell].line,
                    phase_index=_phase_index(spec, cells[req.cell]),
                    amplitude=req.amplitude,
                    probe=req.index,
                    repetition=r,
                )
                for r in range(spec.repetitions)
            ]
            for req in batch
        ]
        flat = [p for ps in plans for p in ps]
        forget(out, flat)
        done = fly_plan(flat)
        if progress:
            print(f"critical search: {len(batch)} probe(s), {len(flat)} runs", file=sys.stderr, flush=True)
        results = []
        for ps in plans:
            rows = [done[p.id] for p in ps]
            flown.extend(rows)
            results.append(ProbeRuns(run_ids=[p.id for p in ps], outcomes=[r.outcome for r in rows]))
        return results

    run_searches(cells, fly)
    return critical_report(cells, baseline_runs=baseline_runs), flown


def critical_report(cells: list[CellSearch], *, baseline_runs: int) -> CriticalReport:
    """The searches' results with their run counts beside the equivalent grids'."""
    results = [c.result() for c in cells]
    runs = sum(c.runs for c in results)
    grid = sum(c.grid_runs for c in results)
    return CriticalReport(
        cells=results,
        baseline_runs=baseline_runs,
        runs=runs,
        grid_runs=grid,
        total_runs=runs + baseline_runs,
        grid_total_runs=grid + baseline_runs,
    )
