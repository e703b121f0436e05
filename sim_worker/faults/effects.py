"""What each fault mode does to the signals: the effect objects and one builder per catalog entry.

A builder turns a `ResolvedFault` into its effects: on the packets the flight computer sees (sensor faults,
after the sensor models), on the receiver's satellite count (before the receiver model), or on the servo
commands (before the servo dynamics). Each catalog entry carries its builder
(`sim_worker.faults.catalog.CatalogEntry.build`), so a new mode is a new entry, not a new branch.
"""

from __future__ import annotations

import math
import random
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

from sim_worker.fcc.packets import (
    ACCEL_UPDATED,
    ATTITUDE_UPDATED,
    DIFF_PRESSURE_UPDATED,
    GYRO_UPDATED,
    MAG_UPDATED,
    PRESSURE_ALT_UPDATED,
    GpsPacket,
    SensorPacket,
)
from sim_worker.specs.common import SERVO_CHANNELS, ServoChannel
from sim_worker.specs.faults import ParamValue, ResolvedFault
from sim_worker.units import (
    DEG_TO_RAD,
    PA_TO_HPA,
    diff_pressure_hpa_from_ias,
    ias_mps_from_diff_pressure,
    pressure_pa_from_alt_m,
)

TWO_PI = 2.0 * math.pi
EPS_S = 1e-9  # tolerance on tick times (t accumulated in floats)
GPS_UNKNOWN_ERR_M = 99.99  # eph/epv when unknown (the packet default)
THROTTLE_INDEX = SERVO_CHANNELS.index(ServoChannel.throttle)
_AXIS = {"x": 0, "y": 1, "z": 2}
_IMU_FIELDS = {
    "attitude": (("roll_rad", "pitch_rad", "yaw_rad"), ATTITUDE_UPDATED, DEG_TO_RAD),
    "rate": (("xgyro_radps", "ygyro_radps", "zgyro_radps"), GYRO_UPDATED, DEG_TO_RAD),
    "accel": (("xacc_mps2", "yacc_mps2", "zacc_mps2"), ACCEL_UPDATED, 1.0),
}
_MAG_FIELDS = ("xmag_gauss", "ymag_gauss", "zmag_gauss")


# --------------------------------------------------------------------------------------------- sensor side
class SensorEffect:
    """Something a sensor fault does to the packets the FC sees, once the sensor models filled them."""

    priority = 0  # applied in increasing order: receiver/IMU first, air data after baro

    def apply(self, sensor: SensorPacket, gps: GpsPacket, t_s: float, t0_s: float) -> None:
        """Modify the packets in place (refreshed fields only)."""
        raise NotImplementedError


class _FieldKD(SensorEffect):
    """y_s = k * y + (d0 + rate * (t - t0)) on packet fields, on ticks where their group is refreshed."""

    def __init__(self, targets: list[tuple[str, int, float, float, float, bool]]) -> None:
        self.targets = targets  # (field, update bit, k, d0, rate, wrap to [0, 2 pi))

    def apply(self, sensor: SensorPacket, gps: GpsPacket, t_s: float, t0_s: float) -> None:
        """Apply k, d to every refreshed target."""
        upd = sensor.fields_updated
        tau = t_s - t0_s
        for name, bit, k, d0, rate, wrap in self.targets:
            if upd & bit:
                d = d0 + rate * tau if rate else d0
                v = k * getattr(sensor, name) + d
                if wrap:
                    v %= TWO_PI
                setattr(sensor, name, v)


class _Spoof(SensorEffect):
    """gps.spoofing: d on lat/lon, sudden or ramped."""

    def __init__(self, d_lat: float, d_lon: float, ramp_s: float) -> None:
        self.d_lat, self.d_lon, self.ramp_s = d_lat, d_lon, ramp_s

    def apply(self, sensor: SensorPacket, gps: GpsPacket, t_s: float, t0_s: float) -> None:
        """Shift the reported position of a new fix."""
        if not gps.updated or gps.fix_type < 2:
            return
        f = 1.0 if self.ramp_s <= 0.0 else min(1.0, (t_s - t0_s) / self.ramp_s)
        if f == 1.0:
            gps.lat_deg = gps.lat_deg + self.d_lat
            gps.lon_deg = gps.lon_deg + self.d_lon
        else:
            gps.lat_deg = gps.lat_deg + self.d_lat * f
            gps.lon_deg = gps.lon_deg + self.d_lon * f


