"""The fault injector: turns resolved faults into k(t), d(t) on the sensor and servo signals (SPEC §4-§5).

One injector per run, shared by the sensor suite (sensor faults) and the servo path (servo faults).
The hot path costs one float comparison per tick while no fault starts or ends, and nothing more while no
fault is active. Random parts (jitter bursts) come from `random.Random` streams seeded from the run seed,
so a run is reproducible bit for bit.
"""

from __future__ import annotations

import math
import random
from collections.abc import Sequence
from typing import Any

import numpy as np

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
from sim_worker.specs.common import SERVO_CHANNELS, Phase, ServoChannel
from sim_worker.specs.faults import ResolvedFault
from sim_worker.specs.results import Event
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
class _SensorEffect:
    """Something a sensor fault does to the packets the FC sees, once the sensor models filled them."""

    priority = 0  # applied in increasing order: receiver/IMU first, air data after baro

    def apply(self, sensor: SensorPacket, gps: GpsPacket, t_s: float, t0_s: float) -> None:
        """Modify the packets in place (refreshed fields only)."""
        raise NotImplementedError


class _FieldKD(_SensorEffect):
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


class _Spoof(_SensorEffect):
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


class _GpsCut(_SensorEffect):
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


class _BaroBias(_SensorEffect):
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


class _AirspeedBias(_SensorEffect):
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


def _sensor_effects(f: ResolvedFault) -> tuple[list[_SensorEffect], int | None]:
    """The output effects of a sensor fault, and the satellite count it forces (or None)."""
    p = f.params
    fid = f.id
    if fid in ("gps.weak_signal", "gps.weaker_signal"):
        return [], int(p["satellites"])
    if fid == "gps.spoofing":
        d_lat = float(p["lat_offset_deg"]) if "lat" in f.channels else 0.0
        d_lon = float(p["lon_offset_deg"]) if "lon" in f.channels else 0.0
        return [_Spoof(d_lat, d_lon, float(p["ramp_s"]))], None
    if fid == "gps.interruption":
        return [_GpsCut()], None
    if fid == "baro.bias":
        return [_BaroBias(float(p["bias_m"]))], None
    if fid == "airspeed.bias":
        return [_AirspeedBias(float(p["bias_mps"]))], None
    if fid == "mag.bias":
        return [
            _FieldKD(
                [
                    (_MAG_FIELDS[_AXIS[ax]], MAG_UPDATED, 1.0, float(p[f"bias_{ax}"]), 0.0, False)
                    for ax in f.channels
                ]
            )
        ], None
    if fid.startswith("imu."):
        signal = str(p["signal"])
        signals = ("attitude", "rate", "accel") if signal == "all" else (signal,)
        targets: list[tuple[str, int, float, float, float, bool]] = []
        for sig in signals:
            names, bit, scale = _IMU_FIELDS[sig]
            for ax in f.channels:
                name = names[_AXIS[ax]]
                wrap = name == "yaw_rad"
                if fid == "imu.multiplicative":
                    targets.append((name, bit, float(p[f"gain_{ax}"]), 0.0, 0.0, wrap))
                elif fid == "imu.bias":
                    targets.append((name, bit, 1.0, float(p[f"bias_{ax}"]) * scale, 0.0, wrap))
                elif fid == "imu.drift":
                    targets.append((name, bit, 1.0, 0.0, float(p[f"rate_{ax}"]) * scale, wrap))
                elif fid == "imu.transient":
                    targets.append((name, bit, 1.0, float(p[f"amplitude_{ax}"]) * scale, 0.0, wrap))
                elif fid == "imu.disconnection":
                    targets.append((name, bit, 0.0, 0.0, 0.0, False))
                else:
                    raise ValueError(f"no injector for {fid}")
        return [_FieldKD(targets)], None
    raise ValueError(f"no injector for {fid}")


