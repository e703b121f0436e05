"""The observables: what a ground station or a flight log really has, and nothing else (docs/diagnosis.md §1).

The analysis never sees the simulator's true state. `Observables` is the only input of the feature code; it
is built from a closed list of channel names (`OBSERVABLES`) and refuses any other column, so a truth column
(`roll_rad`, `alt_m`, `fault_active`, ...) cannot reach a judgement by accident. Fault onset/end events are
simulator knowledge too and are dropped; the flight computer's own phase, mode and detection events are kept
(a real computer reports them over its telemetry link).

Servo positions are an observable only where the bench measures them: `servo_positions_measured` says so,
and simulated positions are quantised to the bench's position-feedback resolution (a real potentiometer/ADC
chain does not report the actuator model's exact state).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from enum import StrEnum
from typing import TYPE_CHECKING

import numpy as np
from pydantic import BaseModel, ConfigDict

from sim_worker.engine.columns import SERVO_NAMES
from sim_worker.sensors.config import SensorConfig
from sim_worker.sensors.mag import earth_field_ned
from sim_worker.specs.results import Event

if TYPE_CHECKING:
    from sim_worker.engine.result import RunResult
    from sim_worker.sensors.config import SensorConfig
    from sim_worker.specs.mission import MissionSpec


class Group(StrEnum):
    """Where an observable comes from."""

    imu = "imu"  # AHRS attitude, gyro rates, accelerometer specific force (body FRD)
    mag = "mag"  # magnetometer (body FRD)
    gps = "gps"  # GNSS receiver output
    air = "air"  # pitot-static: differential pressure
    baro = "baro"  # barometric altitude
    fc = "fc"  # what the flight computer reports: phase, mode, estimates, targets
    command = "command"  # the flight computer's servo/throttle commands
    position = "position"  # measured servo positions (only where the bench measures them)


class ObservableDef(BaseModel):
    """One observable channel: name (SI unit in the name), unit, group, nominal rate and meaning."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    name: str
    unit: str
    group: Group
    rate_hz: float
    description: str
    required: bool = True  # False: a log may lack it (HIL links, imported flights); features skip it


def _d(name: str, unit: str, group: Group, rate: float, text: str, required: bool = True) -> ObservableDef:
    return ObservableDef(name=name, unit=unit, group=group, rate_hz=rate, description=text, required=required)


_SURF = tuple(n for n in SERVO_NAMES if n.endswith("_rad"))

