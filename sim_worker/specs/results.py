"""What a run produces besides its time series: events, metrics, outcome."""

from enum import StrEnum
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from sim_worker.specs.common import Outcome
from sim_worker.specs.diagnosis import Diagnosis


class EndReason(StrEnum):
    """Why a flight ended."""

    impact = "impact"  # the aircraft reached the ground
    timeout = "timeout"  # the mission's time limit
    cancelled = "cancelled"  # the run was cancelled while flying
    link_lost = "link_lost"  # an external flight computer went silent (hardware in the loop)


class EventKind(StrEnum):
    """What an event records. The first group comes from the flight, the last from the platform."""

    phase = "phase"  # a new mission phase (name: the phase)
    fault_onset = "fault_onset"  # a fault became active (name: the fault id)
    fault_end = "fault_end"  # a fault window ended
    mode = "mode"  # a flight-computer mode change (name: the new mode)
    detection = "detection"  # a monitor judged a sensor invalid or valid again (name: e.g. imu_invalid)
    link = "link"  # the external flight computer's link (name: e.g. link_lost)
    fc_text = "fc_text"  # a text the external flight computer sent (STATUSTEXT)
    fc_mode = "fc_mode"  # ... its own mode name (e.g. ArduPlane's AUTO)
    fc_arming = "fc_arming"  # ... armed or disarmed
    fc_ekf = "fc_ekf"  # ... its navigation filter's status flags changed
    fc_mission = "fc_mission"  # ... the mission item it flies changed
    fc_param = "fc_param"  # ... a parameter the bench set for the run's faults (SIM_*)
    fc_launch = "fc_launch"  # the bench's launcher stage (tube stroke) for an external flight computer
    diagnosis = "diagnosis"  # the damage analysis's online detector saw a fault (docs/diagnosis.md)
    end = "end"  # the end of the flight (name: the end reason)
    retry = "retry"  # platform: the run was queued again (its worker was lost)
    cancel = "cancel"  # platform: the run was cancelled
    error = "error"  # platform: the run was failed by the platform (name: failed)


class Detection(StrEnum):
    """What a flight computer's monitor judged (the name of a `detection` event; its reason says why)."""

    gps_invalid = "gps_invalid"
    gps_valid = "gps_valid"
    imu_invalid = "imu_invalid"  # IMU data lost or implausible (dead outputs, jumps the gyros do not see)
    imu_diverged = "imu_diverged"  # the attitude source diverges from its cross-checks
    imu_valid = "imu_valid"


# Detections that report a fault (the assessment's time to detection counts from the onset to the first).
FAULT_DETECTIONS: frozenset[str] = frozenset({Detection.gps_invalid, Detection.imu_invalid, Detection.imu_diverged})

# Events the platform adds around a flight; a stored run's flight events are the others.
PLATFORM_EVENT_KINDS: frozenset[EventKind] = frozenset({EventKind.retry, EventKind.cancel, EventKind.error})


class Event(BaseModel):
    """Something that happened at a time: a phase change, a fault onset/end, a mode change."""

    model_config = ConfigDict(extra="forbid")
    t_s: float
    kind: EventKind
    name: str  # new phase / fault id / new mode / end reason
    reason: str = ""
    data: dict[str, Any] = Field(default_factory=dict)


class Metrics(BaseModel):
    """Figures behind an outcome (docs/domain.md §8). Distances in m, angles in rad, times in s."""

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
    end_reason: EndReason | Literal[""] = ""  # "" for a run that was never assessed


class LimitCheck(BaseModel):
    """One platform figure against the airframe's limit (docs/aircraft.md §8)."""

    model_config = ConfigDict(extra="forbid")
    name: str
    value: float
    limit: float
    unit: str
    exceeded: bool


class MissionEffect(BaseModel):
    """What the fault did to the mission (docs/analysis.md, "Damage effect")."""

    model_config = ConfigDict(extra="forbid")
    miss_distance_m: float
    target_reached: bool = Field(description="impact within the mission's strike radius")
    altitude_lost_m: float | None = None
    time_to_impact_s: float | None = Field(default=None, description="from the onset to the impact")
    assessed_at_s: float | None = Field(default=None, description="when reachability was judged")
    assessed_at: Literal["detection", "onset"] | None = None
    glide_range_m: float | None = Field(default=None, description="still-air best-glide range left then")
    target_distance_m: float | None = Field(default=None, description="to the target then")
    target_reachable: bool | None = Field(default=None, description="the glide range covers the target then")


class PlatformEffect(BaseModel):
    """What the flight did to the airframe from the onset on (the whole flight for a baseline)."""

    model_config = ConfigDict(extra="forbid")
    peak_load_factor_g: float
    min_load_factor_g: float
    peak_dynamic_pressure_pa: float
    peak_airspeed_mps: float
    overspeed_time_s: float
    stall_time_s: float
    surface_saturation_time_s: float
    battery_used_norm: float = Field(description="state-of-charge used over the whole flight")
    impact_speed_mps: float | None = None
    impact_flight_path_rad: float | None = Field(default=None, description="at impact; negative: descending")


class DamageEffect(BaseModel):
    """The damage effect of a run beside its outcome class (`sim_worker.analysis.damage`)."""

    model_config = ConfigDict(extra="forbid")
    mission: MissionEffect
    platform: PlatformEffect
    baseline_platform: PlatformEffect | None = Field(default=None, description="the baseline over the same stretch")
    limits: list[LimitCheck] = Field(default_factory=list)


class RunAnalysis(BaseModel):
    """What the pipeline's analysis step found in one run beyond its outcome class (`sim_worker.pipeline.analyse`)."""

    model_config = ConfigDict(extra="forbid")
    diagnosis: Diagnosis | None = Field(default=None, description="the damage analysis's judgement (docs/diagnosis.md)")
    signature: list[str] | None = Field(
        default=None,
        description="observables that differ from the baseline beyond their noise after the onset (scoring only; "
        "None without a baseline or a fault)",
    )
    damage: DamageEffect | None = Field(default=None, description="mission and platform effect against limits")
    error: str | None = Field(default=None, description="why the analysis could not judge the run (the run stands)")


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
    diagnosis: Diagnosis | None = None  # the damage analysis's judgement (docs/diagnosis.md)
    signature: list[str] | None = None  # observables that differ from the baseline beyond noise (scoring)
    damage: DamageEffect | None = None  # mission and platform effect against the airframe's limits
