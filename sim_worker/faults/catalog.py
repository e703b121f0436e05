"""The fault catalog (docs/domain.md §4-§6): every fault mode as data, and the validation of a `FaultSpec`.

Sensor faults: y_s(t) = k(t) * y(t) + d(t); servo faults: u_m(t) = k(t) * u_c(t) + d(t), per channel/axis.
Magnitudes are given in the units an operator thinks in (`ParamUnit`: deg, deg/s, m/s, m, gauss); the
effects convert them to SI. Each entry carries its effect builder (`sim_worker.faults.effects`): the
injector never branches on a fault id. `docs/faults.md` is the human-readable version of this table.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from sim_worker.faults import effects as fx
from sim_worker.faults.effects import EffectBuilder
from sim_worker.faults.errors import FaultSpecError
from sim_worker.specs.common import SERVO_CHANNELS, SURFACE_CHANNELS
from sim_worker.specs.faults import (
    FaultChannels,
    FaultInfo,
    FaultParamInfo,
    FaultSpec,
    ParamUnit,
    ParamValue,
    ResolvedFault,
    UniformRange,
)

IMU_AXES: tuple[str, ...] = ("x", "y", "z")
IMU_SIGNALS: tuple[str, ...] = ("attitude", "rate", "accel", "all")
SERVO_NAMES: tuple[str, ...] = tuple(c.value for c in SERVO_CHANNELS)
SURFACE_NAMES: tuple[str, ...] = tuple(c.value for c in SURFACE_CHANNELS)


@dataclass(frozen=True, slots=True)
class ParamDef:
    """One parameter of a fault mode: name, unit, default and range (or choices)."""

    name: str
    unit: ParamUnit
    default: ParamValue
    min: float | None = None
    max: float | None = None
    description: str = ""
    choices: tuple[str, ...] | None = None
    integer: bool = False

    def info(self) -> FaultParamInfo:
        """The published form (`uavsim faults --json`, the API)."""
        return FaultParamInfo(
            name=self.name,
            unit=self.unit,
            default=self.default,
            min=self.min,
            max=self.max,
            choices=list(self.choices) if self.choices is not None else None,
            type="choice" if self.choices is not None else ("int" if self.integer else "float"),
            description=self.description,
        )


@dataclass(frozen=True, slots=True)
class CatalogEntry:
    """A fault mode: where it acts, on which channels, with which parameters, and its k(t), d(t)."""

    id: str
    location: Literal["sensor", "servo"]
    sensor: str | None
    description: str
    reference: str
    formula: str
    applied: str
    allowed_channels: tuple[str, ...]
    default_channels: tuple[str, ...]
    build: EffectBuilder = field(repr=False)
    params: tuple[ParamDef, ...] = field(default_factory=tuple)
    default_duration_s: float | None = None
    window_param: str | None = None  # a parameter that is the fault's window (its duration_s follows it)

    def param(self, name: str) -> ParamDef | None:
        """The parameter called `name`, or None."""
        for p in self.params:
            if p.name == name:
                return p
        return None

    def info(self) -> FaultInfo:
        """The published form (`uavsim faults --json`, the API)."""
        return FaultInfo(
            id=self.id,
            location=self.location,
            sensor=self.sensor,
            description=self.description,
            reference=self.reference,
            formula=self.formula,
            applied=self.applied,
            channels=FaultChannels(allowed=list(self.allowed_channels), default=list(self.default_channels)),
            params=[p.info() for p in self.params],
            default_duration_s=self.default_duration_s,
            links={link: link_reach(self.id, link) for link in LINK_PROTOCOLS},
        )


def _signal(default: str) -> ParamDef:
    return ParamDef(
        "signal",
        ParamUnit.none,
        default,
        choices=IMU_SIGNALS,
        description="IMU output hit: AHRS attitude (deg), gyro rate (deg/s), accelerometer (m/s²), or all",
    )


def _axes(
    prefix: str, unit: ParamUnit, defaults: tuple[float, float, float], lo: float, hi: float, what: str
) -> tuple[ParamDef, ...]:
    return tuple(
        ParamDef(f"{prefix}_{ax}", unit, d, lo, hi, f"{what}, {ax} axis")
        for ax, d in zip(IMU_AXES, defaults, strict=True)
    )


_IMU_APPLIED = (
    "IMU/AHRS outputs after the sensor model (noise included), on ticks where the signal is refreshed; "
    "x -> roll / gyro x / accel x, y -> pitch / gyro y / accel y, z -> yaw / gyro z / accel z"
)
_SATS_APPLIED = "the visible-satellite count, BEFORE the receiver model (HDOP, eph/epv, noise, fix)"
_SERVO_APPLIED = "the servo command, before the servo dynamics (the FC is not told)"

_ENTRIES: tuple[CatalogEntry, ...] = (
    # ---------------------------------------------------------------- GPS
    CatalogEntry(
        id="gps.spoofing",
        location="sensor",
        sensor="gps",
        description="Deception: the receiver reports a shifted position (sudden jump or slow ramp)",
        reference="latitude and longitude shifted by 0.05° (about 5 km)",
        formula="k = 1, d = offset * min(1, (t - t0) / ramp_s)  (d = offset when ramp_s = 0)",
        applied="GPS output lat/lon after the receiver model, on fixes with fix_type >= 2",
        allowed_channels=("lat", "lon"),
        default_channels=("lat", "lon"),
        build=fx.gps_spoofing,
        params=(
            ParamDef("lat_offset_deg", ParamUnit.deg, 0.05, -1.0, 1.0, "latitude shift"),
            ParamDef("lon_offset_deg", ParamUnit.deg, 0.05, -1.0, 1.0, "longitude shift"),
            ParamDef("ramp_s", ParamUnit.s, 0.0, 0.0, 600.0, "time to reach the full shift; 0 = sudden jump"),
        ),
    ),
    CatalogEntry(
        id="gps.weak_signal",
        location="sensor",
        sensor="gps",
        description="Weak signal: fewer satellites tracked; the receiver model degrades accuracy and fix",
        reference="satellites drop from 15 to 12",
        formula="satellites: k = 0, d = satellites (before the receiver model)",
        applied=_SATS_APPLIED,
        allowed_channels=("satellites",),
        default_channels=("satellites",),
        build=fx.forced_satellites,
        params=(
            ParamDef("satellites", ParamUnit.quantity, 12, 0, 30, "satellites visible while faulted", integer=True),
        ),
    ),
    CatalogEntry(
        id="gps.weaker_signal",
        location="sensor",
        sensor="gps",
        description="Weaker signal: few satellites tracked; accuracy poor, the FC should reject GPS",
        reference="satellites drop from 15 to 7",
        formula="satellites: k = 0, d = satellites (before the receiver model)",
        applied=_SATS_APPLIED,
        allowed_channels=("satellites",),
        default_channels=("satellites",),
        build=fx.forced_satellites,
        params=(
            ParamDef("satellites", ParamUnit.quantity, 7, 0, 30, "satellites visible while faulted", integer=True),
        ),
    ),
    CatalogEntry(
        id="gps.interruption",
        location="sensor",
        sensor="gps",
        description="Signal interruption: every GPS output zero, fix_type 0, satellites 0",
        reference="GPS signal cut",
        formula="k = 0, d = 0 on every GPS output (eph/epv reported as 99.99 m, 'unknown')",
        applied="every GPS output after the receiver model; messages still arrive at the GPS rate",
        allowed_channels=("all",),
        default_channels=("all",),
        build=fx.gps_interruption,
    ),
    # ---------------------------------------------------------------- IMU
    CatalogEntry(
        id="imu.multiplicative",
        location="sensor",
        sensor="imu",
        description="Scale-factor error per axis",
        reference="gain 1.2-1.3 on the x and z axes, y axis normal",
        formula="k = gain_<axis>, d = 0",
        applied=_IMU_APPLIED,
        allowed_channels=IMU_AXES,
        default_channels=("x", "z"),
        build=fx.imu_multiplicative,
        params=(*_axes("gain", ParamUnit.ratio, (1.2, 1.0, 1.3), 0.0, 3.0, "scale factor"), _signal("attitude")),
    ),
    CatalogEntry(
        id="imu.bias",
        location="sensor",
        sensor="imu",
        description="Constant deviation per axis",
        reference="3° on x, 5° on z, y normal",
        formula="k = 1, d = bias_<axis>",
        applied=_IMU_APPLIED,
        allowed_channels=IMU_AXES,
        default_channels=("x", "z"),
        build=fx.imu_bias,
        params=(
            *_axes("bias", ParamUnit.by_imu_signal, (3.0, 0.0, 5.0), -180.0, 180.0, "constant deviation"),
            _signal("attitude"),
        ),
    ),
    CatalogEntry(
        id="imu.drift",
        location="sensor",
        sensor="imu",
        description="Deviation growing linearly with time",
        reference="drifts for about 40 s (10° on x and z at the end)",
        formula="k = 1, d = rate_<axis> * (t - t0)",
        applied=_IMU_APPLIED,
        allowed_channels=IMU_AXES,
        default_channels=("x", "z"),
        build=fx.imu_drift,
        params=(
            *_axes("rate", ParamUnit.by_imu_signal_per_s, (0.25, 0.0, 0.25), -50.0, 50.0, "drift rate"),
            _signal("attitude"),
        ),
        default_duration_s=40.0,
    ),
    CatalogEntry(
        id="imu.transient",
        location="sensor",
        sensor="imu",
        description="Transient spike: a discrete jump for width_s, then back to normal",
        reference="discrete jump/impulse",
        formula="k = 1, d = amplitude_<axis> for t0 <= t < t0 + width_s, else 0 (the window is width_s)",
        applied=_IMU_APPLIED,
        allowed_channels=IMU_AXES,
        default_channels=IMU_AXES,
        build=fx.imu_transient,
        window_param="width_s",
        params=(
            *_axes("amplitude", ParamUnit.by_imu_signal, (10.0, 10.0, 10.0), -180.0, 180.0, "spike height"),
            ParamDef("width_s", ParamUnit.s, 0.1, 0.001, 10.0, "spike width (the fault window)"),
            _signal("attitude"),
        ),
    ),
    CatalogEntry(
        id="imu.disconnection",
        location="sensor",
        sensor="imu",
        description="Communication disconnection: IMU outputs read zero (the loop runs open)",
        reference="IMU feedback lost",
        formula="k = 0, d = 0",
        applied=_IMU_APPLIED + "; fields_updated bits stay set (the link delivers zeros)",
        allowed_channels=IMU_AXES,
        default_channels=IMU_AXES,
        build=fx.imu_disconnection,
        params=(_signal("all"),),
    ),
    # ---------------------------------------------------------------- air data, mag
    CatalogEntry(
        id="airspeed.bias",
        location="sensor",
        sensor="airspeed",
        description="Constant deviation of the measured (indicated) airspeed",
        reference="",
        formula="IAS_s = IAS + bias_mps, IAS = sqrt(2 dp / rho0); dp_s = rho0 * IAS_s * |IAS_s| / 2",
        applied="pitot differential pressure after the sensor model (consistent with the IAS the FC derives)",
        allowed_channels=("airspeed",),
        default_channels=("airspeed",),
        build=fx.airspeed_bias,
        params=(ParamDef("bias_mps", ParamUnit.mps, 3.0, -30.0, 30.0, "deviation on indicated airspeed"),),
    ),
    CatalogEntry(
        id="baro.bias",
        location="sensor",
        sensor="baro",
        description="Constant deviation of the barometric (pressure) altitude",
        reference="",
        formula="h_s = h + bias_m; p_s = p_ISA(h_s) (abs pressure consistent)",
        applied="barometer pressure altitude and absolute pressure after the sensor model",
        allowed_channels=("altitude",),
        default_channels=("altitude",),
        build=fx.baro_bias,
        params=(ParamDef("bias_m", ParamUnit.m, 20.0, -1000.0, 1000.0, "deviation on pressure altitude"),),
    ),
    CatalogEntry(
        id="mag.bias",
        location="sensor",
        sensor="mag",
        description="Constant deviation of the magnetometer (hard-iron like)",
        reference="",
        formula="k = 1, d = bias_<axis>",
        applied="magnetometer body-axis outputs after the sensor model",
        allowed_channels=IMU_AXES,
        default_channels=IMU_AXES,
        build=fx.mag_bias,
        params=_axes("bias", ParamUnit.gauss, (0.1, 0.1, 0.0), -2.0, 2.0, "constant deviation"),
    ),
    # ---------------------------------------------------------------- servos
    CatalogEntry(
        id="servo.bias",
        location="servo",
        sensor=None,
        description="Constant deviation of the actual deflection",
        reference="all servos -2°",
        formula="k = 1, d = bias_deg (surfaces) / throttle_bias (throttle)",
        applied=_SERVO_APPLIED,
        allowed_channels=SERVO_NAMES,
        default_channels=SURFACE_NAMES,
        build=fx.servo_bias,
        params=(
            ParamDef("bias_deg", ParamUnit.deg, -2.0, -30.0, 30.0, "deviation of a surface"),
            ParamDef("throttle_bias", ParamUnit.ratio, -0.1, -1.0, 1.0, "deviation of the throttle (fraction of full)"),
        ),
    ),
    CatalogEntry(
        id="servo.stuck",
        location="servo",
        sensor=None,
        description="Stuck: the servo holds the position it had at the last normal instant",
        reference="held at the angle of the last normal instant",
        formula="k = 0, d = actual position at onset",
        applied=_SERVO_APPLIED,
        allowed_channels=SERVO_NAMES,
        default_channels=SURFACE_NAMES,
        build=fx.servo_stuck,
    ),
    CatalogEntry(
        id="servo.loose",
        location="servo",
        sensor=None,
        description="Loose linkage: reduced transmission plus free play (backlash) of width play_deg",
        reference="gain 0.9",
        formula="k = gain, d = backlash state (output lags k*u_c by up to play/2; d = 0 exactly if play = 0)",
        applied=_SERVO_APPLIED + "; on throttle only the gain acts",
        allowed_channels=SERVO_NAMES,
        default_channels=SURFACE_NAMES,
        build=fx.servo_loose,
        params=(
            ParamDef("gain", ParamUnit.ratio, 0.9, 0.0, 1.0, "transmission gain"),
            ParamDef("play_deg", ParamUnit.deg, 1.0, 0.0, 20.0, "total free play (dead band width)"),
        ),
    ),
    CatalogEntry(
        id="servo.damage",
        location="servo",
        sensor=None,
        description="Damaged servo: reduced effectiveness",
        reference="gain 0.8",
        formula="k = gain, d = 0",
        applied=_SERVO_APPLIED,
        allowed_channels=SERVO_NAMES,
        default_channels=SURFACE_NAMES,
        build=fx.servo_damage,
        params=(ParamDef("gain", ParamUnit.ratio, 0.8, 0.0, 1.0, "transmission gain"),),
    ),
    CatalogEntry(
        id="servo.jitter",
        location="servo",
        sensor=None,
        description="Abnormal jitter: intermittent bursts of random deflection (seeded)",
        reference="intermittent disturbance",
        formula="k = 1, d = U(-A, A) per tick inside a burst, 0 between bursts; first burst at onset, "
        "bursts burst_s long, quiet gaps exponential with mean interval_s",
        applied=_SERVO_APPLIED,
        allowed_channels=SERVO_NAMES,
        default_channels=SURFACE_NAMES,
        build=fx.servo_jitter,
        params=(
            ParamDef("amplitude_deg", ParamUnit.deg, 3.0, 0.0, 30.0, "peak random deflection of a surface"),
            ParamDef("throttle_amplitude", ParamUnit.ratio, 0.1, 0.0, 1.0, "peak random throttle deviation"),
            ParamDef("burst_s", ParamUnit.s, 0.5, 0.02, 60.0, "length of a burst"),
            ParamDef("interval_s", ParamUnit.s, 3.0, 0.0, 600.0, "mean quiet time between bursts"),
        ),
    ),
)

CATALOG: dict[str, CatalogEntry] = {e.id: e for e in _ENTRIES}


def catalog_info() -> list[FaultInfo]:
    """The catalog as published: the API's `GET /faults`."""
    return [e.info() for e in _ENTRIES]


