"""Judge a run against its fault-free baseline: an outcome class and its metrics (docs/domain.md §8).

Thresholds are module constants so the documentation (docs/analysis.md) and the code cannot disagree.
"""

import math

import numpy as np

from sim_worker.analysis.damage import V_NE_MPS
from sim_worker.analysis.integrity import check_run
from sim_worker.engine.columns import SERVO_NAMES
from sim_worker.engine.result import RunResult
from sim_worker.specs.common import Outcome
from sim_worker.specs.mission import MissionSpec
from sim_worker.specs.results import FAULT_DETECTIONS, EndReason, EventKind, Metrics

# lost_control: out of the flight envelope for at least LOST_HOLD_S. The flight computer limits bank to
# 30 deg and pitch to +20/-26 deg, so these are states it would never command.
LOST_ROLL_RAD = math.radians(45.0)
LOST_PITCH_RAD = math.radians(35.0)
LOST_RATE_RADPS = 2.0
LOST_HOLD_S = 2.0
# lost_control: uncontrolled descent (the glide slope sinks ~3.5 m/s) or a stall (1-g stall ~20 m/s)
LOST_SINK_MPS = 20.0
LOST_AIRSPEED_MPS = 17.0
LOST_OVERSPEED_MPS = V_NE_MPS  # never-exceed speed of the airframe (docs/aircraft.md §8)
# degraded: a visible effect relative to the baseline
DEGRADED_ATTITUDE_DEV_RAD = math.radians(5.0)
DEGRADED_MISS_INCREASE_M = 5.0
DEGRADED_TIME_CHANGE_S = 3.0
DEGRADED_SURFACE_RMS_RAD = math.radians(1.0)


_SURFACE_COLUMNS = tuple(f"{g}_{n}" for g in ("cmd", "pos") for n in SERVO_NAMES[:4])


def fault_onset_s(run: RunResult) -> float | None:
    """Time of the first fault onset event, if any."""
    for e in run.events:
        if e.kind is EventKind.fault_onset:
            return e.t_s
    return None


def _sustained(mask: np.ndarray, *, dt_s: float, hold_s: float) -> bool:
    """True when `mask` holds for at least hold_s consecutive seconds."""
    need = max(1, round(hold_s / dt_s))
    run = 0
    for v in mask:
        run = run + 1 if v else 0
        if run >= need:
            return True
    return False


def _miss(run: RunResult, mission: MissionSpec) -> float:
    c = run.columns
    return float(math.hypot(c["north_m"][-1] - mission.target_north_m, c["east_m"][-1] - mission.target_east_m))


def assess_run(*, run: RunResult, baseline: RunResult | None, mission: MissionSpec) -> tuple[Outcome, Metrics]:
    """Outcome class and metrics of `run` (a baseline is assessed against the mission alone).

    Raises `RunRefused` (outcome `error`, with the reason) when the run is not a flight outcome at all: a
    state channel went non-finite or a planned fault never became active (`analysis/integrity.py`).
    """
    check_run(run)
    c = run.columns
    t = c["t_s"]
    dt = float(t[1] - t[0]) if t.size > 1 else 0.02
    onset = fault_onset_s(run)
    i0 = int(np.searchsorted(t, onset)) if onset is not None else 0
    impact = run.end_reason is EndReason.impact
    miss = _miss(run, mission)
    m = Metrics(
        miss_distance_m=miss,
        impact=impact,
        flight_time_s=float(run.end_time_s),
        end_reason=run.end_reason,
        mode_changes=sum(1 for e in run.events if e.kind is EventKind.mode),
    )
    after = slice(i0, None)
    roll, pitch = c["roll_rad"][after], c["pitch_rad"][after]
    rates = np.maximum.reduce([np.abs(c["p_radps"][after]), np.abs(c["q_radps"][after]), np.abs(c["r_radps"][after])])
    m.max_abs_roll_rad = float(np.max(np.abs(roll))) if roll.size else 0.0
    m.max_abs_pitch_rad = float(np.max(np.abs(pitch))) if pitch.size else 0.0
    m.peak_rate_radps = float(rates.max()) if rates.size else 0.0
    if onset is not None:
        north, east = c["north_m"][after], c["east_m"][after]
        m.distance_after_fault_m = float(np.sum(np.hypot(np.diff(north), np.diff(east)))) if north.size > 1 else 0.0
        for e in run.events:
            if e.kind is EventKind.detection and e.t_s >= onset and e.name in FAULT_DETECTIONS:
                m.detection_time_s = round(e.t_s - onset, 6)
                break

    if baseline is not None and onset is not None:
        b = baseline.columns
        n = min(t.size, b["t_s"].size)
        if n > i0:
            sl = slice(i0, n)
            m.peak_roll_dev_rad = float(np.max(np.abs(c["roll_rad"][sl] - b["roll_rad"][sl])))
            m.peak_pitch_dev_rad = float(np.max(np.abs(c["pitch_rad"][sl] - b["pitch_rad"][sl])))
            dyaw = (c["yaw_rad"][sl] - b["yaw_rad"][sl] + math.pi) % (2 * math.pi) - math.pi
            m.peak_yaw_dev_rad = float(np.max(np.abs(dyaw)))
            m.altitude_lost_m = float(max(0.0, np.max(b["alt_m"][sl] - c["alt_m"][sl])))
            m.surface_dev_rms_rad = max(
                float(np.sqrt(np.mean((c[col][sl] - b[col][sl]) ** 2))) for col in _SURFACE_COLUMNS
            )
    elif onset is not None:
        alt = c["alt_m"][after]
        m.altitude_lost_m = float(max(0.0, alt[0] - alt.min())) if alt.size else 0.0

    # --- classes, worst first
    sink = c["vd_mps"][after]
    lost = (
        _sustained(np.abs(roll) > LOST_ROLL_RAD, dt_s=dt, hold_s=LOST_HOLD_S)
        or _sustained(np.abs(pitch) > LOST_PITCH_RAD, dt_s=dt, hold_s=LOST_HOLD_S)
        or _sustained(rates > LOST_RATE_RADPS, dt_s=dt, hold_s=LOST_HOLD_S)
        or _sustained(sink > LOST_SINK_MPS, dt_s=dt, hold_s=LOST_HOLD_S)
        or _sustained(c["airspeed_mps"][after] < LOST_AIRSPEED_MPS, dt_s=dt, hold_s=LOST_HOLD_S)
        or _sustained(c["airspeed_mps"][after] > LOST_OVERSPEED_MPS, dt_s=dt, hold_s=LOST_HOLD_S)
    )
    if lost:
        return Outcome.lost_control, m
    if not impact or miss > mission.strike_radius_m:
        return Outcome.mission_failed, m
    if baseline is None or onset is None:
        return Outcome.nominal, m
    worst_dev = max(m.peak_roll_dev_rad or 0.0, m.peak_pitch_dev_rad or 0.0, m.peak_yaw_dev_rad or 0.0)
    base_modes = sum(1 for e in baseline.events if e.kind is EventKind.mode)
    visible = (
        worst_dev > DEGRADED_ATTITUDE_DEV_RAD
        or miss - _miss(baseline, mission) > DEGRADED_MISS_INCREASE_M
        or abs(run.end_time_s - baseline.end_time_s) > DEGRADED_TIME_CHANGE_S
        or m.mode_changes != base_modes
        or (m.surface_dev_rms_rad or 0.0) > DEGRADED_SURFACE_RMS_RAD
    )
    return (Outcome.degraded if visible else Outcome.nominal), m