OBSERVABLES: tuple[ObservableDef, ...] = (
    _d("t_s", "s", Group.fc, 50.0, "time since launch"),
    _d("imu_roll_rad", "rad", Group.imu, 50.0, "AHRS roll"),
    _d("imu_pitch_rad", "rad", Group.imu, 50.0, "AHRS pitch"),
    _d("imu_yaw_rad", "rad", Group.imu, 50.0, "AHRS heading, [0, 2pi)"),
    _d("imu_p_radps", "rad/s", Group.imu, 50.0, "gyro, body x"),
    _d("imu_q_radps", "rad/s", Group.imu, 50.0, "gyro, body y"),
    _d("imu_r_radps", "rad/s", Group.imu, 50.0, "gyro, body z"),
    _d("imu_ax_mps2", "m/s^2", Group.imu, 50.0, "specific force, body x"),
    _d("imu_ay_mps2", "m/s^2", Group.imu, 50.0, "specific force, body y"),
    _d("imu_az_mps2", "m/s^2", Group.imu, 50.0, "specific force, body z"),
    _d("mag_x_gauss", "gauss", Group.mag, 25.0, "magnetic field, body x", required=False),
    _d("mag_y_gauss", "gauss", Group.mag, 25.0, "magnetic field, body y", required=False),
    _d("mag_z_gauss", "gauss", Group.mag, 25.0, "magnetic field, body z", required=False),
    _d("gps_lat_deg", "deg", Group.gps, 5.0, "latitude (0 without a fix)"),
    _d("gps_lon_deg", "deg", Group.gps, 5.0, "longitude (0 without a fix)"),
    _d("gps_alt_m", "m", Group.gps, 5.0, "altitude above mean sea level"),
    _d("gps_vn_mps", "m/s", Group.gps, 5.0, "velocity north"),
    _d("gps_ve_mps", "m/s", Group.gps, 5.0, "velocity east"),
    _d("gps_vd_mps", "m/s", Group.gps, 5.0, "velocity down", required=False),
    _d("gps_satellites", "count", Group.gps, 5.0, "satellites used"),
    _d("gps_fix_type", "code", Group.gps, 5.0, "0-1 no fix, 2 2D, 3 3D"),
    _d("gps_eph_m", "m", Group.gps, 5.0, "horizontal accuracy the receiver reports (99.99 unknown)"),
    _d("gps_epv_m", "m", Group.gps, 5.0, "vertical accuracy the receiver reports", required=False),
    _d("air_diff_pressure_pa", "Pa", Group.air, 50.0, "pitot differential pressure"),
    _d("baro_alt_m", "m", Group.baro, 25.0, "pressure altitude"),
    _d("phase", "code", Group.fc, 50.0, "mission phase as the flight computer reports it"),
    _d("mode", "code", Group.fc, 50.0, "flight-computer mode code"),
    _d("nav_north_m", "m", Group.fc, 50.0, "estimated position north of launch", required=False),
    _d("nav_east_m", "m", Group.fc, 50.0, "estimated position east of launch", required=False),
    _d("nav_alt_agl_m", "m", Group.fc, 50.0, "estimated height above ground", required=False),
    _d("nav_climb_rate_mps", "m/s", Group.fc, 50.0, "estimated climb rate", required=False),
    _d("fc_airspeed_mps", "m/s", Group.fc, 50.0, "airspeed the computer uses", required=False),
    _d("fc_roll_cmd_rad", "rad", Group.fc, 50.0, "commanded roll", required=False),
    _d("fc_pitch_cmd_rad", "rad", Group.fc, 50.0, "commanded pitch", required=False),
    _d("fc_airspeed_cmd_mps", "m/s", Group.fc, 50.0, "commanded airspeed", required=False),
    _d("fc_alt_cmd_agl_m", "m", Group.fc, 50.0, "commanded height above ground", required=False),
    _d("fc_target_distance_m", "m", Group.fc, 50.0, "estimated distance to the target", required=False),
    *(_d(f"cmd_{n}", "rad", Group.command, 50.0, f"commanded {n[:-4].replace('_', ' ')}") for n in _SURF),
    _d("cmd_throttle_norm", "1", Group.command, 50.0, "commanded throttle 0..1"),
    *(
        _d(f"pos_{n}", "rad", Group.position, 50.0, f"measured {n[:-4].replace('_', ' ')}", required=False)
        for n in _SURF
    ),
    _d("pos_throttle_norm", "1", Group.position, 50.0, "measured throttle (motor command echo)", required=False),
)
OBSERVABLE_NAMES: frozenset[str] = frozenset(o.name for o in OBSERVABLES)
OBSERVABLE_BY_NAME: dict[str, ObservableDef] = {o.name: o for o in OBSERVABLES}
POSITION_CHANNELS: tuple[str, ...] = tuple(o.name for o in OBSERVABLES if o.group is Group.position)
# Event kinds a flight computer reports; fault onsets/ends are the simulator's knowledge, never observed.
OBSERVED_EVENT_KINDS: frozenset[str] = frozenset(
    {"phase", "mode", "detection", "link", "fc_text", "fc_mode", "fc_arming", "fc_ekf", "fc_mission"}
)
# Resolution of the bench's servo position feedback (12-bit over +-25 deg is 0.012 deg; we assume 0.02 deg).
POSITION_RESOLUTION_RAD = math.radians(0.02)
THROTTLE_RESOLUTION = 1.0 / 1024.0


class TruthLeakError(ValueError):
    """A column that is not an observable was offered to the analysis."""

    def __init__(self, names: Iterable[str]) -> None:
        self.names = sorted(names)
        super().__init__(
            "not observables (the analysis never sees the true state or fault labels): " + ", ".join(self.names)
        )


@dataclass(frozen=True, slots=True)
class Site:
    """What the ground station knows of the mission and the place, besides the log itself."""

    launch_lat_deg: float
    launch_lon_deg: float
    ground_elev_m: float
    target_north_m: float
    target_east_m: float
    strike_radius_m: float
    cruise_speed_mps: float
    glide_slope_deg: float
    cruise_alt_agl_m: float = 400.0
    # local earth field in NED (gauss), as a ground station gets it from a world magnetic model
    mag_field_ned_gauss: tuple[float, float, float] | None = None

    @classmethod
    def from_mission(cls, mission: MissionSpec, sensors: SensorConfig | None = None) -> Site:
        """The site of a mission (and the field of the sensor set-up)."""
        return cls(
            launch_lat_deg=mission.launch_lat_deg,
            launch_lon_deg=mission.launch_lon_deg,
            ground_elev_m=mission.ground_elev_m,
            target_north_m=mission.target_north_m,
            target_east_m=mission.target_east_m,
            strike_radius_m=mission.strike_radius_m,
            cruise_speed_mps=mission.cruise_speed_mps,
            glide_slope_deg=mission.glide_slope_deg,
            cruise_alt_agl_m=mission.cruise_alt_agl_m,
            mag_field_ned_gauss=earth_field_ned(sensors or SensorConfig()),
        )


