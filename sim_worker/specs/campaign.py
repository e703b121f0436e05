"""Campaign specification: faults x phases x magnitudes x repetitions, with baselines (docs/domain.md §6)."""

from typing import Annotated, Literal

from pydantic import BaseModel, Field, model_validator

from sim_worker.specs.common import SPEC_CONFIG, Phase
from sim_worker.specs.critical import CriticalSearch
from sim_worker.specs.faults import ParamValue, RunTime, UniformRange, Window
from sim_worker.specs.mission import BUILTIN_MISSIONS, MissionSpec, Turbulence
from sim_worker.specs.run import ExecutionSpec, check_run_size
from sim_worker.specs.variant import AircraftScales, AircraftVariant

CatalogName = Annotated[str, Field(max_length=100)]
MAX_FAULT_LINES = 1000
MAX_SWEEP_VALUES = 1000  # per swept parameter; the run count is bounded separately (MAX_RUNS_PER_CAMPAIGN)


class CampaignFault(BaseModel):
    """One line of a campaign: a fault (or a random choice of faults) and how to vary it."""

    model_config = SPEC_CONFIG
    id: CatalogName | None = Field(default=None, description="catalog id")
    random_of: list[CatalogName] | None = Field(
        default=None, max_length=64, description="random mode: one of these ids per run"
    )
    channels: list[CatalogName] | Literal["random"] | None = Field(
        default=None, max_length=16, description="channels hit; 'random': one allowed channel drawn per run"
    )
    params: dict[CatalogName, ParamValue] = Field(default_factory=dict, max_length=32)
    sweep: dict[CatalogName, Annotated[list[ParamValue], Field(max_length=MAX_SWEEP_VALUES)]] = Field(
        default_factory=dict,
        max_length=32,
        description="magnitudes: one run per combination of these parameter values",
    )
    phases: list[Phase] | None = Field(default=None, max_length=5, description="overrides the campaign's phases")
    onset_offset_s: RunTime | UniformRange | None = None
    onset_time_s: RunTime | UniformRange | None = Field(default=None, description="absolute onset instead of a phase")
    duration_s: Window | None = None
    critical: CriticalSearch | None = Field(
        default=None,
        description="instead of a sweep: bisect one parameter for the amplitude at which the outcome class changes",
    )

    @model_validator(mode="after")
    def _one_kind(self) -> "CampaignFault":
        if (self.id is None) == (self.random_of is None):
            raise ValueError("give exactly one of id or random_of")
        if self.random_of is not None and len(self.random_of) == 0:
            raise ValueError("random_of must list at least one catalog id")
        if self.critical is not None:
            if self.random_of is not None:
                raise ValueError("critical: searches one fault; give id, not random_of")
            if self.sweep:
                raise ValueError("critical: a line either sweeps or searches; drop sweep or critical")
            if self.critical.param in self.params:
                raise ValueError(f"critical: {self.critical.param} is searched; drop it from params")
        for name, values in self.sweep.items():
            if not values:
                raise ValueError(f"sweep.{name} must list at least one value")
        return self


class WeatherSpec(BaseModel):
    """The day each repetition flies in: wind and turbulence drawn per repetition from the campaign seed.

    A repetition's baseline and its fault runs share the draw, so a fault run differs from its baseline by the
    fault alone. `wind_from_deg` is where the wind blows from (meteorological convention, 0 = from the north).
    """

    model_config = SPEC_CONFIG
    wind_speed_mps: Annotated[float, Field(ge=0.0, le=20.0)] | UniformRange = 0.0
    wind_from_deg: Annotated[float, Field(ge=0.0, le=360.0)] | UniformRange = 0.0
    turbulence: list[Turbulence] = Field(
        default_factory=lambda: list[Turbulence](["none"]),
        min_length=1,
        max_length=4,
        description="one drawn per repetition",
    )

    @model_validator(mode="after")
    def _bounded(self) -> "WeatherSpec":
        if isinstance(self.wind_speed_mps, UniformRange) and not (
            self.wind_speed_mps.min >= 0.0 and self.wind_speed_mps.max <= 20.0
        ):
            raise ValueError("wind_speed_mps: the range must lie within 0..20 m/s")
        if isinstance(self.wind_from_deg, UniformRange) and not (
            self.wind_from_deg.min >= 0.0 and self.wind_from_deg.max <= 360.0
        ):
            raise ValueError("wind_from_deg: the range must lie within 0..360 deg")
        return self


class CampaignSpec(BaseModel):
    """A whole campaign as written in YAML/JSON by an operator or a CI pipeline."""

    model_config = SPEC_CONFIG
    name: Annotated[str, Field(min_length=1, max_length=200)]
    description: Annotated[str, Field(max_length=10_000)] = ""
    aircraft: CatalogName = "coyote"
    variant: AircraftVariant | None = Field(
        default=None,
        description="a fitted aircraft variant its runs fly with (a variant file's content: name, base, scales; "
        "docs/flights.md §11); None: the aircraft as documented",
    )
    mission: str | MissionSpec = "reference"
    seed: Annotated[int, Field(ge=0, lt=2**63)] = 0
    repetitions: Annotated[int, Field(ge=1, le=1000)] = 1
    phases: list[Phase] = Field(default_factory=lambda: [Phase.level, Phase.glide], min_length=1, max_length=5)
    onset_offset_s: RunTime | UniformRange = 10.0
    baselines: bool = True
    sample: Annotated[int, Field(ge=1, le=100_000)] | None = Field(
        default=None,
        description="fly only this many of each repetition's fault runs, drawn from the campaign seed "
        "(a random design over a large fault space); None: all of them",
    )
    weather: WeatherSpec | None = Field(
        default=None, description="wind and turbulence drawn per repetition; None: the mission's own"
    )
    faults: list[CampaignFault] = Field(default_factory=list, max_length=MAX_FAULT_LINES)
    execution: ExecutionSpec = Field(default_factory=ExecutionSpec)
    bench: Annotated[str, Field(pattern=r"^[a-z0-9][a-z0-9_-]{0,62}$")] | None = Field(
        default=None, description="hardware-in-the-loop bench to fly on (queue hil.<bench>); None: software workers"
    )

    @model_validator(mode="after")
    def _known_mission(self) -> "CampaignSpec":
        if isinstance(self.mission, str) and self.mission not in BUILTIN_MISSIONS:
            known = ", ".join(sorted(BUILTIN_MISSIONS))
            raise ValueError(f"mission: unknown mission {self.mission!r} (known: {known})")
        check_run_size(mission=self.mission_spec(), execution=self.execution)
        if self.variant is not None and self.variant.base != self.aircraft:
            raise ValueError(
                f"variant.base: variant {self.variant.variant!r} is of {self.variant.base!r}, "
                f"the campaign flies {self.aircraft!r}"
            )
        if not self.baselines and self.searched_lines():
            raise ValueError("baselines: a critical-amplitude search judges its probes against the baselines")
        return self

    def searched_lines(self) -> list[int]:
        """Indices of the fault lines with a critical-amplitude search."""
        return [i for i, line in enumerate(self.faults) if line.critical is not None]

    def aircraft_scales(self) -> AircraftScales | None:
        """The coefficient scales every run of the campaign flies with (None: the documented model)."""
        return self.variant.scales if self.variant is not None else None

    def mission_spec(self) -> MissionSpec:
        """The mission as a full spec, resolving a built-in name."""
        if isinstance(self.mission, MissionSpec):
            return self.mission
        return BUILTIN_MISSIONS[self.mission]
