"""Campaign specification: faults x phases x magnitudes x repetitions, with baselines (docs/domain.md §6)."""

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from sim_worker.specs.common import Phase
from sim_worker.specs.faults import ParamValue, UniformRange
from sim_worker.specs.mission import BUILTIN_MISSIONS, MissionSpec
from sim_worker.specs.run import ExecutionSpec


class CampaignFault(BaseModel):
    """One line of a campaign: a fault (or a random choice of faults) and how to vary it."""

    model_config = ConfigDict(extra="forbid")
    id: str | None = Field(default=None, description="catalog id")
    random_of: list[str] | None = Field(default=None, description="random mode: one of these ids per run")
    channels: list[str] | Literal["random"] | None = Field(
        default=None, description="channels hit; 'random': one allowed channel drawn per run"
    )
    params: dict[str, ParamValue] = Field(default_factory=dict)
    sweep: dict[str, list[ParamValue]] = Field(
        default_factory=dict, description="magnitudes: one run per combination of these parameter values"
    )
    phases: list[Phase] | None = Field(default=None, description="overrides the campaign's phases")
    onset_offset_s: Annotated[float, Field(ge=0.0)] | UniformRange | None = None
    onset_time_s: Annotated[float, Field(ge=0.0)] | UniformRange | None = Field(
        default=None, description="absolute onset instead of a phase"
    )
    duration_s: Annotated[float, Field(gt=0.0)] | None = None

    @model_validator(mode="after")
    def _one_kind(self) -> "CampaignFault":
        if (self.id is None) == (self.random_of is None):
            raise ValueError("give exactly one of id or random_of")
        if self.random_of is not None and len(self.random_of) == 0:
            raise ValueError("random_of must list at least one catalog id")
        for name, values in self.sweep.items():
            if not values:
                raise ValueError(f"sweep.{name} must list at least one value")
        return self


class CampaignSpec(BaseModel):
    """A whole campaign as written in YAML/JSON by an operator or a CI pipeline."""

    model_config = ConfigDict(extra="forbid")
    name: Annotated[str, Field(min_length=1, max_length=200)]
    description: str = ""
    aircraft: str = "coyote"
    mission: str | MissionSpec = "reference"
    seed: Annotated[int, Field(ge=0, lt=2**63)] = 0
    repetitions: Annotated[int, Field(ge=1, le=1000)] = 1
    phases: list[Phase] = Field(default_factory=lambda: [Phase.level, Phase.glide], min_length=1)
    onset_offset_s: Annotated[float, Field(ge=0.0)] | UniformRange = 10.0
    baselines: bool = True
    faults: list[CampaignFault] = Field(default_factory=list)
    execution: ExecutionSpec = Field(default_factory=ExecutionSpec)
    bench: Annotated[str, Field(pattern=r"^[a-z0-9][a-z0-9_-]{0,62}$")] | None = Field(
        default=None, description="hardware-in-the-loop bench to fly on (queue hil.<bench>); None: software workers"
    )

    @model_validator(mode="after")
    def _known_mission(self) -> "CampaignSpec":
        if isinstance(self.mission, str) and self.mission not in BUILTIN_MISSIONS:
            known = ", ".join(sorted(BUILTIN_MISSIONS))
            raise ValueError(f"mission: unknown mission {self.mission!r} (known: {known})")
        return self

    def mission_spec(self) -> MissionSpec:
        """The mission as a full spec, resolving a built-in name."""
        if isinstance(self.mission, MissionSpec):
            return self.mission
        return BUILTIN_MISSIONS[self.mission]
