"""The damage effect of a run beside its outcome class: what the fault did to the mission and to the platform,
as numbers against the airframe's limits (docs/aircraft.md §8) and against the fault-free baseline.

This is the assessment of what happened, so it reads the true state (unlike the diagnosis, which never does).
"""

import math

import numpy as np

from sim_worker.engine.columns import SERVO_NAMES
from sim_worker.engine.result import RunResult
from sim_worker.specs.mission import MissionSpec
from sim_worker.specs.results import DamageEffect, EndReason, LimitCheck, Metrics, MissionEffect, PlatformEffect
from sim_worker.units import G0_MPS2, ISA_RHO0_KGPM3, isa_density_kgpm3_array

# Airframe limits (docs/aircraft.md §8)
V_NE_MPS = 55.0  # never-exceed true airspeed
LOAD_FACTOR_MAX_G = 3.8  # limit manoeuvring load factor, positive ...
LOAD_FACTOR_MIN_G = -1.5  # ... and negative
DYNAMIC_PRESSURE_MAX_PA = 0.5 * ISA_RHO0_KGPM3 * V_NE_MPS**2  # q at V_NE at sea level: 1853 Pa
ALPHA_STALL_RAD = math.radians(13.0)  # CLmax of the aero table; negative stall at -14 deg
ALPHA_STALL_NEG_RAD = math.radians(-14.0)
SERVO_TRAVEL_RAD = 0.436  # +-25 deg
SATURATION_SHARE = 0.98  # a surface within 2 % of its stop is saturated
BEST_GLIDE_RATIO = 12.7  # still-air L/D at best glide (docs/aircraft.md §6)
AIRBORNE_AGL_M = 1.0  # loads and stall count only in the air


def _time_where(mask: np.ndarray, dt_s: float) -> float:
    return round(float(np.count_nonzero(mask)) * dt_s, 6)


def _platform(run: RunResult, i0: int) -> PlatformEffect:
    """Loads, speeds, stall, saturation and impact from sample `i0` (the onset; 0 for a baseline) on."""
    c = run.columns
    t = c["t_s"]
    dt = float(t[1] - t[0]) if t.size > 1 else 0.02
    sl = slice(i0, None)
    airborne = c["alt_agl_m"][sl] > AIRBORNE_AGL_M  # the ground's reaction at impact is not a flight load
    n_g = -c["az_mps2"][sl][airborne] / G0_MPS2  # body-z specific force: 1 g in level flight
    v = c["airspeed_mps"][sl]
    q = 0.5 * isa_density_kgpm3_array(c["alt_m"][sl]) * v * v
    alpha = c["alpha_rad"][sl]
    pos = np.abs(np.stack([c[f"pos_{n}"][sl] for n in SERVO_NAMES[:4]]))
    saturated = np.any(pos >= SATURATION_SHARE * SERVO_TRAVEL_RAD, axis=0)
    soc = c["battery_soc_norm"]
    out = PlatformEffect(
        peak_load_factor_g=float(n_g.max()) if n_g.size else 1.0,
        min_load_factor_g=float(n_g.min()) if n_g.size else 1.0,
        peak_dynamic_pressure_pa=float(q.max()) if q.size else 0.0,
        peak_airspeed_mps=float(v.max()) if v.size else 0.0,
        overspeed_time_s=_time_where(v > V_NE_MPS, dt),
        stall_time_s=_time_where(airborne & ((alpha > ALPHA_STALL_RAD) | (alpha < ALPHA_STALL_NEG_RAD)), dt),
        surface_saturation_time_s=_time_where(saturated, dt),
        battery_used_norm=float(soc[0] - soc[-1]) if soc.size else 0.0,
    )
    if run.end_reason is EndReason.impact:
        vn, ve, vd = c["vn_mps"][-1], c["ve_mps"][-1], c["vd_mps"][-1]
        out.impact_speed_mps = float(math.sqrt(vn * vn + ve * ve + vd * vd))
        out.impact_flight_path_rad = float(math.atan2(-vd, math.hypot(vn, ve)))  # < 0: descending
    return out


def _mission(
    run: RunResult, mission: MissionSpec, metrics: Metrics, onset_s: float | None, detected_at_s: float | None
) -> MissionEffect:
    c = run.columns
    t = c["t_s"]
    out = MissionEffect(
        miss_distance_m=float(metrics.miss_distance_m or 0.0),
        target_reached=bool(metrics.impact and (metrics.miss_distance_m or 0.0) <= mission.strike_radius_m),
        altitude_lost_m=metrics.altitude_lost_m,
    )
    if onset_s is None:
        return out
    if run.end_reason is EndReason.impact:
        out.time_to_impact_s = round(float(run.end_time_s - onset_s), 6)
    at_s = detected_at_s if detected_at_s is not None else onset_s
    k = min(int(np.searchsorted(t, at_s)), t.size - 1)
    height = max(0.0, float(c["alt_agl_m"][k]))
    dist = float(math.hypot(mission.target_north_m - c["north_m"][k], mission.target_east_m - c["east_m"][k]))
    out.assessed_at_s = round(float(t[k]), 6)
    out.assessed_at = "detection" if detected_at_s is not None else "onset"
    out.glide_range_m = height * BEST_GLIDE_RATIO
    out.target_distance_m = dist
    out.target_reachable = out.glide_range_m >= max(0.0, dist - mission.strike_radius_m)
    return out


def _checks(p: PlatformEffect) -> list[LimitCheck]:
    return [
        LimitCheck(name="load factor, positive", value=p.peak_load_factor_g, limit=LOAD_FACTOR_MAX_G, unit="g",
                   exceeded=p.peak_load_factor_g > LOAD_FACTOR_MAX_G),
        LimitCheck(name="load factor, negative", value=p.min_load_factor_g, limit=LOAD_FACTOR_MIN_G, unit="g",
                   exceeded=p.min_load_factor_g < LOAD_FACTOR_MIN_G),
        LimitCheck(name="dynamic pressure", value=p.peak_dynamic_pressure_pa, limit=DYNAMIC_PRESSURE_MAX_PA,
                   unit="Pa", exceeded=p.peak_dynamic_pressure_pa > DYNAMIC_PRESSURE_MAX_PA),
        LimitCheck(name="airspeed", value=p.peak_airspeed_mps, limit=V_NE_MPS, unit="m/s",
                   exceeded=p.overspeed_time_s > 0.0),
        LimitCheck(name="time stalled", value=p.stall_time_s, limit=0.0, unit="s", exceeded=p.stall_time_s > 0.0),
    ]


def damage_effect(
    *,
    run: RunResult,
    baseline: RunResult | None,
    metrics: Metrics,
    onset_s: float | None,
    detected_at_s: float | None = None,
) -> DamageEffect:
    """Mission and platform effect of `run` from its onset on (the whole flight for a baseline), each platform
    figure against its limit, and the baseline's platform figures over the same stretch for comparison.

    `detected_at_s` (absolute): when the fault was detected (the flight computer's or the analysis's detection);
    the mission's "still reachable" is judged there, else at the onset."""
    t = run.columns["t_s"]
    i0 = int(np.searchsorted(t, onset_s)) if onset_s is not None else 0
    platform = _platform(run, i0)
    ref = None
    if baseline is not None and baseline.columns["t_s"].size > i0:
        ref = _platform(baseline, i0)
    return DamageEffect(
        mission=_mission(run, run.spec.mission, metrics, onset_s, detected_at_s),
        platform=platform,
        baseline_platform=ref,
        limits=_checks(platform),
    )
