"""Run bodies."""

from datetime import datetime
from enum import StrEnum
from typing import Annotated, Any

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field

from backend.core.bigint import Int64Str
from backend.runs.models import RunStatus
from sim_worker.specs.common import Outcome
from sim_worker.specs.diagnosis import Diagnosis
from sim_worker.specs.results import EndReason, EventKind, Metrics

# A run's stored metrics: null until it is assessed (runs stored before this read {} for that).
StoredMetrics = Annotated[Metrics | None, BeforeValidator(lambda v: v or None)]


class EventOut(BaseModel):
    """A run event."""

    model_config = ConfigDict(from_attributes=True)
    t_s: float
    kind: EventKind
    name: str
    reason: str
    data: dict[str, Any]


class RunOut(BaseModel):
    """A run in lists."""

    model_config = ConfigDict(from_attributes=True)
    id: int
    campaign_id: int
    key: str
    is_baseline: bool
    baseline_run_id: int | None
    fault_id: str | None
    fault: dict[str, Any] | None
    phase: str | None
    repetition: int
    seed: Int64Str
    status: RunStatus
    attempt: int
    worker_name: str | None
    queued_at: datetime | None
    started_at: datetime | None
    finished_at: datetime | None
    wall_time_s: float | None
    end_reason: EndReason | None
    error: str | None
    n_samples: int
    outcome: Outcome | None
    metrics: StoredMetrics


class RunDetail(RunOut):
    """A run with its spec and events."""

    spec: dict[str, Any]
    events: list[EventOut]
    channels: list[str]
    extra: dict[str, Any] | None = None
    tlog_bytes: int | None = None


class RunSort(StrEnum):
    """Columns a run list sorts on (`outcome` in severity order, best first; runs without a value last)."""

    id = "id"
    campaign_id = "campaign_id"
    key = "key"
    fault_id = "fault_id"
    phase = "phase"
    repetition = "repetition"
    status = "status"
    outcome = "outcome"
    wall_time_s = "wall_time_s"
    miss_distance_m = "miss_distance_m"
    started_at = "started_at"


class SortOrder(StrEnum):
    """Ascending or descending."""

    asc = "asc"
    desc = "desc"


class RunPage(BaseModel):
    """A page of runs."""

    items: list[RunOut]
    total: int
    offset: int
    limit: int


class SeriesOut(BaseModel):
    """One channel of a time-series response (its own time base when decimated)."""

    t_s: list[float]
    values: list[float | None]


class _TimeseriesHead(BaseModel):
    """What a run's time-series document says of itself, in either form."""

    run_id: int
    method: str
    max_points: int | None
    n_total: int
    t0: float | None
    t1: float | None


class TimeseriesOut(_TimeseriesHead):
    """Selected channels of a run, full resolution or decimated."""

    channels: dict[str, SeriesOut]


class PackedArray(BaseModel):
    """An array as integer steps: value i is `(k_i * mul) / div` in float64, bit for bit the JSON form's value, with
    `k` the running sum of `dk`; or, where no step holds every value exactly (`dk` null), the values `v` as is."""

    dk: list[int] | None
    mul: float
    div: float
    v: list[float | None] | None


class PackedSeries(BaseModel):
    """One channel of a packed time-series response."""

    t_s: PackedArray
    values: PackedArray


class TimeseriesPacked(_TimeseriesHead):
    """`TimeseriesOut` with each array packed as integer steps (`PackedArray`): the same values, fewer bytes."""

    channels: dict[str, PackedSeries]


class ReportEvent(BaseModel):
    """An event as a run report lists it."""

    t_s: float
    kind: EventKind
    name: str
    reason: str


class ChannelStats(BaseModel):
    """A stored channel: its length and range."""

    channel: str
    n: int
    min: float | None
    max: float | None


class BaselineFigures(BaseModel):
    """The baseline a run was judged against."""

    run_id: int
    outcome: Outcome | None
    metrics: StoredMetrics


class RunReport(BaseModel):
    """A run's damage report: identity, fault, outcome, metrics, the baseline's figures, events, channels."""

    run_id: int
    campaign_id: int
    key: str
    fault: dict[str, Any] | None
    phase: str | None
    seed: Int64Str
    repetition: int
    outcome: Outcome | None
    metrics: StoredMetrics
    status: RunStatus
    error: str | None
    end_reason: EndReason | None
    wall_time_s: float | None
    baseline: BaselineFigures | None
    events: list[ReportEvent]
    channels: list[ChannelStats]


class RunDiagnosis(BaseModel):
    """A run's damage analysis as the worker stored it (docs/diagnosis.md, "In the service")."""

    run_id: int
    is_baseline: bool
    fault_id: str | None = Field(description="the catalog id the campaign injected (truth, for the reader)")
    onset_s: float | None = Field(description="when the injected fault became active (truth), None for a baseline")
    diagnosis: Diagnosis | None = Field(description="the judgement, made from the run's observables alone")
    signature: list[str] | None = Field(
        description="observables that differ from the paired baseline beyond their noise after the onset "
        "(scoring only; None for a baseline or an unpaired run)"
    )
    error: str | None = Field(description="why the analysis could not judge the run (its outcome stands)")


class DelayFigures(BaseModel):
    """Detection delay after the onset over the detected runs with a signature, seconds."""

    p50: float | None
    p90: float | None
    mean: float | None


class ImpactFigures(BaseModel):
    """Impact-point prediction error after GPS faults, as a fraction of the distance flown after the onset."""

    p50: float | None
    p90: float | None
    runs: int


class ModeScore(BaseModel):
    """The scores of one true fault mode over its runs with a signature (fractions)."""

    runs: int
    recall: float
    channel_accuracy: float
    detected: float


class MisjudgedRun(BaseModel):
    """A run with a signature whose mode or channel was judged wrong (or not at all)."""

    id: str = Field(description="the run's id")
    mode: str
    judged_mode: str | None
    judged_channel: str | None
    delay_s: float | None


class CampaignDiagnosis(BaseModel):
    """A campaign's diagnosis scores from its runs' stored judgements (the rules of `uavsim diagnose evaluate`)."""

    campaign_id: int
    campaign: str = Field(description="the campaign's name")
    diagnoser: str = Field(description="the diagnoser(s) that judged the runs, comma-joined")
    not_analysed: int = Field(description="runs without a stored judgement yet (not finished, failed, analysis error)")
    runs: int = Field(description="runs scored: baselines + fault runs")
    fault_runs: int
    with_signature: int
    without_signature: int = Field(description="fault runs whose observables never left the baseline's: misses")
    without_signature_runs: list[str]
    fault_never_active: int
    detected: int
    component_accuracy: float | None = Field(description="fraction of the runs with a signature")
    mode_accuracy: float | None
    channel_accuracy: float | None
    detection_delay_s: DelayFigures
    false_alarms: int = Field(description="baselines with a detection")
    early_alarms: int = Field(description="fault runs detected before their onset (not counted as detected)")
    fault_free_hours: float
    rules_classifier_agreement: float | None
    impact_error_frac: ImpactFigures
    confusion_mode: dict[str, dict[str, int]] = Field(description="true mode -> judged mode ('none') -> runs")
    confusion_component: dict[str, dict[str, int]] = Field(description="true component -> judged -> runs")
    per_mode: dict[str, ModeScore]
    errors: list[MisjudgedRun]