# --------------------------------------------------------------------------------------------- servo side
class _ServoEffect:
    """Something a servo fault does to the commands, u_m = k u_c + d."""

    def begin(self) -> None:
        """Called at onset (reset state captured at the first apply)."""

    def apply(self, commands: list[float], positions: list[float], t_s: float) -> dict[str, float] | None:
        """Modify commands in place; may return data to attach to the onset event."""
        raise NotImplementedError


class _ServoKD(_ServoEffect):
    """Constant k, d per channel."""

    def __init__(self, kd: list[tuple[int, float, float]]) -> None:
        self.kd = kd

    def apply(self, commands: list[float], positions: list[float], t_s: float) -> dict[str, float] | None:
        """u_m = k u_c + d."""
        for i, k, d in self.kd:
            commands[i] = k * commands[i] + d
        return None


class _ServoStuck(_ServoEffect):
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


class _ServoLoose(_ServoEffect):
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


class _ServoJitter(_ServoEffect):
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


def _servo_effect(f: ResolvedFault, seed: int) -> _ServoEffect:
    p = f.params
    idx = [SERVO_CHANNELS.index(ServoChannel(ch)) for ch in f.channels]
    thr = THROTTLE_INDEX
    if f.id == "servo.bias":
        b, tb = float(p["bias_deg"]) * DEG_TO_RAD, float(p["throttle_bias"])
        return _ServoKD([(i, 1.0, tb if i == thr else b) for i in idx])
    if f.id == "servo.damage":
        return _ServoKD([(i, float(p["gain"]), 0.0) for i in idx])
    if f.id == "servo.stuck":
        return _ServoStuck(idx)
    if f.id == "servo.loose":
        h = 0.5 * float(p["play_deg"]) * DEG_TO_RAD
        return _ServoLoose(idx, float(p["gain"]), [0.0 if i == thr else h for i in idx])
    if f.id == "servo.jitter":
        a, ta = float(p["amplitude_deg"]) * DEG_TO_RAD, float(p["throttle_amplitude"])
        amps = [ta if i == thr else a for i in idx]
        return _ServoJitter(idx, amps, float(p["burst_s"]), float(p["interval_s"]), seed)
    raise ValueError(f"no injector for {f.id}")


# --------------------------------------------------------------------------------------------- schedule
class _Scheduled:
    """A fault with its (possibly phase-armed) window and its effects."""

    __slots__ = ("end", "fault", "index", "sats", "sensor", "servo", "start", "state")

    def __init__(self, fault: ResolvedFault, index: int, seed: int) -> None:
        self.fault = fault
        self.index = index
        self.start: float | None = fault.onset_time_s
        self.end: float | None = None
        if self.start is not None and fault.duration_s is not None:
            self.end = self.start + fault.duration_s
        self.state = 0  # 0 waiting, 1 active, 2 done
        self.sensor: list[_SensorEffect] = []
        self.sats: int | None = None
        self.servo: _ServoEffect | None = None
        if fault.location == "servo":
            sub_seed = int(np.random.SeedSequence([seed, 0x5E7F, index]).generate_state(1)[0])
            self.servo = _servo_effect(fault, sub_seed)
        else:
            self.sensor, self.sats = _sensor_effects(fault)


