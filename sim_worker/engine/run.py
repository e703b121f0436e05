"""Fly one run: FDM steps, sensors, fault injection, flight computer, recording.

The loop is the platform's hot path. It keeps per-tick Python small: JSBSim property nodes are cached,
sensor noise is drawn once per run, packets are filled in place, rows go into a preallocated array.
"""

import math
import time
from collections.abc import Callable, Mapping
from typing import Protocol

import numpy as np

from sim_worker.engine.columns import COLUMNS, SERVO_NAMES
from sim_worker.engine.flight_computer_link import FlightComputerLink, builtin_link
from sim_worker.engine.pacing import Pacer
from sim_worker.engine.plant import Plant
from sim_worker.engine.result import RunResult
from sim_worker.faults.injector import FaultInjector
from sim_worker.fcc.packets import ActuatorCommand, GpsPacket, SensorPacket
from sim_worker.sensors.config import SensorConfig
from sim_worker.sensors.gps import FIX_2D
from sim_worker.sensors.suite import SensorSuite
from sim_worker.sensors.truth import Truth
from sim_worker.specs.common import MODE_CODE, PHASE_CODE
from sim_worker.specs.results import EndReason, Event, EventKind
from sim_worker.specs.run import RunSpec
from sim_worker.specs.telemetry import TelemetryFrame
from sim_worker.units import HPA_TO_PA

FrameCallback = Callable[[TelemetryFrame], None]

# The airframe's lowest structure sits ~7 cm below the CG: at this height it is on the ground (impact).
IMPACT_AGL_M = 0.15
# `should_stop` is asked at most this often in wall time (a database query in the service), whatever the pacing.
STOP_POLL_S = 0.5

END_TEXT: dict[EndReason, str] = {
    EndReason.impact: "aircraft reached the ground",
    EndReason.timeout: "mission time limit reached",
    EndReason.cancelled: "run cancelled",
    EndReason.link_lost: "flight-computer link lost",
}


class RowMonitor(Protocol):
    """What the engine feeds its recorded rows to while it flies (the online detector)."""

    chunk_rows: int  # rows per feed in a fast run
    wall_chunk_s: float  # ... or this much wall time between feeds in a paced one

    def push(self, columns: Mapping[str, np.ndarray]) -> Event | None:
        """The next rows (recorder column names); an event when the monitor reports one."""
        ...


def run_flight(
    spec: RunSpec,
    *,
    on_frame: FrameCallback | None = None,
    frame_rate_hz: float = 25.0,
    frame_max_wall_hz: float = 0.0,
    should_stop: Callable[[], bool] | None = None,
    link: FlightComputerLink | None = None,
    sensor_config: SensorConfig | None = None,
    stop_poll_s: float = STOP_POLL_S,
    monitor: RowMonitor | None = None,
    on_event: Callable[[Event], None] | None = None,
) -> RunResult:
    """Fly `spec` to impact or timeout and return its recorded time series and events.

    `link` (default: the built-in flight computer) and the plant are closed whatever happens, so a raising
    run never leaks a HIL socket. `should_stop` is polled every `stop_poll_s` of wall time. A `monitor` (the
    damage analysis's online detector) is fed the recorded rows as they accumulate; the events it reports
    join the run's events. `on_event` (the live view) gets every event of the run once, as it happens: the
    flight computer's and the faults' within the tick that made them, the monitor's, the `end` last.
    `frame_max_wall_hz` (0: no limit) skips frames due sooner than that on the wall clock before they are built:
    an unpaced run flies hundreds of times faster than real time, and a live view shows no more than it draws.
    """
    wall0 = time.perf_counter()
    fc: FlightComputerLink = link if link is not None else builtin_link(spec=spec, fc_rate_hz=spec.execution.fc_rate_hz)
    try:
        plant = Plant(
            aircraft=spec.aircraft,
            mission=spec.mission,
            fdm_rate_hz=spec.execution.fdm_rate_hz,
            seed=spec.seed,
            scales=spec.aircraft_scales,
        )
        try:
            return _fly(
                spec,
                plant,
                fc,
                on_frame,
                frame_rate_hz,
                frame_max_wall_hz,
                should_stop,
                stop_poll_s,
                sensor_config,
                wall0,
                monitor,
                on_event,
            )
        finally:
            plant.close()
    finally:
        fc.close()


