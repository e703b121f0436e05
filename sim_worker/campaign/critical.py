"""Critical-amplitude search by bisection, independent of how probes are flown (docs/campaigns.md).

One `CellSearch` per fault line x phase runs one bisection per boundary class; the bisections share the
probes (an amplitude is flown once, over all repetitions). `run_searches` advances every cell in rounds:
each round collects the amplitudes the cells want next and flies them as one batch through `fly`, so the
probes of all cells share the pool. Same spec and same outcomes -> same probes, in the same order.

A probe has *crossed* a boundary when at least `fraction` of its judged runs (outcome `error` left out)
reach the boundary class or worse. The two ends are flown first: whichever end has crossed gives the
direction (for `servo.damage` a lower gain is worse); if both ends agree the boundary is reported as not
crossed (or crossed throughout) in the range, never as a number. Bisection keeps one crossed and one
uncrossed amplitude and halves the bracket until it is no wider than the tolerance. Probes of the other
boundaries that disagree with a bracket are reported as contradictions (a non-monotone response).
"""

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from sim_worker.campaign.statistics import wilson_interval
from sim_worker.specs.common import OUTCOME_SEVERITY, Outcome
from sim_worker.specs.critical import (
    BoundaryClass,
    BoundaryResult,
    CriticalCell,
    CriticalSearch,
    Probe,
    ProbeShare,
    SearchStatus,
    grid_points,
)

WIDTH_SLACK = 1e-9  # relative: halving a float range may leave it a rounding above the tolerance


def crossed(outcomes: Sequence[Outcome], boundary: BoundaryClass, fraction: float) -> tuple[int, int, bool | None]:
    """(k, n, crossed): k of the n judged runs reach `boundary` or worse; None when none was judged."""
    level = OUTCOME_SEVERITY[Outcome(boundary)]
    judged = [o for o in outcomes if o is not Outcome.error]
    k = sum(1 for o in judged if OUTCOME_SEVERITY[o] >= level)
    if not judged:
        return 0, 0, None
    return k, len(judged), k >= fraction * len(judged) - 1e-12


@dataclass
class _Bisection:
    """One boundary's bisection: the two ends, then the midpoint of a crossed and an uncrossed amplitude."""

    boundary: BoundaryClass
    spec: CriticalSearch
    asked: list[float] = field(default_factory=list)  # amplitudes it wanted (the max_probes budget)
    safe: float | None = None  # the uncrossed end of the bracket
    hit: float | None = None  # the crossed end
    status: SearchStatus | None = None  # None while searching
    error_at: float | None = None

    def wanted(self, probes: dict[float, list[Outcome]]) -> list[float]:
        """Amplitudes wanted next and not probed yet ([] once settled); advances through probed ones."""
        s = self.spec
        while self.status is None:
            if self.safe is None or self.hit is None:
                self._ask(s.lower)
                self._ask(s.upper)
                missing = [e for e in (s.lower, s.upper) if e not in probes]
                if missing:
                    return missing
                self._settle_ends(probes)
                continue
            if abs(self.hit - self.safe) <= s.tolerance * (1 + WIDTH_SLACK):
                self.status = "found"
                break
            mid = (self.safe + self.hit) / 2.0
            if len(self.asked) >= s.max_probes or mid in (self.safe, self.hit):  # no probe left, or float resolution
                self.status = "max_probes"
                break
            self._ask(mid)
            if mid not in probes:
                return [mid]
            self._take(mid, probes[mid])
        return []

    def _ask(self, amplitude: float) -> None:
        if amplitude not in self.asked:
            self.asked.append(amplitude)

    def _settle_ends(self, probes: dict[float, list[Outcome]]) -> None:
        s = self.spec
        _, _, c_low = crossed(probes[s.lower], self.boundary, s.fraction)
        _, _, c_up = crossed(probes[s.upper], self.boundary, s.fraction)
        if c_low is None or c_up is None:
            self.status, self.error_at = "error", s.lower if c_low is None else s.upper
        elif c_low == c_up:
            self.status = "crossed_throughout" if c_low else "not_crossed"
        else:
            self.safe, self.hit = (s.lower, s.upper) if c_up else (s.upper, s.lower)

    def _take(self, amplitude: float, outcomes: list[Outcome]) -> None:
        _, _, c = crossed(outcomes, self.boundary, self.spec.fraction)
        if c is None:
            self.status, self.error_at = "error", amplitude
        elif c:
            self.hit = amplitude
        else:
            self.safe = amplitude