class _GpsCut(SensorEffect):
    """gps.interruption: every output zero."""

    priority = 10

    def apply(self, sensor: SensorPacket, gps: GpsPacket, t_s: float, t0_s: float) -> None:
        """Zero every GPS output of a new message."""
        if not gps.updated:
            return
        gps.fix_type = 0
        gps.satellites_visible = 0
        gps.lat_deg = gps.lon_deg = gps.alt_m = 0.0
        gps.vel_mps = gps.vn_mps = gps.ve_mps = gps.vd_mps = gps.cog_rad = 0.0
        gps.eph_m = gps.epv_m = GPS_UNKNOWN_ERR_M


class _BaroBias(SensorEffect):
    """baro.bias: d on pressure altitude, absolute pressure made consistent (ISA)."""

    priority = 1

    def __init__(self, bias_m: float) -> None:
        self.bias_m = bias_m

    def apply(self, sensor: SensorPacket, gps: GpsPacket, t_s: float, t0_s: float) -> None:
        """Shift pressure altitude, recompute abs pressure."""
        if sensor.fields_updated & PRESSURE_ALT_UPDATED:
            h = sensor.pressure_alt_m + self.bias_m
            sensor.pressure_alt_m = h
            sensor.abs_pressure_hpa = pressure_pa_from_alt_m(h) * PA_TO_HPA


class _AirspeedBias(SensorEffect):
    """airspeed.bias: d on indicated airspeed, expressed back as pitot differential pressure."""

    priority = 2

    def __init__(self, bias_mps: float) -> None:
        self.bias_mps = bias_mps

    def apply(self, sensor: SensorPacket, gps: GpsPacket, t_s: float, t0_s: float) -> None:
        """Shift IAS = sqrt(2 dp / rho0) by the bias."""
        if sensor.fields_updated & DIFF_PRESSURE_UPDATED:
            sensor.diff_pressure_hpa = diff_pressure_hpa_from_ias(
                ias_mps_from_diff_pressure(sensor.diff_pressure_hpa) + self.bias_mps
            )


# --------------------------------------------------------------------------------------------- servo side
class ServoEffect:
    """Something a servo fault does to the commands, u_m = k u_c + d."""

    def begin(self) -> None:
        """Called at onset (reset state captured at the first apply)."""

    def apply(self, commands: list[float], positions: list[float], t_s: float) -> dict[str, float] | None:
        """Modify commands in place; may return data to attach to the onset event."""
        raise NotImplementedError


class _ServoKD(ServoEffect):
    """Constant k, d per channel."""

    def __init__(self, kd: list[tuple[int, float, float]]) -> None:
        self.kd = kd

    def apply(self, commands: list[float], positions: list[float], t_s: float) -> dict[str, float] | None:
        """u_m = k u_c + d."""
        for i, k, d in self.kd:
            commands[i] = k * commands[i] + d
        return None


class _ServoStuck(ServoEffect):
    """k = 0, d = the actual position at the last normal instant (captured at the first faulted tick)."""

    def __init__(self, idx: list[int]) -> None:
        self.idx = idx
        self.held: list[float] | None = None

    def begin(self) -> None:
        """Forget the previous hold."""
        self.held = None

    def apply(self, commands: list[float], positions: list[float], t_s: float) -> dict[str, float] | None:
        """Hold the captured positions."""
        out = None
        if self.held is None:
            self.held = [positions[i] for i in self.idx]
            out = {SERVO_CHANNELS[i].value: v for i, v in zip(self.idx, self.held, strict=True)}
        for i, v in zip(self.idx, self.held, strict=True):
            commands[i] = v
        return out


