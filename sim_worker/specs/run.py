"""Run specification: aircraft + mission + fault schedule + seed (+ how to execute)."""

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from sim_worker.specs.faults import ResolvedFault
from sim_worker.specs.mission import MissionSpec


class ExecutionSpec(BaseModel):
    """Rates and pacing. The FDM rate must be a multiple of the flight-computer and recording rates."""

    model_config = ConfigDict(extra="forbid")
    fdm_rate_hz: Annotated[float, Field(ge=120.0, le=1000.0)] = 150.0
    fc_rate_hz: Annotated[float, Field(ge=10.0, le=500.0)] = 50.0
    record_rate_hz: Annotated[float, Field(ge=1.0, le=500.0)] = 50.0
    pacing: Literal["fast", "realtime"] = "fast"

    @model_validator(mode="after")
    def _integer_ratios(self) -> "ExecutionSpec":
        for name in ("fc_rate_hz", "record_rate_hz"):
            ratio = self.fdm_rate_hz / getattr(self, name)
            if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
                raise ValueError(f"{name} must divide fdm_rate_hz ({self.fdm_rate_hz:g}) into whole steps")
        return self


class RunSpec(BaseModel):
    """Everything a run needs to be reproduced bit for bit."""

    model_config = ConfigDict(extra="forbid")
    id: str = "run"
    aircraft: str = "coyote"
    mission: MissionSpec = Field(default_factory=MissionSpec)
    faults: list[ResolvedFault] = Field(default_factory=list)
    seed: Annotated[int, Field(ge=0, lt=2**63)] = 0
    execution: ExecutionSpec = Field(default_factory=ExecutionSpec)
    flight_computer: Literal["builtin"] = "builtin"
