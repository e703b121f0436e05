"""What a campaign produced: one summary per run, the fault x phase matrix, the counts, the exit code.

`fault_phase_matrix` is the one place the matrix is built: the CLI's `summary.json` and the service's
campaign report both use it.
"""

from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sim_worker.campaign.expand import PlannedRun
from sim_worker.faults.catalog import CATALOG
from sim_worker.pipeline import RunRecord
from sim_worker.specs.campaign import CampaignSpec
from sim_worker.specs.common import OUTCOME_SEVERITY, PHASE_ORDER, Outcome
from sim_worker.specs.results import Metrics, RunSummary

_PHASE_RANK = {p.value: i for i, p in enumerate(PHASE_ORDER)}
_CATALOG_RANK = {fault_id: i for i, fault_id in enumerate(CATALOG)}


def catalog_rank(fault_id: str) -> tuple[int, str]:
    """Sort key of a fault id in catalog order (unknown ids last, by name)."""
    return (_CATALOG_RANK.get(fault_id, len(_CATALOG_RANK)), fault_id)


def fault_order(fault_ids: Iterable[str]) -> list[str]:
    """Fault ids in catalog order (the order of docs/faults.md), each once."""
    return sorted(set(fault_ids), key=catalog_rank)


def phase_order(phases: Iterable[str]) -> list[str]:
    """Phase names in flight order (others, e.g. `absolute` onsets, last, by name)."""
    return sorted(set(phases), key=lambda p: (_PHASE_RANK.get(p, len(_PHASE_RANK)), p))


def worst_outcome(outcomes: Iterable[Outcome]) -> Outcome | None:
    """The most severe outcome, None for none."""
    return max(outcomes, key=lambda o: OUTCOME_SEVERITY[o], default=None)


@dataclass
class FaultPhaseMatrix:
    """fault id x phase -> the worst outcome of the cell's runs (None while none is judged) and the counts."""

    worst: dict[str, dict[str, Outcome | None]]
    counts: dict[str, dict[str, dict[Outcome, int]]]
    phases: list[str]


def fault_phase_matrix(entries: Iterable[tuple[str, str, Outcome | None]]) -> FaultPhaseMatrix:
    """The matrix of (fault id, phase, outcome or None) entries; faults in catalog order, phases in flight order."""
    cells: dict[str, dict[str, list[Outcome]]] = {}
    for fault_id, phase, outcome in entries:
        cell = cells.setdefault(fault_id, {}).setdefault(phase, [])
        if outcome is not None:
            cell.append(outcome)
    phases = phase_order(p for by_phase in cells.values() for p in by_phase)
    matrix: dict[str, dict[str, Outcome | None]] = {}
    counts: dict[str, dict[str, dict[Outcome, int]]] = {}
    for fault_id in fault_order(cells):
        by_phase = cells[fault_id]
        matrix[fault_id], counts[fault_id] = {}, {}
        for p in (p for p in phases if p in by_phase):
            outs = by_phase[p]
            matrix[fault_id][p] = worst_outcome(outs)
            counts[fault_id][p] = {o: outs.count(o) for o in Outcome if o in outs}
    return FaultPhaseMatrix(worst=matrix, counts=counts, phases=phases)


def build_matrix(
    runs: list[RunSummary],
) -> tuple[dict[str, dict[str, str]], dict[str, dict[str, dict[str, int]]], dict[str, int]]:
    """fault id x phase -> worst outcome (and per-cell counts); counts of outcomes over all runs."""
    m = fault_phase_matrix((str(r.fault.get("id")), r.phase or "", r.outcome) for r in runs if r.fault is not None)
    matrix = {f: {p: o.value for p, o in row.items() if o is not None} for f, row in m.worst.items()}
    matrix_counts = {f: {p: {o.value: n for o, n in c.items()} for p, c in row.items()} for f, row in m.counts.items()}
    counts = {o.value: sum(1 for r in runs if r.outcome == o) for o in Outcome}
    return matrix, matrix_counts, counts


def matrix_phases(matrix: dict[str, dict[str, str]]) -> list[str]:
    """The matrix's columns, in flight order."""
    return phase_order(p for row in matrix.values() for p in row)


def summary_of(planned: PlannedRun, record: RunRecord) -> RunSummary:
    """The `summary.json` row of a planned run from its pipeline record."""
    outcome = Outcome.error if record.error or record.outcome is None else record.outcome
    return RunSummary(
        id=planned.id,
        fault=planned.fault,
        phase=planned.phase,
        seed=planned.run.seed,
        repetition=planned.repetition,
        baseline_id=planned.baseline_id,
        outcome=outcome,
        metrics=record.metrics or Metrics(),
        events=record.events,
        error=record.error,
        wall_time_s=record.wall_time_s,
        timeseries=record.timeseries,
        diagnosis=record.analysis.diagnosis if record.analysis is not None else None,
        signature=record.analysis.signature if record.analysis is not None else None,
        damage=record.analysis.damage if record.analysis is not None else None,
    )


@dataclass
class CampaignReport:
    """What a campaign produced: one summary per run, the fault x phase matrix and the counts."""

    spec: CampaignSpec
    runs: list[RunSummary]
    out_dir: Path | None = None
    wall_time_s: float = 0.0
    workers: int = 1
    matrix: dict[str, dict[str, str]] = field(default_factory=dict)
    matrix_counts: dict[str, dict[str, dict[str, int]]] = field(default_factory=dict)
    counts: dict[str, int] = field(default_factory=dict)
    critical: dict[str, Any] | None = None  # the critical-amplitude searches (CriticalReport as JSON)

    def __post_init__(self) -> None:
        if not self.matrix:
            self.matrix, self.matrix_counts, self.counts = build_matrix(self.runs)

    @property
    def n_errors(self) -> int:
        """Runs whose outcome is `error`."""
        return sum(1 for r in self.runs if r.outcome == Outcome.error)

    def runs_at_or_worse(self, threshold: Outcome) -> list[RunSummary]:
        """Runs whose outcome is at least as severe as `threshold`."""
        level = OUTCOME_SEVERITY[threshold]
        return [r for r in self.runs if OUTCOME_SEVERITY[r.outcome] >= level]

    def exit_code(self, fail_on: Outcome | None = None) -> int:
        """0 ok; 1 a run errored; 3 `fail_on` given and a run's outcome is at or above it."""
        if self.n_errors:
            return 1
        if fail_on is not None and self.runs_at_or_worse(fail_on):
            return 3
        return 0

    def to_json(self) -> dict[str, Any]:
        """The content of summary.json."""
        return {
            "campaign": self.spec.model_dump(mode="json"),
            "runs": [r.model_dump(mode="json") for r in self.runs],
            "matrix": self.matrix,
            "matrix_counts": self.matrix_counts,
            "counts": self.counts,
            "n_runs": len(self.runs),
            "wall_time_s": self.wall_time_s,
            "workers": self.workers,
            **({"critical": self.critical} if self.critical is not None else {}),
        }