def catalog_json() -> list[dict[str, Any]]:
    """The catalog as printed by `uavsim faults --json`."""
    return [e.model_dump(mode="json") for e in catalog_info()]


def allowed_channels(fault_id: str) -> tuple[str, ...]:
    """Channels a fault id may hit (for campaigns drawing a random location)."""
    entry = CATALOG.get(fault_id)
    if entry is None:
        raise FaultSpecError("id", f"unknown fault id {fault_id!r}")
    return entry.allowed_channels


def _check_param(pdef: ParamDef, value: ParamValue, where: str) -> ParamValue:
    if pdef.choices is not None:
        if not isinstance(value, str) or value not in pdef.choices:
            raise FaultSpecError(where, f"{value!r} is not one of {', '.join(pdef.choices)}")
        return value
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise FaultSpecError(where, f"{value!r} is not a number")
    x = float(value)
    if not np.isfinite(x):
        raise FaultSpecError(where, f"{value!r} is not finite")
    if pdef.min is not None and x < pdef.min:
        raise FaultSpecError(where, f"{value!r} is below the minimum {pdef.min!r}")
    if pdef.max is not None and x > pdef.max:
        raise FaultSpecError(where, f"{value!r} is above the maximum {pdef.max!r}")
    if pdef.integer:
        if x != int(x):
            raise FaultSpecError(where, f"{value!r} is not a whole number")
        return int(x)
    return x