class _ServoLoose(ServoEffect):
    """k = gain, d = backlash: the output stays within play/2 of k u_c and only moves when pushed."""

    def __init__(self, idx: list[int], gain: float, half_play: list[float]) -> None:
        self.idx, self.gain, self.half_play = idx, gain, half_play
        self.state: list[float] | None = None

    def begin(self) -> None:
        """Centre the play at the first faulted tick."""
        self.state = None

    def apply(self, commands: list[float], positions: list[float], t_s: float) -> dict[str, float] | None:
        """Backlash on k u_c."""
        k = self.gain
        if self.state is None:
            self.state = [k * commands[i] for i in self.idx]
        st = self.state
        for n, i in enumerate(self.idx):
            u = k * commands[i]
            h = self.half_play[n]
            o = st[n]
            if u - o > h:
                o = u - h
            elif o - u > h:
                o = u + h
            st[n] = o
            commands[i] = o  # = k u_c + d with d = o - k u_c; o == k u_c exactly when play is 0
        return None


class _ServoJitter(ServoEffect):
    """Bursts of uniform random deflection; first burst at onset, exponential quiet gaps."""

    def __init__(
        self, idx: list[int], amp: list[float], burst_s: float, interval_s: float, seed: int
    ) -> None:
        self.idx, self.amp, self.burst_s, self.interval_s = idx, amp, burst_s, interval_s
        self.rand = random.Random(seed)
        self.burst_start = 0.0
        self.burst_end = -1.0
        self.started = False

    def begin(self) -> None:
        """Bursts restart with the window."""
        self.started = False

    def apply(self, commands: list[float], positions: list[float], t_s: float) -> dict[str, float] | None:
        """Add random deflection inside bursts."""
        r = self.rand
        if not self.started:
            self.started = True
            self.burst_start, self.burst_end = t_s, t_s + self.burst_s
        while t_s >= self.burst_end - EPS_S:
            gap = r.expovariate(1.0 / self.interval_s) if self.interval_s > 0.0 else 0.0
            self.burst_start = self.burst_end + gap
            self.burst_end = self.burst_start + self.burst_s
        if t_s >= self.burst_start - EPS_S:
            for i, a in zip(self.idx, self.amp, strict=True):
                commands[i] = commands[i] + a * (2.0 * r.random() - 1.0)
        return None


# --------------------------------------------------------------------------------------------- builders
@dataclass
class FaultEffects:
    """What one fault does while it is active."""

    sensor: list[SensorEffect] = field(default_factory=list)  # on the packets the flight computer sees
    satellites: int | None = None  # the visible-satellite count it forces on the receiver
    servo: ServoEffect | None = None  # on the servo commands


# (resolved fault, the fault's own seed) -> its effects
EffectBuilder = Callable[[ResolvedFault, int], FaultEffects]


def forced_satellites(f: ResolvedFault, seed: int) -> FaultEffects:
    """gps.weak_signal, gps.weaker_signal: k = 0, d = n on the receiver's satellite count."""
    return FaultEffects(satellites=int(f.params["satellites"]))


def gps_spoofing(f: ResolvedFault, seed: int) -> FaultEffects:
    """gps.spoofing: d on lat/lon of the receiver output."""
    p = f.params
    d_lat = float(p["lat_offset_deg"]) if "lat" in f.channels else 0.0
    d_lon = float(p["lon_offset_deg"]) if "lon" in f.channels else 0.0
    return FaultEffects(sensor=[_Spoof(d_lat, d_lon, float(p["ramp_s"]))])


def gps_interruption(f: ResolvedFault, seed: int) -> FaultEffects:
    """gps.interruption: every GPS output zero."""
    return FaultEffects(sensor=[_GpsCut()])


def baro_bias(f: ResolvedFault, seed: int) -> FaultEffects:
    """baro.bias: d on pressure altitude."""
    return FaultEffects(sensor=[_BaroBias(float(f.params["bias_m"]))])


def airspeed_bias(f: ResolvedFault, seed: int) -> FaultEffects:
    """airspeed.bias: d on indicated airspeed."""
    return FaultEffects(sensor=[_AirspeedBias(float(f.params["bias_mps"]))])


