"""Run specification: aircraft + mission + fault schedule + seed (+ how to execute)."""

from typing import Annotated, Literal

from pydantic import BaseModel, Field, model_validator

from sim_worker.specs.common import MAX_RUN_TICKS, SPEC_CONFIG
from sim_worker.specs.faults import ResolvedFault
from sim_worker.specs.mission import MissionSpec
from sim_worker.specs.variant import AircraftScales


class ExecutionSpec(BaseModel):
    """Rates and pacing. The FDM rate must be a multiple of the flight-computer and recording rates."""

    model_config = SPEC_CONFIG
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


def check_run_size(*, mission: MissionSpec, execution: ExecutionSpec) -> None:
    """Refuse a run whose buffers (duration x flight-computer or recording rate) exceed MAX_RUN_TICKS."""
    rate = max(execution.fc_rate_hz, execution.record_rate_hz)
    ticks = mission.max_duration_s * rate
    if ticks > MAX_RUN_TICKS:
        raise ValueError(
            f"mission.max_duration_s: {mission.max_duration_s:g} s at {rate:g} Hz is {ticks:,.0f} ticks, "
            f"more than the {MAX_RUN_TICKS:,} a run may hold (shorten the mission or lower the rates)"
        )


class RunSpec(BaseModel):
    """Everything a run needs to be reproduced bit for bit."""

    model_config = SPEC_CONFIG
    id: Annotated[str, Field(max_length=200)] = "run"
    aircraft: Annotated[str, Field(max_length=100)] = "coyote"
    # a fitted variant's coefficient scales (specs/variant.py); None = the aircraft as documented
    aircraft_scales: AircraftScales | None = None
    mission: MissionSpec = Field(default_factory=MissionSpec)
    faults: list[ResolvedFault] = Field(default_factory=list, max_length=64)
    seed: Annotated[int, Field(ge=0, lt=2**63)] = 0
    execution: ExecutionSpec = Field(default_factory=ExecutionSpec)
    flight_computer: Literal["builtin"] = "builtin"

    @model_validator(mode="after")
    def _bounded_size(self) -> "RunSpec":
        check_run_size(mission=self.mission, execution=self.execution)
        return self
