"""The sensor suite: every sensor model sampled at flight-computer ticks, sensor faults applied after.

All noise is generated once in `__init__` from the seed (numpy, independent streams per sensor) and kept as
Python lists indexed by tick, so `sample` does no numpy call and allocates nothing: a few microseconds.
Call `sample` once per FC tick, in order; the tick counter is internal (noise repeats after `duration_s`).
"""

import math
from collections.abc import Sequence

import numpy as np

from sim_worker.faults.injector import FaultInjector
from sim_worker.fcc.packets import (
    ABS_PRESSURE_UPDATED,
    ACCEL_UPDATED,
    ATTITUDE_UPDATED,
    DIFF_PRESSURE_UPDATED,
    GYRO_UPDATED,
    MAG_UPDATED,
    PRESSURE_ALT_UPDATED,
    TEMPERATURE_UPDATED,
    GpsPacket,
    SensorPacket,
)
from sim_worker.sensors.air_data import AirspeedModel, BaroModel
from sim_worker.sensors.config import SensorConfig
from sim_worker.sensors.gps import GpsModel, copy_gps
from sim_worker.sensors.imu import ImuModel
from sim_worker.sensors.mag import MagModel
from sim_worker.sensors.truth import Truth
from sim_worker.specs.common import Phase
from sim_worker.specs.faults import ResolvedFault
from sim_worker.specs.results import Event

IMU_BITS = ACCEL_UPDATED | GYRO_UPDATED | ATTITUDE_UPDATED
BARO_BITS = ABS_PRESSURE_UPDATED | PRESSURE_ALT_UPDATED | TEMPERATURE_UPDATED


def rate_divisor(fc_rate_hz: float, rate_hz: float, name: str) -> int:
    """The whole number of FC ticks between two samples of a sensor."""
    ratio = fc_rate_hz / rate_hz
    div = round(ratio)
    if div < 1 or abs(ratio - div) > 1e-9 * ratio:
        raise ValueError(
            f"{name} ({rate_hz:g} Hz) must divide the FC rate ({fc_rate_hz:g} Hz) into whole ticks"
        )
    return div


