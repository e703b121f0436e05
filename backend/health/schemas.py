"""Probe answers."""

from typing import Literal

from pydantic import BaseModel, Field


class Health(BaseModel):
    """The liveness probe's answer: the process serves requests."""

    status: Literal["ok"]


class DependencyCheck(BaseModel):
    """One dependency as the readiness probe found it."""

    ok: bool
    latency_s: float = Field(ge=0, description="how long the check took")
    error: str | None = Field(None, description="why it is not usable, when it is not")


class Readiness(BaseModel):
    """The readiness probe's answer: `ready` only when the database and the broker both answer."""

    status: Literal["ready", "unavailable"]
    database: DependencyCheck
    broker: DependencyCheck