def mag_bias(f: ResolvedFault, seed: int) -> FaultEffects:
    """mag.bias: d per body axis of the magnetometer."""
    p = f.params
    targets = [(_MAG_FIELDS[_AXIS[ax]], MAG_UPDATED, 1.0, float(p[f"bias_{ax}"]), 0.0, False) for ax in f.channels]
    return FaultEffects(sensor=[_FieldKD(targets)])


# (params, axis, unit scale of the signal) -> (k, d0, d rate)
AxisKD = Callable[[Mapping[str, ParamValue], str, float], tuple[float, float, float]]


def imu_effect(axis_kd: AxisKD, *, wrap_yaw: bool = True) -> EffectBuilder:
    """A builder for an IMU fault: k, d per axis on the signals it hits (attitude, rate, accel or all)."""

    def build(f: ResolvedFault, seed: int) -> FaultEffects:
        signal = str(f.params["signal"])
        signals = ("attitude", "rate", "accel") if signal == "all" else (signal,)
        targets: list[tuple[str, int, float, float, float, bool]] = []
        for sig in signals:
            names, bit, scale = _IMU_FIELDS[sig]
            for ax in f.channels:
                name = names[_AXIS[ax]]
                k, d0, rate = axis_kd(f.params, ax, scale)
                targets.append((name, bit, k, d0, rate, wrap_yaw and name == "yaw_rad"))
        return FaultEffects(sensor=[_FieldKD(targets)])

    return build


imu_multiplicative = imu_effect(lambda p, ax, scale: (float(p[f"gain_{ax}"]), 0.0, 0.0))
imu_bias = imu_effect(lambda p, ax, scale: (1.0, float(p[f"bias_{ax}"]) * scale, 0.0))
imu_drift = imu_effect(lambda p, ax, scale: (1.0, 0.0, float(p[f"rate_{ax}"]) * scale))
imu_transient = imu_effect(lambda p, ax, scale: (1.0, float(p[f"amplitude_{ax}"]) * scale, 0.0))
imu_disconnection = imu_effect(lambda p, ax, scale: (0.0, 0.0, 0.0), wrap_yaw=False)


def _servo_indices(f: ResolvedFault) -> list[int]:
    return [SERVO_CHANNELS.index(ServoChannel(ch)) for ch in f.channels]


def servo_bias(f: ResolvedFault, seed: int) -> FaultEffects:
    """servo.bias: constant d (deg on surfaces, a fraction on throttle)."""
    b, tb = float(f.params["bias_deg"]) * DEG_TO_RAD, float(f.params["throttle_bias"])
    return FaultEffects(servo=_ServoKD([(i, 1.0, tb if i == THROTTLE_INDEX else b) for i in _servo_indices(f)]))


def servo_damage(f: ResolvedFault, seed: int) -> FaultEffects:
    """servo.damage: k = gain."""
    return FaultEffects(servo=_ServoKD([(i, float(f.params["gain"]), 0.0) for i in _servo_indices(f)]))


def servo_stuck(f: ResolvedFault, seed: int) -> FaultEffects:
    """servo.stuck: the position at the last normal instant."""
    return FaultEffects(servo=_ServoStuck(_servo_indices(f)))


def servo_loose(f: ResolvedFault, seed: int) -> FaultEffects:
    """servo.loose: gain plus backlash (no play on throttle)."""
    idx = _servo_indices(f)
    h = 0.5 * float(f.params["play_deg"]) * DEG_TO_RAD
    half_play = [0.0 if i == THROTTLE_INDEX else h for i in idx]
    return FaultEffects(servo=_ServoLoose(idx, float(f.params["gain"]), half_play))


def servo_jitter(f: ResolvedFault, seed: int) -> FaultEffects:
    """servo.jitter: seeded bursts of random deflection."""
    p = f.params
    idx = _servo_indices(f)
    a, ta = float(p["amplitude_deg"]) * DEG_TO_RAD, float(p["throttle_amplitude"])
    amps = [ta if i == THROTTLE_INDEX else a for i in idx]
    return FaultEffects(servo=_ServoJitter(idx, amps, float(p["burst_s"]), float(p["interval_s"]), seed))