def _fly(
    spec: RunSpec,
    plant: Plant,
    fc: FlightComputerLink,
    on_frame: FrameCallback | None,
    frame_rate_hz: float,
    frame_max_wall_hz: float,
    should_stop: Callable[[], bool] | None,
    stop_poll_s: float,
    sensor_config: SensorConfig | None,
    wall0: float,
    monitor: RowMonitor | None = None,
    on_event: Callable[[Event], None] | None = None,
) -> RunResult:
    """The loop of `run_flight` on an opened plant and flight-computer link."""
    ex = spec.execution
    mission = spec.mission
    fdm_rate = ex.fdm_rate_hz
    steps_per_fc = round(fdm_rate / ex.fc_rate_hz)
    steps_per_rec = round(fdm_rate / ex.record_rate_hz)
    fc_dt = steps_per_fc / fdm_rate
    n_fc_ticks = int(mission.max_duration_s / fc_dt) + 1
    truth = plant.truth
    # one injector for sensor and servo faults: one schedule, one set of events
    injector = FaultInjector(faults=spec.faults, seed=spec.seed, fc_rate_hz=ex.fc_rate_hz)
    suite = SensorSuite(
        config=sensor_config or SensorConfig(),
        seed=spec.seed,
        fc_rate_hz=ex.fc_rate_hz,
        duration_s=mission.max_duration_s + 1.0,
        lat0_deg=mission.launch_lat_deg,
        lon0_deg=mission.launch_lon_deg,
        injector=injector,
    )
    bind = getattr(fc, "bind_injector", None)
    if bind is not None:
        bind(injector)  # a link that builds its own sensor frames (ArduPilot JSON) applies the run's faults itself
    sensor, gps, cmd = SensorPacket(), GpsPacket(), ActuatorCommand()

    n_rows = int(mission.max_duration_s * ex.record_rate_hz) + 2
    buf = np.empty((n_rows, len(COLUMNS)), dtype=np.float64)
    row = 0
    events: list[Event] = []
    fed, next_feed_s = 0, time.monotonic()  # rows handed to the monitor so far
    seen = (0, 0)  # flight-computer and fault events handed to `on_event` so far
    frame_every = max(1, round(ex.fc_rate_hz / frame_rate_hz)) if on_frame else 0
    frame_gap_s = 1.0 / frame_max_wall_hz if frame_max_wall_hz > 0 else 0.0
    next_frame_s = 0.0  # wall clock (monotonic) of the next frame worth building
    pacer = Pacer(period_s=fc_dt) if ex.pacing == "realtime" else None

    commands = [0.0] * 5
    positions = [0.0] * 5
    cmd_row: tuple[float, ...] = (0.0,) * 5
    phase = fc.phase
    last_phase = None
    record_each_tick = steps_per_rec == steps_per_fc
    fdm_run = plant.fdm.run

    def record(t_rec: float) -> None:
        """One recorded row: labels, truth, what the FC saw, its estimates, commands, servo positions."""
        nonlocal row
        if row >= n_rows:
            return
        buf[row] = (
            t_rec,
            PHASE_CODE[phase],
            MODE_CODE[fc.mode],
            1.0 if injector.any_active else 0.0,
            truth.lat_deg,
            truth.lon_deg,
            truth.north_m,
            truth.east_m,
            truth.alt_msl_m,
            truth.alt_agl_m,
            truth.vn_mps,
            truth.ve_mps,
            truth.vd_mps,
            truth.roll_rad,
            truth.pitch_rad,
            truth.yaw_rad,
            truth.p_radps,
            truth.q_radps,
            truth.r_radps,
            truth.ax_mps2,
            truth.ay_mps2,
            truth.az_mps2,
            truth.airspeed_mps,
            math.hypot(truth.vn_mps, truth.ve_mps),
            plant.alpha_rad,
            plant.beta_rad,
            plant.battery_soc,
            sensor.roll_rad,
            sensor.pitch_rad,
            sensor.yaw_rad,
            sensor.xgyro_radps,
            sensor.ygyro_radps,
            sensor.zgyro_radps,
            sensor.xacc_mps2,
            sensor.yacc_mps2,
            sensor.zacc_mps2,
            sensor.xmag_gauss,
            sensor.ymag_gauss,
            sensor.zmag_gauss,
            gps.lat_deg,
            gps.lon_deg,
            gps.alt_m,
            gps.vn_mps,
            gps.ve_mps,
            gps.vd_mps,
            gps.satellites_visible,
            gps.fix_type,
            gps.eph_m,
            gps.epv_m,
            sensor.diff_pressure_hpa * HPA_TO_PA,
            sensor.pressure_alt_m,
            *fc.recorded(),
            *cmd_row,
            *positions,
        )
        row += 1

    end_reason = EndReason.timeout
    t = 0.0
    step = 0
    next_poll_s = time.monotonic()
    plant.read_truth(t)
    fc.initialize(truth=truth)
    for tick in range(n_fc_ticks):
        t = tick * fc_dt
        if tick:
            plant.read_truth(t)
        if truth.alt_agl_m <= IMPACT_AGL_M and t > 1.0:
            end_reason = EndReason.impact
            break
        if should_stop is not None and time.monotonic() >= next_poll_s:
            next_poll_s = time.monotonic() + stop_poll_s
            if should_stop():
                end_reason = EndReason.cancelled
                break
        if t >= plant.next_gust_s:
            plant.start_due_gusts(t)
        injector.update(t_s=t)
        suite.sample(truth, sensor, gps)
        sensor.time_s = t
        if not fc.step(sensor, gps, cmd):
            end_reason = EndReason.link_lost
            break
        phase = fc.phase
        if phase is not last_phase:
            injector.on_phase(phase=phase, t_s=t)
            last_phase = phase
        commands[0] = cmd.front_left_aileron_rad
        commands[1] = cmd.front_right_aileron_rad
        commands[2] = cmd.left_ruddervator_rad
        commands[3] = cmd.right_ruddervator_rad
        commands[4] = cmd.throttle_norm
        plant.read_positions(positions)
        cmd_row = tuple(commands)
        if injector.any_active:
            injector.apply_servos(commands=commands, positions=positions)
        plant.write_commands(commands)

        if record_each_tick:
            record(t)
            for _ in range(steps_per_fc):
                fdm_run()
            step += steps_per_fc
        else:
            for _ in range(steps_per_fc):
                if step % steps_per_rec == 0:
                    if step % steps_per_fc:
                        plant.read_truth(step / fdm_rate)
                        plant.read_positions(positions)
                    record(step / fdm_rate)
                fdm_run()
                step += 1
        if frame_every and tick % frame_every == 0 and on_frame is not None:
            now_s = time.monotonic() if frame_gap_s else 0.0
            if now_s >= next_frame_s:
                next_frame_s = now_s + frame_gap_s
                on_frame(_frame(spec.id, t, fc, truth, positions, gps, injector))
        if monitor is not None and (
            row - fed >= monitor.chunk_rows or (pacer is not None and time.monotonic() >= next_feed_s)
        ):
            fed = _feed(monitor, buf, fed, row, events, on_event)
            next_feed_s = time.monotonic() + monitor.wall_chunk_s
        if on_event is not None and (len(fc.events) > seen[0] or len(injector.events) > seen[1]):
            seen = _forward(fc.events, injector.events, seen, on_event)
        if pacer is not None:
            pacer.wait(t + fc_dt)
    else:
        t = n_fc_ticks * fc_dt
    if monitor is not None and row > fed:
        _feed(monitor, buf, fed, row, events, on_event)
    if on_event is not None:
        _forward(fc.events, injector.events, seen, on_event)

    events.extend(fc.events)
    events.extend(injector.events)
    events.sort(key=lambda e: e.t_s)
    events.append(Event(t_s=round(t, 6), kind=EventKind.end, name=end_reason.value, reason=END_TEXT[end_reason]))
    if on_event is not None:
        on_event(events[-1])
    data = buf[:row]
    columns = {name: data[:, i].copy() for i, name in enumerate(COLUMNS)}
    result = RunResult(
        spec=spec,
        columns=columns,
        events=events,
        end_reason=end_reason,
        end_time_s=t,
        wall_time_s=time.perf_counter() - wall0,
    )
    if pacer is not None:
        result.extra.update(pacer.stats())
        result.extra["overrun_flag"] = 1.0 if pacer.overruns else 0.0  # a run with overruns is flagged
    return result


