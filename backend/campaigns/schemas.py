"""Campaign bodies."""

from datetime import datetime
from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field, computed_field

from backend.campaigns.models import FINAL_CAMPAIGN, CampaignStatus
from backend.runs.models import RunStatus
from backend.runs.schemas import StoredMetrics
from sim_worker.specs.campaign import CampaignSpec
from sim_worker.specs.common import Outcome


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
    status: CampaignStatus
    n_runs: int
    created_at: datetime
    started_at: datetime | None
    finished_at: datetime | None
    cancel_reason: str | None
    cloned_from_id: int | None
    progress: Progress = Progress()

    @computed_field  # type: ignore[prop-decorator]
    @property
    def ended(self) -> bool:
        """The campaign is in a final status (completed, failed, cancelled): nothing will change any more."""
        return self.status in FINAL_CAMPAIGN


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


class SpecCheck(BaseModel):
    """A campaign spec that passed validation, as the platform reads it (defaults filled)."""

    valid: bool
    spec: CampaignSpec


class FigureRange(BaseModel):
    """A metric over the runs of a matrix cell."""

    min: float
    max: float
    mean: float


class CellRun(BaseModel):
    """A run of a matrix cell."""

    run_id: int
    status: RunStatus
    outcome: Outcome | None
    params: dict[str, Any] | None


class MatrixCell(BaseModel):
    """One fault x phase cell: the worst outcome so far, the outcome counts, its first runs, the figures."""

    outcome: Outcome | None
    outcomes: dict[str, int]
    n_runs: int = Field(description="runs of the cell")
    n_done: int = Field(description="runs of the cell with an outcome (judged, or failed)")
    runs: list[CellRun] = Field(
        description="the cell's first runs by id, `cell_runs` of them at most; "
        "GET /runs?campaign_id=&fault_id=&phase= pages through all"
    )
    figures: dict[str, FigureRange]


class BaselineRun(BaseModel):
    """A baseline run of the campaign."""

    run_id: int
    key: str
    status: RunStatus
    outcome: Outcome | None
    metrics: StoredMetrics


class SensitivityCurveOut(BaseModel):
    """A swept fault's effect against its amplitude in one phase (docs/reports.md, sensitivity curves)."""

    fault: str
    param: str
    phase: str
    amplitude: list[float] = Field(description="the swept values, ascending, in the parameter's catalog unit")
    runs: list[int] = Field(description="judged runs per amplitude")
    worse_than_nominal: list[float] = Field(description="share of those runs judged worse than nominal")
    miss_distance_m: list[float | None] = Field(description="median miss distance per amplitude")


class CampaignReport(BaseModel):
    """The fault x phase -> outcome matrix of a campaign, with the figures behind every cell."""

    campaign_id: int
    name: str
    status: CampaignStatus
    progress: Progress
    faults: list[str] = Field(description="matrix rows, by fault id")
    phases: list[str] = Field(description="matrix columns, in flight order")
    matrix: dict[str, dict[str, Outcome | None]]
    cells: dict[str, dict[str, MatrixCell]]
    n_baselines: int = Field(description="baseline runs of the campaign")
    baselines: list[BaselineRun] = Field(
        description="the first `baseline_runs` baselines by id; "
        "GET /runs?campaign_id=&fault_id=baseline pages through all"
    )
    curves: list[SensitivityCurveOut] = Field(
        default_factory=list, description="one per fault, swept parameter and phase with three amplitudes or more"
    )