class CellSearch:
    """The searches of one fault line x phase: one bisection per boundary over shared probes."""

    def __init__(
        self,
        spec: CriticalSearch,
        *,
        line: int,
        fault: str,
        channels: list[str],
        unit: str,
        phase: str,
        repetitions: int,
    ) -> None:
        self.spec = spec
        self.line, self.fault, self.channels, self.unit, self.phase = line, fault, list(channels), unit, phase
        self.repetitions = repetitions
        self.probes: dict[float, list[Outcome]] = {}
        self.probe_list: list[Probe] = []
        self.bisections = [_Bisection(b, spec) for b in spec.boundaries]

    def wanted(self) -> list[float]:
        """Amplitudes to fly next (not yet probed), in boundary order, without repeats; [] once done."""
        out: list[float] = []
        for b in self.bisections:
            out += [a for a in b.wanted(self.probes) if a not in out]
        return out

    def record(self, amplitude: float, run_ids: list[str], outcomes: list[Outcome]) -> None:
        """A flown probe: its runs' outcomes (one per repetition)."""
        if amplitude in self.probes:
            raise ValueError(f"amplitude {amplitude!r} probed twice")
        self.probes[amplitude] = list(outcomes)
        counts = {o.value: outcomes.count(o) for o in Outcome if o in outcomes}
        self.probe_list.append(
            Probe(index=len(self.probe_list), amplitude=amplitude, run_ids=list(run_ids), outcomes=counts)
        )

    @property
    def done(self) -> bool:
        """Every boundary settled."""
        return all(b.status is not None for b in self.bisections)

    def result(self) -> CriticalCell:
        """The cell's report: probes, each boundary's bracket (or why there is none), runs vs the grid."""
        s = self.spec
        points = grid_points(s.lower, s.upper, s.tolerance)
        return CriticalCell(
            line=self.line,
            fault=self.fault,
            channels=self.channels,
            param=s.param,
            unit=self.unit,
            phase=self.phase,
            lower=s.lower,
            upper=s.upper,
            tolerance=s.tolerance,
            repetitions=self.repetitions,
            fraction=s.fraction,
            probes=self.probe_list,
            boundaries=[self._boundary(b) for b in self.bisections],
            runs=len(self.probe_list) * self.repetitions,
            grid_points=points,
            grid_runs=points * self.repetitions,
        )

    def _boundary(self, b: _Bisection) -> BoundaryResult:
        s = self.spec
        unit = "" if self.unit in ("", "1") else f" {self.unit}"  # a ratio ("1") reads better bare
        shares = []
        for amp in sorted(self.probes):
            k, n, c = crossed(self.probes[amp], b.boundary, s.fraction)
            lo, hi = wilson_interval(k, n)
            shares.append(ProbeShare(amplitude=amp, k=k, n=n, low95=lo, high95=hi, crossed=c))
        status = b.status or "max_probes"
        used = len(b.asked)
        out = BoundaryResult(boundary=b.boundary, status=status, probes=used, shares=shares, message="")
        rng = f"[{s.lower:g}, {s.upper:g}]{unit}"
        need = f"at least {s.fraction:.0%} of the runs"
        if b.safe is not None and b.hit is not None:
            out.direction = "increasing" if b.hit > b.safe else "decreasing"
            out.bracket_low, out.bracket_high = min(b.safe, b.hit), max(b.safe, b.hit)
            out.estimate = (b.safe + b.hit) / 2.0
            expected = {sh.amplitude: _side_crosses(b, sh.amplitude) for sh in shares}
            out.contradictions = [
                sh.amplitude
                for sh in shares
                if None not in (sh.crossed, expected[sh.amplitude]) and sh.crossed != expected[sh.amplitude]
            ]
        if status == "found":
            out.message = (
                f"{b.boundary} from {s.param} = {out.estimate:.6g}{unit} "
                f"(between {out.bracket_low:.6g} and {out.bracket_high:.6g}, {need}, {used} probes)"
            )
        elif status == "max_probes":
            out.message = (
                f"{b.boundary}: stopped after {used} probes, bracket {out.bracket_low:.6g}–"
                f"{out.bracket_high:.6g}{unit} still wider than {s.tolerance:g}"
            )
        elif status in ("not_crossed", "crossed_throughout"):
            ends = "neither end" if status == "not_crossed" else "both ends"
            out.message = f"{b.boundary} not bracketed in {rng}: {ends} reached it in {need}"
            end_c = status == "crossed_throughout"
            out.contradictions = [sh.amplitude for sh in shares if sh.crossed is not None and sh.crossed != end_c]
        else:
            out.message = f"{b.boundary}: no run at {b.error_at:g}{unit} was judged (all errors); search stopped"
        if out.contradictions:
            amps = ", ".join(f"{a:.6g}" for a in out.contradictions)
            out.message += f"; non-monotone: the probes at {amps} disagree"
        return out


def _side_crosses(b: _Bisection, amplitude: float) -> bool | None:
    """Whether a monotone response crosses at `amplitude`, given the bracket of `b` (None: inside it)."""
    assert b.safe is not None and b.hit is not None
    lo, hi = min(b.safe, b.hit), max(b.safe, b.hit)
    if lo < amplitude < hi:
        return None
    return (amplitude >= b.hit) if b.hit > b.safe else (amplitude <= b.hit)


@dataclass(frozen=True)
class ProbeRequest:
    """One amplitude a cell wants flown."""

    cell: int
    amplitude: float
    index: int  # the probe's index within its cell (names its runs)


@dataclass(frozen=True)
class ProbeRuns:
    """What flying a request gave: its runs (one per repetition) and their outcomes."""

    run_ids: list[str]
    outcomes: list[Outcome]


FlyBatch = Callable[[list[ProbeRequest]], list[ProbeRuns]]


def run_searches(cells: list[CellSearch], fly: FlyBatch) -> int:
    """Advance every cell in rounds until all are done; returns the number of rounds flown."""
    rounds = 0
    while True:
        batch = [
            ProbeRequest(cell=ci, amplitude=a, index=len(cell.probe_list) + j)
            for ci, cell in enumerate(cells)
            for j, a in enumerate(cell.wanted())
        ]
        if not batch:
            return rounds
        results = fly(batch)
        if len(results) != len(batch):
            raise ValueError(f"fly returned {len(results)} probes for a batch of {len(batch)}")
        for req, res in zip(batch, results, strict=True):
            cells[req.cell].record(req.amplitude, res.run_ids, res.outcomes)
        rounds += 1
