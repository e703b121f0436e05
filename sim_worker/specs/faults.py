"""Fault specification: what to break, how, when and for how long (docs/domain.md §4-§6).

A `FaultSpec` is data only; `sim_worker.faults.catalog` validates it against the catalog entry it names
(parameters, units, ranges, allowed channels) and the entry's effect builder (`sim_worker.faults.effects`)
turns it into k(t), d(t).
"""

from enum import StrEnum
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from sim_worker.specs.common import MAX_DURATION_S, SPEC_CONFIG, Phase

# a time within a run (onset, offset, window): finite, 0..MAX_DURATION_S
RunTime = Annotated[float, Field(ge=0.0, le=MAX_DURATION_S)]
Window = Annotated[float, Field(gt=0.0, le=MAX_DURATION_S)]


class UniformRange(BaseModel):
    """A value drawn uniformly in [min, max] from the run's seed (times: within 0..MAX_DURATION_S)."""

    model_config = SPEC_CONFIG
    min: RunTime
    max: RunTime

    @model_validator(mode="after")
    def _ordered(self) -> "UniformRange":
        if self.max < self.min:
            raise ValueError("max must be >= min")
        return self


class Onset(BaseModel):
    """When a fault starts: an absolute time, or a phase plus an offset into it (fixed or random)."""

    model_config = SPEC_CONFIG
    time_s: RunTime | None = None
    phase: Phase | None = None
    offset_s: RunTime | UniformRange = 10.0

    @model_validator(mode="after")
    def _one_reference(self) -> "Onset":
        if (self.time_s is None) == (self.phase is None):
            raise ValueError("give exactly one of time_s or phase")
        if isinstance(self.offset_s, UniformRange) and self.offset_s.min < 0:
            raise ValueError("offset_s.min must be >= 0")
        return self


ParamValue = float | int | Annotated[str, Field(max_length=100)]


class FaultSpec(BaseModel):
    """One fault of a run. `channels` None means the catalog entry's default channels."""

    model_config = SPEC_CONFIG
    id: str = Field(max_length=100, description="catalog id, e.g. gps.spoofing")
    channels: list[Annotated[str, Field(max_length=100)]] | None = Field(
        default=None, max_length=16, description="channels/axes hit; None: catalog default"
    )
    params: dict[Annotated[str, Field(max_length=100)], ParamValue] = Field(
        default_factory=dict, max_length=32, description="overrides of catalog defaults"
    )
    onset: Onset
    duration_s: Window | None = Field(
        default=None, description="None: permanent; else the fault window length (catalog default if any)"
    )


class ResolvedFault(BaseModel):
    """A fault with every default filled in and every random choice drawn: what a run actually flies."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)
    id: str
    location: Literal["sensor", "servo"]
    sensor: str | None = None  # gps, imu, airspeed, baro, mag; None for servo faults
    channels: tuple[str, ...]
    params: dict[str, ParamValue]
    onset_time_s: RunTime | None = None  # absolute onset, or None when tied to a phase
    onset_phase: Phase | None = None
    onset_offset_s: RunTime = 0.0
    duration_s: Window | None = None


class ParamUnit(StrEnum):
    """The units a fault parameter may be given in (what an operator thinks in; the injector converts)."""

    none = ""  # a choice among names
    ratio = "1"  # a gain or a fraction
    quantity = "count"  # how many (e.g. satellites)
    s = "s"
    deg = "deg"
    m = "m"
    mps = "m/s"
    gauss = "gauss"
    by_imu_signal = "deg | deg/s | m/s² (by signal)"  # attitude in deg, rate in deg/s, acceleration in m/s²
    by_imu_signal_per_s = "deg | deg/s | m/s² (by signal) per s"


class FaultParamInfo(BaseModel):
    """One parameter of a catalog entry, as published (`uavsim faults --json`, `GET /api/v1/faults`)."""

    name: str
    unit: ParamUnit
    default: ParamValue
    min: float | None
    max: float | None
    choices: list[str] | None
    type: Literal["choice", "int", "float"]
    description: str


class FaultChannels(BaseModel):
    """The channels/axes a fault may hit, and those it hits by default."""

    allowed: list[str]
    default: list[str]


class FaultInfo(BaseModel):
    """A catalog entry, as published: where it acts, its k(t), d(t), its channels and parameters."""

    id: str
    location: Literal["sensor", "servo"]
    sensor: str | None
    description: str
    reference: str = Field(description="the reference injection (the defaults)")
    formula: str
    applied: str = Field(description="where in the signal path it acts")
    channels: FaultChannels
    params: list[FaultParamInfo]
    default_duration_s: float | None
    links: dict[str, str] = Field(
        default_factory=dict, description="per flight-computer link: what the fault acts on there, or why it cannot"
    )
