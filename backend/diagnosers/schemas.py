"""Diagnoser bodies (docs/api.md, "Diagnosers")."""

from datetime import datetime
from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field, field_validator

from backend.diagnosers.models import DiagnoserStatus, EvaluationStatus

MAX_ID = 2**31 - 1
# How many campaigns one training may draw on; with UAVSIM_MAX_CAMPAIGN_RUNS per campaign this bounds a job.
MAX_TRAINING_CAMPAIGNS = 20
# Completed runs one training (or fault runs one evaluation) may read: about an hour of a worker's time.
MAX_TRAINING_RUNS = 2000
CampaignId = Annotated[int, Field(ge=1, le=MAX_ID)]


class TrainBody(BaseModel):
    """What to train a diagnoser from."""

    model_config = ConfigDict(extra="forbid")
    name: Annotated[str, Field(min_length=1, max_length=200, pattern=r"^[^\x00-\x1f\x7f]+$")]
    campaign_ids: Annotated[
        list[CampaignId],
        Field(
            min_length=1,
            max_length=MAX_TRAINING_CAMPAIGNS,
            description="finished campaigns with fault runs, each once",
            json_schema_extra={"uniqueItems": True},
        ),
    ]

    @field_validator("campaign_ids")
    @classmethod
    def _distinct(cls, ids: list[int]) -> list[int]:
        if len(set(ids)) != len(ids):
            raise ValueError("a campaign is listed twice")
        return ids


class EvaluateBody(BaseModel):
    """The campaign to evaluate a diagnoser on."""

    model_config = ConfigDict(extra="forbid")
    campaign_id: CampaignId


class EvaluationState(BaseModel):
    """The diagnoser's latest evaluation job."""

    status: EvaluationStatus
    campaign_id: int
    progress: float = Field(ge=0, le=1)
    error: str | None


class DiagnoserOut(BaseModel):
    """A diagnoser: id 0 is the built-in one shipped with the package (read-only, no database row)."""

    id: int
    name: str
    builtin: bool
    status: DiagnoserStatus
    progress: float = Field(ge=0, le=1, description="of the training, 0..1")
    stage: str = Field(description="what the training is doing now")
    error: str | None
    sha256: str | None
    size_bytes: int | None
    version: str | None = Field(description="the diagnoser file format")
    features: list[str] = Field(description="the segment features the classifier reads, in order")
    campaign_ids: list[int] = Field(description="the platform campaigns it was trained on (none: built-in)")
    training: dict[str, Any] = Field(description="the core's account of the training: counts per mode, hours")
    evaluations: dict[str, dict[str, Any]] = Field(
        description="campaign id -> accuracies, delays, false alarms, confusion (docs/diagnosis.md §5)"
    )
    evaluation: EvaluationState | None
    is_default: bool = Field(description="the one new runs are analysed with")
    created_by_id: int | None
    created_at: datetime | None
    finished_at: datetime | None


class DiagnoserList(BaseModel):
    """Every diagnoser: the built-in first, then the trained ones, newest first."""

    items: list[DiagnoserOut]
    total: int
    offset: int
    limit: int
