"""The judgement of a run by the damage analysis (docs/diagnosis.md §4): one format for both layers.

Where the fault is (component, mode, channel), when it was seen, how sure the analysis is, what decided it,
how it will develop and where the aircraft will come down. Defined once; the CLI's `--json`, `summary.json`
and the API all carry this model.
"""

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

Component = Literal["gps", "imu", "airspeed", "baro", "mag", "servo", "none"]


class EvidenceItem(BaseModel):
    """One feature that decided, against its fault-free level."""

    model_config = ConfigDict(extra="forbid")
    feature: str
    value: float
    unit: str = ""
    reference: float | None = Field(default=None, description="fault-free level (threshold) it is compared with")
    ratio: float | None = Field(default=None, description="value / reference")
    text: str = ""


class Candidate(BaseModel):
    """A possible cause of what is seen, with the evidence for and against it."""

    model_config = ConfigDict(extra="forbid")
    component: Component
    mode: str
    channel: str = ""
    score: float = Field(ge=0.0, le=1.0)
    evidence_for: list[str] = Field(default_factory=list)
    evidence_against: list[str] = Field(default_factory=list)


class Trend(BaseModel):
    """How a developing fault grows: rate with a 95 % interval and the time until it crosses a limit."""

    model_config = ConfigDict(extra="forbid")
    quantity: str
    unit: str
    value: float = Field(description="the quantity at the end of the fit")
    rate_per_s: float
    rate_ci95: tuple[float, float]
    limit: float
    time_to_limit_s: float | None = Field(default=None, description="from the end of the fit; None: never")
    fit_start_s: float
    fit_end_s: float


class Prediction(BaseModel):
    """Where and when the aircraft will come down, from its state at `made_at_s`."""

    model_config = ConfigDict(extra="forbid")
    made_at_s: float
    impact_time_s: float
    impact_north_m: float
    impact_east_m: float
    miss_distance_m: float = Field(description="predicted impact point to the target")
    target_reachable: bool
    glide_range_m: float = Field(description="still-air glide distance left at made_at_s")
    basis: str = ""


class Layers(BaseModel):
    """What each layer said on its own."""

    model_config = ConfigDict(extra="forbid")
    rules: str | None = None
    classifier: str | None = None
    agree: bool | None = None


class Diagnosis(BaseModel):
    """The analysis's judgement of one log."""

    model_config = ConfigDict(extra="forbid")
    detected: bool
    detection_time_s: float | None = None
    component: Component = "none"
    mode: str | None = Field(default=None, description="catalog id of the judged fault mode")
    channel: str | None = Field(default=None, description="servo channel(s) / IMU axis(es) / GPS field, comma-joined")
    signal: str | None = Field(default=None, description="IMU faults: attitude | rate | accel")
    probabilities: dict[str, float] = Field(default_factory=dict, description="mode -> probability")
    evidence: list[EvidenceItem] = Field(default_factory=list)
    summary: str = ""
    candidates: list[Candidate] = Field(default_factory=list)
    trend: Trend | None = None
    prediction: Prediction | None = None
    layers: Layers = Field(default_factory=Layers)
    diagnoser: str = ""