def _forward(
    fc_events: list[Event], fault_events: list[Event], seen: tuple[int, int], on_event: Callable[[Event], None]
) -> tuple[int, int]:
    """Hand the flight computer's and the faults' new events to `on_event`, in time order; the counts handed."""
    n_fc, n_fault = len(fc_events), len(fault_events)  # a HIL link's listener thread may append meanwhile
    for ev in sorted(fc_events[seen[0] : n_fc] + fault_events[seen[1] : n_fault], key=lambda e: e.t_s):
        on_event(ev)
    return n_fc, n_fault


def _feed(
    monitor: RowMonitor,
    buf: np.ndarray,
    start: int,
    stop: int,
    events: list[Event],
    on_event: Callable[[Event], None] | None,
) -> int:
    """Hand rows [start, stop) to the monitor; keep and forward what it reports. Returns `stop`."""
    event = monitor.push({name: buf[start:stop, i] for i, name in enumerate(COLUMNS)})
    if event is not None:
        events.append(event)
        if on_event is not None:
            on_event(event)
    return stop


def _known(v: float) -> float | None:
    """A value for JSON: NaN (unknown) as None."""
    return v if math.isfinite(v) else None


def _frame(
    run_id: str,
    t: float,
    fc: FlightComputerLink,
    truth: Truth,
    positions: list[float],
    gps: GpsPacket,
    injector: FaultInjector,
) -> TelemetryFrame:
    nav = fc.recorded()  # FC_COLUMNS order: nav_north_m, nav_east_m first
    return TelemetryFrame(
        run_id=run_id,
        t_s=t,
        phase=fc.phase,
        mode=fc.mode,
        lat_deg=truth.lat_deg,
        lon_deg=truth.lon_deg,
        north_m=truth.north_m,
        east_m=truth.east_m,
        alt_m=truth.alt_msl_m,
        alt_agl_m=truth.alt_agl_m,
        roll_rad=truth.roll_rad,
        pitch_rad=truth.pitch_rad,
        yaw_rad=truth.yaw_rad,
        p_radps=truth.p_radps,
        q_radps=truth.q_radps,
        r_radps=truth.r_radps,
        airspeed_mps=truth.airspeed_mps,
        groundspeed_mps=math.hypot(truth.vn_mps, truth.ve_mps),
        climb_rate_mps=-truth.vd_mps,
        vn_mps=truth.vn_mps,
        ve_mps=truth.ve_mps,
        vd_mps=truth.vd_mps,
        throttle_norm=positions[4],
        servo_pos_rad={SERVO_NAMES[i][:-4]: positions[i] for i in range(4)},
        gps_lat_deg=_known(gps.lat_deg) if gps.fix_type >= FIX_2D else None,
        gps_lon_deg=_known(gps.lon_deg) if gps.fix_type >= FIX_2D else None,
        nav_north_m=_known(nav[0]),
        nav_east_m=_known(nav[1]),
        gps_satellites=gps.satellites_visible,
        gps_fix_type=gps.fix_type,
        active_faults=sorted(injector.active_fault_ids),
    )
