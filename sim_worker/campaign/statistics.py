"""Campaign statistics over repetitions (docs/reports.md): per fault x phase cell, the outcome classes as
fractions with 95 % Wilson intervals and the metrics' distributions; per swept parameter, sensitivity curves
(metric vs amplitude, per phase); a plain summary sentence per fault written from those numbers.

Input: the rows of a campaign's `summary.json` (`RunSummary` as dicts), so the CLI's folders and the service's
stored runs give the same statistics.
"""

import math
from collections import defaultdict
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from sim_worker.campaign.report import catalog_rank, phase_order
from sim_worker.diagnosis import evaluate
from sim_worker.specs.common import OUTCOME_SEVERITY, Outcome
from sim_worker.specs.diagnosis import Diagnosis

Z95 = 1.959963984540054  # the standard normal's 97.5 % quantile
CELL_METRICS = ("miss_distance_m", "altitude_lost_m", "peak_roll_dev_rad", "peak_pitch_dev_rad", "flight_time_s")
CURVE_METRICS = ("miss_distance_m", "altitude_lost_m", "peak_roll_dev_rad")  # what a sensitivity curve plots
OUTCOMES = tuple(sorted(Outcome, key=lambda o: OUTCOME_SEVERITY[o]))  # nominal first ... error last


def wilson_interval(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval of a binomial proportion k/n (Wilson 1927): sound at 0, n and small n."""
    if n <= 0:
        return (0.0, 1.0)
    p = k / n
    den = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1.0 - p) / n + z * z / (4 * n * n)) / den
    low = 0.0 if k == 0 else max(0.0, centre - half)  # exact ends: no 1e-17 from rounding
    high = 1.0 if k == n else min(1.0, centre + half)
    return (low, high)


@dataclass
class Share:
    """An outcome class's share of a cell, with its 95 % interval."""

    k: int
    n: int
    low: float
    high: float

    @property
    def fraction(self) -> float:
        """k / n."""
        return self.k / self.n if self.n else 0.0


@dataclass
class Distribution:
    """A metric over a cell's runs."""

    n: int
    median: float
    p10: float
    p90: float
    mean: float


@dataclass
class Cell:
    """One fault x phase cell over its repetitions (and sweep points)."""

    fault: str
    phase: str
    n: int
    shares: dict[str, Share]
    metrics: dict[str, Distribution]


@dataclass
class SensitivityCurve:
    """A metric (and the share of runs worse than nominal) against one swept parameter, per phase."""

    fault: str
    param: str
    phase: str
    amplitude: list[float] = field(default_factory=list)
    median: dict[str, list[float]] = field(default_factory=dict)  # metric -> median per amplitude
    worse_than_nominal: list[float] = field(default_factory=list)
    n: list[int] = field(default_factory=list)


@dataclass
class CampaignStatistics:
    """What a campaign report shows."""

    faults: list[str]  # catalog order
    phases: list[str]  # mission order
    cells: dict[tuple[str, str], Cell]
    curves: list[SensitivityCurve]
    summaries: dict[str, str]
    runs: int
    baselines: int


def _distribution(values: list[float]) -> Distribution | None:
    v = np.asarray([x for x in values if x is not None and math.isfinite(x)], dtype=np.float64)
    if v.size == 0:
        return None
    return Distribution(
        n=int(v.size), median=float(np.median(v)), p10=float(np.percentile(v, 10)),
        p90=float(np.percentile(v, 90)), mean=float(v.mean()),
    )


def _numeric_sweep(row: dict[str, Any]) -> dict[str, float]:
    sweep = (row.get("fault") or {}).get("sweep") or {}
    return {k: float(v) for k, v in sweep.items() if isinstance(v, int | float) and not isinstance(v, bool)}


def sensitivity_curves(rows: list[dict[str, Any]]) -> list[SensitivityCurve]:
    """A curve for every (fault, swept parameter, phase) with at least three amplitudes."""
    groups: dict[tuple[str, str, str], dict[float, list[dict[str, Any]]]] = defaultdict(lambda: defaultdict(list))
    for r in rows:
        for param, value in _numeric_sweep(r).items():
            groups[(r["fault"]["id"], param, r.get("phase") or "")][value].append(r)
    out = []
    for (fault, param, phase), by_amp in groups.items():
        if len(by_amp) < 3:
            continue
        curve = SensitivityCurve(fault=fault, param=param, phase=phase)
        for amp in sorted(by_amp):
            sel = by_amp[amp]
            curve.amplitude.append(amp)
            curve.n.append(len(sel))
            curve.worse_than_nominal.append(sum(1 for r in sel if r["outcome"] != "nominal") / len(sel))
            for m in CURVE_METRICS:
                d = _distribution([r["metrics"].get(m) for r in sel])
                curve.median.setdefault(m, []).append(d.median if d else math.nan)
        out.append(curve)
    flight = phase_order(c.phase for c in out)
    return sorted(out, key=lambda c: (catalog_rank(c.fault), c.param, flight.index(c.phase)))


def _summary(fault: str, cells: list[Cell]) -> str:
    """One paragraph from the numbers: where the fault is worst, and how sure that is."""
    n = sum(c.n for c in cells)
    def harm(c: Cell) -> float:  # `error` is not a flight outcome: it does not make a phase harmful
        return sum(s.fraction * OUTCOME_SEVERITY[Outcome(o)] for o, s in c.shares.items() if o != Outcome.error)

    worst = max(cells, key=lambda c: (harm(c), c.n))
    parts = []
    for c in cells:
        main = max(c.shares.items(), key=lambda kv: (kv[1].k, OUTCOME_SEVERITY[Outcome(kv[0])]))
        o, s = main
        parts.append(f"in {c.phase} {s.k}/{s.n} runs {o} (95 % {s.low:.0%}–{s.high:.0%})")
    text = f"{fault}: {n} runs; " + "; ".join(parts) + f". Most harmful in {worst.phase}"
    miss = worst.metrics.get("miss_distance_m")
    if miss is not None:
        text += f" (median miss {miss.median:.0f} m, 10–90 % {miss.p10:.0f}–{miss.p90:.0f} m)"
    failing = worst.shares.get("lost_control")
    if failing is not None and failing.k:
        text += f"; control lost in {failing.k} of {failing.n}"
    return text + "."


def campaign_statistics(rows: list[dict[str, Any]]) -> CampaignStatistics:
    """The statistics of a campaign's summary rows (docs/reports.md)."""
    fault_rows = [r for r in rows if r.get("fault")]
    by_cell: dict[tuple[str, str], list[dict[str, Any]]] = defaultdict(list)
    for r in fault_rows:
        by_cell[(r["fault"]["id"], r.get("phase") or "absolute")].append(r)
    faults = sorted({f for f, _ in by_cell}, key=catalog_rank)
    phases = phase_order(p for _, p in by_cell)
    cells: dict[tuple[str, str], Cell] = {}
    for key, sel in by_cell.items():
        n = len(sel)
        shares = {}
        for o in OUTCOMES:
            k = sum(1 for r in sel if r["outcome"] == o.value)
            lo, hi = wilson_interval(k, n)
            shares[o.value] = Share(k=k, n=n, low=lo, high=hi)
        metrics = {}
        for m in CELL_METRICS:
            d = _distribution([r["metrics"].get(m) for r in sel])
            if d is not None:
                metrics[m] = d
        cells[key] = Cell(fault=key[0], phase=key[1], n=n, shares=shares, metrics=metrics)
    summaries = {
        f: _summary(f, [cells[(f, p)] for p in phases if (f, p) in cells]) for f in faults
    }
    return CampaignStatistics(
        faults=faults, phases=phases, cells=cells, curves=sensitivity_curves(fault_rows), summaries=summaries,
        runs=len(rows), baselines=len(rows) - len(fault_rows),
    )


def diagnosis_scores(rows: list[dict[str, Any]], *, campaign: str = "") -> dict[str, Any] | None:
    """The diagnosis's scores over the rows' stored judgements, by the rules of `uavsim diagnose evaluate`
    (None when no run was analysed). The impact-point error needs the runs' true tracks and is left out here."""
    cases: list[dict[str, Any]] = []
    names: set[str] = set()
    for r in rows:
        if not r.get("diagnosis"):
            continue
        judged = Diagnosis.model_validate(r["diagnosis"])
        names.add(judged.diagnoser)
        if r.get("fault") is None:
            flight_s = float((r.get("metrics") or {}).get("flight_time_s") or 0.0)
            cases.append(evaluate.baseline_case(run_id=r["id"], judged=judged, flight_s=flight_s))
            continue
        onset = next((e["t_s"] for e in r.get("events", []) if e.get("kind") == "fault_onset"), None)
        cases.append(
            evaluate.fault_case(
                run_id=r["id"], fault=r["fault"], onset_s=onset, judged=judged, signature_channels=r.get("signature")
            )
        )
    if not cases:
        return None
    return evaluate.aggregate(cases, campaign=campaign, diagnoser=",".join(sorted(names)))