def resolve_fault(
    spec: FaultSpec, *, rng: np.random.Generator | None = None, path: str = "fault"
) -> ResolvedFault:
    """Validate a spec against the catalog, fill defaults, draw random offsets; `path` prefixes errors."""
    entry = CATALOG.get(spec.id)
    if entry is None:
        raise FaultSpecError(f"{path}.id", f"unknown fault id {spec.id!r}; known: {', '.join(CATALOG)}")
    channels: Sequence[str] = entry.default_channels if spec.channels is None else spec.channels
    if not channels:
        raise FaultSpecError(f"{path}.channels", "at least one channel is needed")
    seen: set[str] = set()
    for i, ch in enumerate(channels):
        if ch not in entry.allowed_channels:
            raise FaultSpecError(
                f"{path}.channels[{i}]",
                f"{ch!r} is not a channel of {entry.id}; allowed: {', '.join(entry.allowed_channels)}",
            )
        if ch in seen:
            raise FaultSpecError(f"{path}.channels[{i}]", f"{ch!r} given twice")
        seen.add(ch)
    params: dict[str, ParamValue] = {}
    for name in spec.params:
        if entry.param(name) is None:
            known = ", ".join(p.name for p in entry.params) or "none"
            raise FaultSpecError(f"{path}.params.{name}", f"unknown parameter of {entry.id}; known: {known}")
    for pdef in entry.params:
        value = spec.params.get(pdef.name, pdef.default)
        params[pdef.name] = _check_param(pdef, value, f"{path}.params.{pdef.name}")

    onset = spec.onset
    offset = 0.0
    if onset.phase is not None:
        if isinstance(onset.offset_s, UniformRange):
            if rng is None:
                raise FaultSpecError(f"{path}.onset.offset_s", "a random offset needs the run's rng")
            offset = float(rng.uniform(onset.offset_s.min, onset.offset_s.max))
        else:
            offset = float(onset.offset_s)

    duration = spec.duration_s if spec.duration_s is not None else entry.default_duration_s
    if entry.window_param is not None:
        width = float(params[entry.window_param])
        if spec.duration_s is not None and spec.duration_s != width:
            raise FaultSpecError(
                f"{path}.duration_s", f"the window of {entry.id} is its {entry.window_param} parameter"
            )
        duration = width
    return ResolvedFault(
        id=entry.id,
        location=entry.location,
        sensor=entry.sensor,
        channels=tuple(channels),
        params=params,
        onset_time_s=onset.time_s,
        onset_phase=onset.phase,
        onset_offset_s=offset,
        duration_s=duration,
    )


