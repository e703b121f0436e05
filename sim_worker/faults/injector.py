"""The fault injector: turns resolved faults into k(t), d(t) on the sensor and servo signals (docs/domain.md §4-§5).

One injector per run, shared by the sensor suite (sensor faults) and the servo path (servo faults). What
each fault mode does is its catalog entry's effect builder (`sim_worker.faults.effects`); this module is
the schedule: onsets (times, phases), windows, events, and which effects are active now.
The hot path costs one float comparison per tick while no fault starts or ends, and nothing more while no
fault is active. Random parts (jitter bursts) come from `random.Random` streams seeded from the run seed,
so a run is reproducible bit for bit.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from sim_worker.faults.catalog import CATALOG
from sim_worker.faults.effects import EPS_S, SensorEffect, ServoEffect
from sim_worker.fcc.packets import GpsPacket, SensorPacket
from sim_worker.specs.common import Phase
from sim_worker.specs.faults import ResolvedFault
from sim_worker.specs.results import Event, EventKind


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
        # the fault's own random stream (jitter bursts): from the run seed and the fault's place in the list
        sub_seed = int(np.random.SeedSequence([seed, 0x5E7F, index]).generate_state(1)[0])
        effects = CATALOG[fault.id].build(fault, sub_seed)
        self.sensor: list[SensorEffect] = effects.sensor
        self.sats: int | None = effects.satellites
        self.servo: ServoEffect | None = effects.servo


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
        self._sensor_now: list[tuple[SensorEffect, float]] = []
        self._servo_now: list[tuple[_Scheduled, ServoEffect]] = []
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
                self.events.append(Event(t_s=t_s, kind=EventKind.fault_onset, name=s.fault.id, data=self._data(s)))
            elif s.state == 1 and s.end is not None and t_s >= s.end - EPS_S:
                s.state = 2
                self.events.append(Event(t_s=t_s, kind=EventKind.fault_end, name=s.fault.id, data=self._data(s)))
        self._schedule()

    @staticmethod
    def _data(s: _Scheduled) -> dict[str, Any]:
        return {"channels": list(s.fault.channels), "params": dict(s.fault.params), "index": s.index}

    def _schedule(self) -> None:
        nxt = math.inf
        sensor: list[tuple[SensorEffect, float]] = []
        servo: list[tuple[_Scheduled, ServoEffect]] = []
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
                    if ev.kind is EventKind.fault_onset and ev.data.get("index") == s.index:
                        ev.data["held"] = data
                        break