class SensorSuite:
    """IMU/AHRS, airspeed, baro, mag and GPS at their rates; fills the FC's packets in place, faults in."""

    def __init__(
        self,
        *,
        config: SensorConfig,
        seed: int,
        fc_rate_hz: float,
        duration_s: float,
        lat0_deg: float,
        lon0_deg: float,
        faults: Sequence[ResolvedFault] = (),
        injector: FaultInjector | None = None,
    ) -> None:
        self.config = config
        self.fc_rate_hz = fc_rate_hz
        self.lat0_deg, self.lon0_deg = lat0_deg, lon0_deg
        c = config
        self.imu_div = rate_divisor(fc_rate_hz, c.imu_rate_hz, "imu_rate_hz")
        self.air_div = rate_divisor(fc_rate_hz, c.airspeed_rate_hz, "airspeed_rate_hz")
        self.baro_div = rate_divisor(fc_rate_hz, c.baro_rate_hz, "baro_rate_hz")
        self.mag_div = rate_divisor(fc_rate_hz, c.mag_rate_hz, "mag_rate_hz")
        self.gps_div = rate_divisor(fc_rate_hz, c.gps_rate_hz, "gps_rate_hz")
        self.mag_phase = self.mag_div // 2  # spread the mag samples between the baro ones
        self.gps_latency_ticks = round(c.gps_latency_s * fc_rate_hz)
        period = math.lcm(self.imu_div, self.air_div, self.baro_div, self.mag_div, self.gps_div)
        n = max(1, math.ceil(duration_s * fc_rate_hz) + 1)
        self.n_ticks = -(-n // period) * period  # noise length in ticks, a whole number of periods
        streams = [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(5)]
        nt = self.n_ticks
        self.imu = ImuModel(config=c, rng=streams[0], n=nt // self.imu_div, rate_hz=c.imu_rate_hz)
        self.airspeed = AirspeedModel(config=c, rng=streams[1], n=nt // self.air_div)
        self.baro = BaroModel(config=c, rng=streams[2], n=nt // self.baro_div)
        self.mag = MagModel(config=c, rng=streams[3], n=nt // self.mag_div)
        self.gps = GpsModel(
            config=c, rng=streams[4], n=nt // self.gps_div, rate_hz=c.gps_rate_hz, lat0_deg=lat0_deg
        )
        self.n_fixes = nt // self.gps_div
        # truth snapshots waiting for delivery: (lat, lon, alt, vn, ve, vd, t)
        self._slots = self.gps_latency_ticks // self.gps_div + 1
        self._ring = [[0.0] * 7 for _ in range(self._slots)]
        # Given an injector (shared with the servo path), the suite uses it and its owner keeps the events;
        # else the suite runs its own injector on the sensor faults of `faults`, and `events` are its events.
        self._owns_injector = injector is None
        if injector is None:
            sensor_faults = [f for f in faults if f.location == "sensor"]
            injector = FaultInjector(faults=sensor_faults, seed=seed, fc_rate_hz=fc_rate_hz)
        self.injector = injector
        # a shared injector is updated by its owner once per tick; the suite updates only its own
        self._updates_injector = self._owns_injector and injector.has_faults
        self.clean_sensor = SensorPacket()
        self.clean_gps = GpsPacket()
        self.tick = 0

    def on_phase(self, *, phase: Phase, t_s: float) -> None:
        """Forward a phase entry to the injector (arms phase-relative sensor faults)."""
        self.injector.on_phase(phase=phase, t_s=t_s)

    @property
    def events(self) -> list[Event]:
        """Fault events of the suite's own injector ([] when the injector is shared: its owner has them)."""
        return self.injector.events if self._owns_injector else []

    @property
    def any_fault_active(self) -> bool:
        """Whether a fault of this suite's injector is active now."""
        return self.injector.any_active

    @property
    def active_fault_ids(self) -> tuple[str, ...]:
        """Ids of the faults active now."""
        return self.injector.active_fault_ids

    def sample(self, truth: Truth, sensor: SensorPacket, gps: GpsPacket) -> None:
        """Fill the packets as the FC sees them this tick (faults in); clean_* get the unfaulted ones."""
        ia = self.tick
        self.tick = ia + 1
        i = ia if ia < self.n_ticks else ia % self.n_ticks
        t = truth.t_s
        inj = self.injector
        if self._updates_injector:
            inj.update(t_s=t)
        cs = self.clean_sensor
        sensor.time_s = cs.time_s = t
        upd = 0
        div = self.imu_div
        if div == 1:
            self.imu.sample(truth, i, sensor, cs)
            upd = IMU_BITS
        elif i % div == 0:
            self.imu.sample(truth, i // div, sensor, cs)
            upd = IMU_BITS
        div = self.air_div
        if div == 1:
            self.airspeed.sample(truth, i, sensor, cs)
            upd |= DIFF_PRESSURE_UPDATED
        elif i % div == 0:
            self.airspeed.sample(truth, i // div, sensor, cs)
            upd |= DIFF_PRESSURE_UPDATED
        div = self.baro_div
        if i % div == 0:
            self.baro.sample(truth, i // div, sensor, cs)
            upd |= BARO_BITS
        div = self.mag_div
        if i % div == self.mag_phase:
            self.mag.sample(truth, i // div, sensor, cs)
            upd |= MAG_UPDATED
        sensor.fields_updated = cs.fields_updated = upd

        div = self.gps_div
        if ia % div == 0:
            snap = self._ring[(ia // div) % self._slots]
            snap[0] = truth.lat_deg
            snap[1] = truth.lon_deg
            snap[2] = truth.alt_msl_m
            snap[3] = truth.vn_mps
            snap[4] = truth.ve_mps
            snap[5] = truth.vd_mps
            snap[6] = t
        j = ia - self.gps_latency_ticks
        cg = self.clean_gps
        if j >= 0 and j % div == 0:
            snap = self._ring[(j // div) % self._slots]
            m = (j // div) % self.n_fixes
            model = self.gps
            model.fill(cg, snap, m, model.sats[m], snap[6])
            forced = inj.gps_satellites
            if forced is None:
                copy_gps(cg, gps)
            else:
                model.fill(gps, snap, m, forced, snap[6])
        else:
            gps.updated = cg.updated = False

        if inj.sensor_active:
            inj.apply_sensors(sensor, gps)
