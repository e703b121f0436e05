"""The live stream's messages: what workers send (`POST /ingest/runs/{id}/live`) and viewers receive
(`WS /ws/runs/{id}`), as one discriminated union on `type`. Published in the OpenAPI document through the
ingest endpoint's body, so the UI's types are generated like every other."""

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, TypeAdapter

from backend.runs.models import FinalRunStatus, RunStatus
from sim_worker.specs.common import Outcome
from sim_worker.specs.results import EventKind
from sim_worker.specs.telemetry import TelemetryFrame


class LiveHello(BaseModel):
    """The first message a viewer gets: the run's status when it joined."""

    type: Literal["hello"]
    run_id: int
    status: RunStatus


class LiveStart(BaseModel):
    """An attempt of the run starts flying (a retried run starts again: its time restarts)."""

    model_config = ConfigDict(extra="forbid")
    type: Literal["start"]
    run_id: int
    sent_at: float = Field(description="worker's wall clock (Unix seconds); identifies the attempt")


class LiveFrame(TelemetryFrame):
    """A telemetry frame of a running run."""

    type: Literal["frame"]
    run_id: int  # type: ignore[assignment]  # the run's database id here, not the spec's id
    sent_at: float


class LiveEvent(BaseModel):
    """A run event, as it happens (phase and mode changes at once, the others when the flight ends)."""

    model_config = ConfigDict(extra="forbid")
    type: Literal["event"]
    run_id: int
    t_s: float
    kind: EventKind
    name: str
    reason: str = ""
    data: dict[str, Any] = Field(default_factory=dict)
    sent_at: float


class LiveEnd(BaseModel):
    """The run ended (`superseded`: the run was given to another worker meanwhile)."""

    model_config = ConfigDict(extra="forbid")
    type: Literal["end"]
    run_id: int
    status: FinalRunStatus | Literal["superseded"]
    outcome: Outcome | None = None
    sent_at: float | None = None


LiveMessage = Annotated[LiveStart | LiveFrame | LiveEvent | LiveEnd, Field(discriminator="type")]
# what a viewer receives on `WS /ws/runs/{id}`: the hello, then the worker's messages
LiveViewerMessage = Annotated[LiveHello | LiveStart | LiveFrame | LiveEvent | LiveEnd, Field(discriminator="type")]


def viewer_message_schemas() -> dict[str, Any]:
    """JSON schemas of the WebSocket's messages, for the OpenAPI document's components (FastAPI documents no
    WebSocket): `LiveViewerMessage` and every message it is one of."""
    schema = TypeAdapter(LiveViewerMessage).json_schema(ref_template="#/components/schemas/{model}")
    defs: dict[str, Any] = schema.pop("$defs", {})
    return {**defs, "LiveViewerMessage": schema}