# --------------------------------------------------------------------------------------------- links
# What a fault can reach depends on the flight computer's link: the built-in computer and the PX4 simulator
# API carry every faulted packet; ArduPilot SITL's JSON interface carries gyro, accel, airspeed and the true
# state, and ArduPilot simulates its GPS, barometer and compass itself (faults act there through its SIM_*
# parameters over MAVLink). `link_reach` says per link what each fault acts on; `link_refusal` says why a
# fault cannot act through a link (None when it can).
LINK_PROTOCOLS: tuple[str, ...] = ("builtin", "px4", "ardupilot_json")
ARDUPILOT_SIM_PARAMS = "ArduPilot's own sensor simulation through SIM_* parameters over MAVLink"
_AP_IMU = (
    "JSON imu.gyro (signal rate) and imu.accel_body (signal accel), every physics frame; signal all also "
    "shifts the JSON attitude, which ArduPilot uses only for its simulated compass; signal attitude is refused"
)
_AP_SERVO = "the PWM ArduPilot sends, decoded by the channel map, before the servo dynamics"
ARDUPILOT_REACH: dict[str, tuple[str, bool]] = {
    # fault id -> (what it acts on through ArduPilot JSON, needs the MAVLink parameter connection)
    "gps.spoofing": ("SIM_GPS1_GLTCH_X/Y: the lat/lon offset (deg) of ArduPilot's simulated GPS, ramped", True),
    "gps.weak_signal": (
        "SIM_GPS1_NUMSATS = satellites, SIM_GPS1_ACC = the receiver model's accuracy for that count and "
        "SIM_GPS1_NOISE + its vertical error (SIM_GPS1_ENABLE 0 below the model's minimum for a fix)",
        True,
    ),
    "gps.weaker_signal": (
        "SIM_GPS1_NUMSATS = satellites, SIM_GPS1_ACC = the receiver model's accuracy for that count and "
        "SIM_GPS1_NOISE + its vertical error (SIM_GPS1_ENABLE 0 below the model's minimum for a fix)",
        True,
    ),
    "gps.interruption": ("SIM_GPS1_ENABLE 0 and SIM_GPS1_NUMSATS 0 while active (no fix)", True),
    "imu.multiplicative": (_AP_IMU, False),
    "imu.bias": (_AP_IMU, False),
    "imu.drift": (_AP_IMU, False),
    "imu.transient": (_AP_IMU, False),
    "imu.disconnection": (_AP_IMU, False),
    "airspeed.bias": ("the JSON airspeed (EAS), read by ArduPilot's SITL airspeed sensor", False),
    "baro.bias": ("SIM_BARO_GLITCH: metres added to ArduPilot's simulated barometer", True),
    "mag.bias": ("SIM_MAG1_OFS_X/Y/Z: an uncompensated offset of ArduPilot's simulated compass (mGauss)", True),
    "servo.bias": (_AP_SERVO, False),
    "servo.stuck": (_AP_SERVO, False),
    "servo.loose": (_AP_SERVO, False),
    "servo.damage": (_AP_SERVO, False),
    "servo.jitter": (_AP_SERVO, False),
}


