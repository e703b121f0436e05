"""What a run produces besides its time series: events, metrics, outcome."""

from typing import Any

from pydantic import BaseModel, ConfigDict, Field

from sim_worker.specs.common import Outcome


class Event(BaseModel):
    """Something that happened at a time: a phase change, a fault onset/end, a mode change."""

    model_config = ConfigDict(extra="forbid")
    t_s: float
    kind: str  # phase | fault_onset | fault_end | mode | detection | end
    name: str  # new phase / fault id / new mode / end reason
    reason: str = ""
    data: dict[str, Any] = Field(default_factory=dict)


class Metrics(BaseModel):
    """Figures behind an outcome (SPEC §8). Distances in m, angles in rad, times in s."""

    model_config = ConfigDict(extra="forbid")
    miss_distance_m: float | None = None
    impact: bool = False
    flight_time_s: float = 0.0
    altitude_lost_m: float | None = None
    distance_after_fault_m: float | None = None
    peak_roll_dev_rad: float | None = None
    peak_pitch_dev_rad: float | None = None
    peak_yaw_dev_rad: float | None = None
    surface_dev_rms_rad: float | None = None  # worst servo's RMS difference from the baseline
    peak_rate_radps: float = 0.0
    max_abs_roll_rad: float = 0.0
    max_abs_pitch_rad: float = 0.0
    detection_time_s: float | None = None
    mode_changes: int = 0
    end_reason: str = ""


class RunSummary(BaseModel):
    """One row of `summary.json`."""

    model_config = ConfigDict(extra="forbid")
    id: str
    fault: dict[str, Any] | None  # None for a baseline; else id, location, channel, params
    phase: str | None
    seed: int
    repetition: int = 0
    baseline_id: str | None = None
    outcome: Outcome
    metrics: Metrics
    events: list[Event] = Field(default_factory=list)
    error: str | None = None
    wall_time_s: float = 0.0
    timeseries: str | None = None  # file name of the run's Parquet, relative to the campaign folder
