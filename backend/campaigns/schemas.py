"""Campaign bodies."""

from datetime import datetime
from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field


class Progress(BaseModel):
    """Run counts by status, plus outcome counts."""

    total: int = 0
    pending: int = 0
    queued: int = 0
    running: int = 0
    completed: int = 0
    failed: int = 0
    cancelled: int = 0
    done: int = 0
    outcomes: dict[str, int] = {}


class CampaignOut(BaseModel):
    """A campaign with its progress, as in lists (no description, no spec: GET /campaigns/{id} has them)."""

    model_config = ConfigDict(from_attributes=True)
    id: int
    name: str
    queue: str
    status: str
    n_runs: int
    created_at: datetime
    started_at: datetime | None
    finished_at: datetime | None
    cancel_reason: str | None
    cloned_from_id: int | None
    progress: Progress = Progress()


class CampaignDetail(CampaignOut):
    """A campaign with its description and spec."""

    description: str
    spec: dict[str, Any]


class CampaignPage(BaseModel):
    """A page of campaigns."""

    items: list[CampaignOut]
    total: int
    offset: int
    limit: int


class CancelBody(BaseModel):
    """Why a campaign is cancelled."""

    model_config = ConfigDict(extra="forbid")
    reason: Annotated[str, Field(max_length=500)] = "cancelled by user"
