"""Critical-amplitude search: the spec of one search (a campaign line's `critical`) and what it reports.

A search bisects one numeric fault parameter between `lower` and `upper`, per phase, until the amplitude
at which the outcome class reaches a boundary class is bracketed to `tolerance` (docs/campaigns.md).
Amplitudes are in the parameter's catalog unit (`uavsim faults`): deg for `imu.bias` and `gps.spoofing`,
a ratio for `servo.damage`.
"""

import math
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from sim_worker.specs.common import SPEC_CONFIG

MAX_PROBES = 64  # per boundary: 2 ends + 62 halvings resolve any float range
MAX_BOUNDARIES = 3  # degraded, mission_failed, lost_control
AMPLITUDE_LIMIT = 1e6  # catalog ranges are far narrower; this only keeps the numbers finite and sane
Amplitude = Annotated[float, Field(ge=-AMPLITUDE_LIMIT, le=AMPLITUDE_LIMIT)]
BoundaryClass = Literal["degraded", "mission_failed", "lost_control"]


def probes_needed(lower: float, upper: float, tolerance: float) -> int:
    """Probes a bisection takes to bracket one crossing to `tolerance`: the two ends, then halvings."""
    return 2 + max(0, math.ceil(math.log2((upper - lower) / tolerance) - 1e-12))


def grid_points(lower: float, upper: float, tolerance: float) -> int:
    """Amplitudes of a grid of the same resolution: spacing `tolerance` from `lower` to `upper`, both ends."""
    return math.ceil((upper - lower) / tolerance - 1e-12) + 1


class CriticalSearch(BaseModel):
    """Search one parameter of a campaign line for the amplitude at which its outcome class changes."""

    model_config = SPEC_CONFIG
    param: Annotated[str, Field(min_length=1, max_length=100)] = Field(
        description="the numeric catalog parameter to search, e.g. bias_x (its catalog unit)"
    )
    lower: Amplitude = Field(description="low end of the searched range, in the parameter's unit")
    upper: Amplitude = Field(description="high end of the searched range, in the parameter's unit")
    tolerance: Annotated[float, Field(gt=0.0, le=AMPLITUDE_LIMIT)] = Field(
        description="stop when the bracket is this narrow, in the parameter's unit"
    )
    boundaries: list[BoundaryClass] = Field(
        default_factory=lambda: list[BoundaryClass](["degraded"]),
        min_length=1,
        max_length=MAX_BOUNDARIES,
        description="classes to find the onset of: where the outcome first reaches this class or worse",
    )
    fraction: Annotated[float, Field(gt=0.0, le=1.0)] = Field(
        default=0.5, description="a probe has crossed when at least this share of its repetitions has"
    )
    max_probes: Annotated[int, Field(ge=2, le=MAX_PROBES)] = Field(
        default=16, description="probes per boundary at most (the two ends included)"
    )

    @model_validator(mode="after")
    def _range(self) -> "CriticalSearch":
        if not self.upper > self.lower:
            raise ValueError(f"upper: must be above lower ({self.lower:g})")
        if self.tolerance >= self.upper - self.lower:
            raise ValueError(f"tolerance: must be below upper - lower ({self.upper - self.lower:g})")
        if len(set(self.boundaries)) != len(self.boundaries):
            raise ValueError("boundaries: each class once")
        need = probes_needed(self.lower, self.upper, self.tolerance)
        if need > self.max_probes:
            raise ValueError(
                f"tolerance: bracketing {self.upper - self.lower:g} to {self.tolerance:g} takes {need} probes, "
                f"more than max_probes ({self.max_probes}); widen the tolerance or raise max_probes"
            )
        return self

    def probe_bound(self) -> int:
        """Distinct amplitudes one phase may fly at most (the ends are shared by the boundaries)."""
        return 2 + len(self.boundaries) * (self.max_probes - 2)


# --------------------------------------------------------------------------------------- results

SearchStatus = Literal["found", "not_crossed", "crossed_throughout", "max_probes", "error"]


class ProbeShare(BaseModel):
    """A probe seen from one boundary: how many of its judged runs reached the class, with a 95 % interval."""

    model_config = ConfigDict(extra="forbid")
    amplitude: float
    k: int
    n: int
    low95: float
    high95: float
    crossed: bool | None = Field(description="k/n >= fraction; None when no run of the probe was judged")


class BoundaryResult(BaseModel):
    """Where one boundary class is reached, or why it could not be bracketed."""

    model_config = ConfigDict(extra="forbid")
    boundary: BoundaryClass
    status: SearchStatus
    direction: Literal["increasing", "decreasing"] | None = Field(
        default=None, description="increasing: larger amplitudes are worse (inferred from the two ends)"
    )
    bracket_low: float | None = Field(default=None, description="the bracket's low end (amplitude)")
    bracket_high: float | None = Field(default=None, description="the bracket's high end (amplitude)")
    estimate: float | None = Field(default=None, description="the bracket's midpoint")
    probes: int = Field(description="probes this boundary asked for (shared ones included)")
    shares: list[ProbeShare] = Field(description="every probe of the cell, by amplitude, as this boundary sees it")
    contradictions: list[float] = Field(
        default_factory=list, description="amplitudes whose crossing disagrees with the bracket (non-monotone)"
    )
    message: str


class Probe(BaseModel):
    """One amplitude flown over the repetitions."""

    model_config = ConfigDict(extra="forbid")
    index: int = Field(description="order in which the cell probed it")
    amplitude: float
    run_ids: list[str]
    outcomes: dict[str, int] = Field(description="class -> runs")


class CriticalCell(BaseModel):
    """One search: a fault line x phase."""

    model_config = ConfigDict(extra="forbid")
    line: int
    fault: str
    channels: list[str]
    param: str
    unit: str
    phase: str
    lower: float
    upper: float
    tolerance: float
    repetitions: int
    fraction: float
    probes: list[Probe]
    boundaries: list[BoundaryResult]
    runs: int = Field(description="fault runs flown: probes x repetitions")
    grid_points: int = Field(description="amplitudes of a grid of the same resolution")
    grid_runs: int = Field(description="fault runs that grid would fly: grid_points x repetitions")


class CriticalReport(BaseModel):
    """Every search of a campaign (`critical.json`, and `critical` in `summary.json`)."""

    model_config = ConfigDict(extra="forbid")
    cells: list[CriticalCell]
    baseline_runs: int = Field(description="the repetitions' baselines, shared by every probe and the grid")
    runs: int = Field(description="fault runs of all searches")
    grid_runs: int = Field(description="fault runs of the equivalent grids")
    total_runs: int = Field(description="runs + baseline_runs")
    grid_total_runs: int = Field(description="grid_runs + baseline_runs")