class FaultInjector:
    """Applies the run's faults: schedule (time/phase onsets, windows), events, sensor and servo effects."""

    def __init__(self, *, faults: Sequence[ResolvedFault], seed: int, fc_rate_hz: float) -> None:
        self.fc_rate_hz = fc_rate_hz
        self.events: list[Event] = []
        self.any_active = False
        self.sensor_active = False
        self.servo_active = False
        self.gps_satellites: int | None = None  # forced satellite count (receiver input), None: nominal
        self.active_fault_ids: tuple[str, ...] = ()  # ids of the faults active now, in list order
        self.t_s = 0.0
        self._faults = [_Scheduled(f, n, seed) for n, f in enumerate(faults)]
        self._phases_seen: set[Phase] = set()
        self._sensor_now: list[tuple[_SensorEffect, float]] = []
        self._servo_now: list[tuple[_Scheduled, _ServoEffect]] = []
        self._next_s = math.inf
        self._schedule()

    @property
    def has_faults(self) -> bool:
        """Whether the run has any fault at all."""
        return bool(self._faults)

    def on_phase(self, *, phase: Phase, t_s: float) -> None:
        """Arm faults whose onset is relative to `phase` (its first entry only)."""
        if phase in self._phases_seen:
            return
        self._phases_seen.add(phase)
        for s in self._faults:
            f = s.fault
            if s.start is None and f.onset_phase == phase:
                s.start = t_s + f.onset_offset_s
                if f.duration_s is not None:
                    s.end = s.start + f.duration_s
        self._schedule()

    def update(self, *, t_s: float) -> None:
        """Start and end faults at their times (idempotent within a tick); records the events."""
        self.t_s = t_s
        if t_s < self._next_s:
            return
        for s in self._faults:
            if s.state == 0 and s.start is not None and t_s >= s.start - EPS_S:
                s.state = 1
                if s.servo is not None:
                    s.servo.begin()
                self.events.append(Event(t_s=t_s, kind="fault_onset", name=s.fault.id, data=self._data(s)))
            elif s.state == 1 and s.end is not None and t_s >= s.end - EPS_S:
                s.state = 2
                self.events.append(Event(t_s=t_s, kind="fault_end", name=s.fault.id, data=self._data(s)))
        self._schedule()

    @staticmethod
    def _data(s: _Scheduled) -> dict[str, Any]:
        return {"channels": list(s.fault.channels), "params": dict(s.fault.params), "index": s.index}

    def _schedule(self) -> None:
        nxt = math.inf
        sensor: list[tuple[_SensorEffect, float]] = []
        servo: list[tuple[_Scheduled, _ServoEffect]] = []
        sats: int | None = None
        active: list[str] = []
        for s in self._faults:
            if s.state == 0 and s.start is not None:
                nxt = min(nxt, s.start - EPS_S)
            elif s.state == 1:
                if s.end is not None:
                    nxt = min(nxt, s.end - EPS_S)
                assert s.start is not None
                active.append(s.fault.id)
                sensor.extend((e, s.start) for e in s.sensor)
                if s.sats is not None:
                    sats = s.sats
                if s.servo is not None:
                    servo.append((s, s.servo))
        sensor.sort(key=lambda es: es[0].priority)  # stable: list order within a priority
        self._next_s = nxt
        self._sensor_now = sensor
        self._servo_now = servo
        self.gps_satellites = sats
        self.active_fault_ids = tuple(active)
        self.sensor_active = bool(sensor) or sats is not None
        self.servo_active = bool(servo)
        self.any_active = self.sensor_active or self.servo_active

    def active_faults(self) -> list[tuple[ResolvedFault, float]]:
        """The faults active now with their onset times (links that act through parameters read this)."""
        return [(s.fault, s.start) for s in self._faults if s.state == 1 and s.start is not None]

    def apply_sensors(self, sensor: SensorPacket, gps: GpsPacket) -> None:
        """Apply the active sensor faults to the packets the sensor models just filled (refreshed fields)."""
        t = self.t_s
        for effect, t0 in self._sensor_now:
            effect.apply(sensor, gps, t, t0)

    def apply_servos(self, *, commands: list[float], positions: list[float]) -> None:
        """Apply the active servo faults in place to the 5 commands (ServoChannel order)."""
        if not self.servo_active:
            return
        t = self.t_s
        for s, effect in self._servo_now:
            data = effect.apply(commands, positions, t)
            if data is not None:
                for ev in reversed(self.events):
                    if ev.kind == "fault_onset" and ev.data.get("index") == s.index:
                        ev.data["held"] = data
                        break