def link_reach(fault_id: str, link: str) -> str:
    """What `fault_id` acts on through `link` (builtin | px4 | ardupilot_json)."""
    entry = CATALOG[fault_id]
    if link == "ardupilot_json":
        return ARDUPILOT_REACH[fault_id][0]
    if link in ("builtin", "px4"):
        return entry.applied
    raise ValueError(f"unknown link {link!r}; known: {', '.join(LINK_PROTOCOLS)}")


def link_refusal(fault: ResolvedFault, link: str, *, sim_params: bool = True) -> str | None:
    """Why `fault` cannot act through `link` (None: it can). `sim_params`: ArduPilot's MAVLink is configured."""
    if link != "ardupilot_json":
        return None
    what, needs_params = ARDUPILOT_REACH[fault.id]
    if fault.id.startswith("imu.") and fault.params.get("signal") == "attitude":
        return (
            f"{fault.id} with signal 'attitude' cannot act through ArduPilot's JSON interface: ArduPilot "
            "estimates attitude itself from gyro and accel (the JSON attitude only feeds its simulated "
            "compass); use signal 'rate', 'accel' or 'all'"
        )
    if needs_params and not sim_params:
        return (
            f"{fault.id} acts through {ARDUPILOT_SIM_PARAMS} ({what.split(':')[0]}); "
            "the bench needs link.ardupilot.mavlink"
        )
    return None