@dataclass(frozen=True)
class Observables:
    """A read-only table of observable channels at one time base, plus the reported events and the site."""

    columns: Mapping[str, np.ndarray]
    site: Site
    events: tuple[Event, ...] = ()
    servo_positions_measured: bool = False
    source: str = ""
    fdm_rate_hz: float | None = None  # the simulator's step rate, where the log comes from one (actuator model)
    _t: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        bad = [n for n in self.columns if n not in OBSERVABLE_NAMES]
        if bad:
            raise TruthLeakError(bad)
        if "t_s" not in self.columns:
            raise ValueError("observables need a time column t_s")
        missing = [o.name for o in OBSERVABLES if o.required and o.name not in self.columns]
        if missing:
            raise ValueError("observables missing: " + ", ".join(missing))
        if not self.servo_positions_measured and any(n in self.columns for n in POSITION_CHANNELS):
            raise ValueError("servo positions given but not flagged as measured")
        n = len(self.columns["t_s"])
        frozen: dict[str, np.ndarray] = {}
        for name, arr in self.columns.items():
            a = np.array(arr, dtype=np.float64)  # a private copy: the caller's arrays stay the caller's
            if a.shape != (n,):
                raise ValueError(f"observable {name}: {a.shape} samples, t_s has {n}")
            a.flags.writeable = False
            frozen[name] = a
        bad_events = [e.kind for e in self.events if e.kind not in OBSERVED_EVENT_KINDS]
        if bad_events:
            raise TruthLeakError(f"event kind {k!r}" for k in sorted(set(bad_events)))
        object.__setattr__(self, "columns", frozen)
        object.__setattr__(self, "_t", frozen["t_s"])

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    def __contains__(self, name: object) -> bool:
        return name in self.columns

    def get(self, name: str) -> np.ndarray | None:
        """The channel, or None when this log lacks it."""
        return self.columns.get(name)

    @property
    def t_s(self) -> np.ndarray:
        """Sample times, s."""
        return self._t

    @property
    def n(self) -> int:
        """Number of samples."""
        return int(self._t.size)

    @property
    def dt_s(self) -> float:
        """The sample period (median spacing)."""
        return float(np.median(np.diff(self._t))) if self._t.size > 1 else 0.02

    def window(self, start: int, stop: int) -> Observables:
        """Samples [start, stop) as their own table (events up to the last sample kept)."""
        t_end = float(self._t[stop - 1]) if stop > start else -math.inf
        return Observables(
            columns={k: v[start:stop] for k, v in self.columns.items()},
            site=self.site,
            events=tuple(e for e in self.events if e.t_s <= t_end),
            servo_positions_measured=self.servo_positions_measured,
            source=self.source,
            fdm_rate_hz=self.fdm_rate_hz,
        )


def _quantise(values: np.ndarray, step: float) -> np.ndarray:
    return np.round(values / step) * step


def observable_columns(columns: Mapping[str, np.ndarray], *, servo_positions_measured: bool) -> dict[str, np.ndarray]:
    """The observable channels among a recorder's columns (positions quantised to the bench's feedback)."""
    picked: dict[str, np.ndarray] = {}
    for o in OBSERVABLES:
        if o.name not in columns:
            continue
        if o.group is Group.position:
            if not servo_positions_measured:
                continue
            step = THROTTLE_RESOLUTION if o.name == "pos_throttle_norm" else POSITION_RESOLUTION_RAD
            picked[o.name] = _quantise(np.asarray(columns[o.name], dtype=np.float64), step)
        else:
            picked[o.name] = columns[o.name]
    return picked


def from_run(
    run: RunResult,
    *,
    servo_positions_measured: bool = True,
    sensors: SensorConfig | None = None,
) -> Observables:
    """The observables of a flown run: the sensed, reported and commanded channels; never its truth."""
    # the end of the log is observed (the flight ended), its cause is not an event the computer reports
    events = tuple(e for e in run.events if e.kind in OBSERVED_EVENT_KINDS)
    return Observables(
        columns=observable_columns(run.columns, servo_positions_measured=servo_positions_measured),
        site=Site.from_mission(run.spec.mission, sensors),
        events=events,
        servo_positions_measured=servo_positions_measured,
        source=run.spec.id,
        fdm_rate_hz=run.spec.execution.fdm_rate_hz,
    )
