"""Trend of a developing fault and where the aircraft will come down (docs/diagnosis.md §4.2).

Trend: for faults that grow (a drifting attitude, a spoofed position that walks away, a receiver whose
accuracy degrades) the growth rate of the quantity that shows it is fitted over the post-detection segment
with a 95 % interval, and the time until it crosses a stated limit follows.

Impact: from the state at the detection — the best position estimate the log allows (the last trusted fix
carried on by the velocity), groundspeed, height, heading, the learnt wind — and the flight computer's
documented degraded behaviour: after a GPS loss it navigates on for `DR_LIMIT_S` by dead reckoning, then
glides with the throttle cut along its heading (the level-flight strategy) at the glide the airframe flies
in it. Otherwise it is assumed to fly on to the target. The still-air glide range at the detection is the
bench's "can still glide about N km" figure.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import stats as sstats

from sim_worker.diagnosis.detect import Analysed
from sim_worker.diagnosis.features import Segment
from sim_worker.diagnosis.observables import Observables
from sim_worker.specs.diagnosis import Prediction, Trend

DR_LIMIT_S = 30.0  # the reference flight computer's dead-reckoning limit before it gives up and glides
# The glide of the level-flight strategy (pitch ~3 deg, throttle 0), measured in the training campaign
# (docs/diagnosis.md §4.2): airspeed and sink rate; its ratio is the glide ratio for the range figure.
GLIDE_AIRSPEED_MPS = 25.2
GLIDE_SINK_MPS = 1.85
TRUST_MARGIN_S = 1.0  # the last fix trusted is this long before the detection
# Limits the trend is measured against.
ATTITUDE_LIMIT_RAD = math.radians(10.0)  # an attitude error the flight computer can no longer fly through
POSITION_LIMIT_M = 100.0  # a navigation error that misses any strike
EPH_LIMIT_M = 15.0  # an accuracy the flight computer's jump gate (6 x eph) no longer protects


def trend_of(*, mode: str, channel: str | None, an: Analysed, seg: Segment) -> Trend | None:
    """Growth of a developing fault, or None when the mode does not develop."""
    k = seg.detection_index
    t = an.t_s
    td = float(t[k])
    stop = int(np.searchsorted(t, td + 20.0, side="right"))
    if stop - k < 25:
        return None
    sl = slice(k, stop)
    if mode == "imu.drift" and seg.imu_axis is not None:
        y = an.residuals[f"ahrs_gyro_cum_{seg.imu_axis}"][sl]
        return _fit(t[sl], y - y[0], f"attitude error, {seg.imu_axis} axis", "rad", ATTITUDE_LIMIT_RAD)
    if mode == "gps.spoofing":
        drift = np.hypot(np.cumsum(an.residuals["gps_jump_n"][sl]), np.cumsum(an.residuals["gps_jump_e"][sl]))
        return _fit(t[sl], drift, "position error", "m", POSITION_LIMIT_M)
    return None


def _fit(t: np.ndarray, y: np.ndarray, quantity: str, unit: str, limit: float) -> Trend:
    fit = sstats.linregress(t, y)
    half = float(sstats.t.ppf(0.975, max(1, t.size - 2)) * fit.stderr)
    slope = float(fit.slope)
    value = float(fit.intercept + fit.slope * t[-1])
    ttl: float | None = None
    if abs(slope) > 0 and abs(value) < limit:
        reach = math.copysign(limit, slope) if slope else limit
        ttl = (reach - value) / slope if (reach - value) / slope > 0 else None
    elif abs(value) >= limit:
        ttl = 0.0
    return Trend(
        quantity=quantity,
        unit=unit,
        value=value,
        rate_per_s=slope,
        rate_ci95=(slope - half, slope + half),
        limit=limit,
        time_to_limit_s=ttl,
        fit_start_s=float(t[0]),
        fit_end_s=float(t[-1]),
    )


def _dead_reckoned(obs: Observables, an: Analysed, k: int) -> tuple[float, float, float, float]:
    """(north, east, vn, ve) at sample k: the last trusted fix carried on by the velocity."""
    t = an.t_s
    trust_t = t[k] - TRUST_MARGIN_S
    fix = (an.residuals["fix_new"] > 0.5) & (obs["gps_fix_type"] >= 3) & (t <= trust_t)
    idx = np.flatnonzero(fix)
    north, east = an.residuals["gps_north_m"], an.residuals["gps_east_m"]
    vn, ve = obs["gps_vn_mps"], obs["gps_ve_mps"]
    if idx.size == 0:
        return float(north[k]), float(east[k]), float(vn[k]), float(ve[k])
    j = int(idx[-1])
    # carry on with the fix's velocity; a spoofer moves the position, not the velocity
    dt = float(t[k] - t[j])
    return float(north[j] + vn[j] * dt), float(east[j] + ve[j] * dt), float(vn[j]), float(ve[j])


def predict_impact(obs: Observables, an: Analysed, *, made_at_s: float) -> Prediction | None:
    """Where and when the aircraft will come down, as seen at `made_at_s`."""
    t = an.t_s
    k = min(int(np.searchsorted(t, made_at_s)), t.size - 1)
    site = obs.site
    height = float(obs["baro_alt_m"][k] - site.ground_elev_m)
    if height <= 1.0:
        return None
    north, east, vn, ve = _dead_reckoned(obs, an, k)
    wind_n = float(np.nan_to_num(an.residuals["wind_n_mps"][k]))
    wind_e = float(np.nan_to_num(an.residuals["wind_e_mps"][k]))
    glide_ratio = GLIDE_AIRSPEED_MPS / GLIDE_SINK_MPS
    glide_range = height * glide_ratio
    gps_lost = bool(np.any(an.scores.get("gps_fix_loss", np.zeros(1))[k : k + 50] > 1.0)) or any(
        e.kind == "detection" and e.name == "gps_invalid" and e.t_s <= made_at_s + 5.0 and e.t_s >= made_at_s - 5.0
        for e in obs.events
    )
    basis: str
    to_target = math.hypot(site.target_north_m - north, site.target_east_m - east)
    if gps_lost:
        # dead reckoning towards the target for the flight computer's limit, then the glide on its heading
        gs = max(math.hypot(vn, ve), 5.0)
        course = math.atan2(site.target_east_m - east, site.target_north_m - north)
        leg = min(DR_LIMIT_S * gs, to_target)
        n1 = north + leg * math.cos(course)
        e1 = east + leg * math.sin(course)
        t1 = leg / gs
        # the sink rate of the flight so far (baro over the last second): level 0, on the glide slope > 0
        k0 = max(0, k - round(1.0 / obs.dt_s))
        sink_before = max(0.0, float(obs["baro_alt_m"][k0] - obs["baro_alt_m"][k]) / max(t[k] - t[k0], 1e-3))
        h1 = max(1.0, height - sink_before * t1)
        t_glide = h1 / GLIDE_SINK_MPS
        n2 = n1 + (GLIDE_AIRSPEED_MPS * math.cos(course) + wind_n) * t_glide
        e2 = e1 + (GLIDE_AIRSPEED_MPS * math.sin(course) + wind_e) * t_glide
        impact_t = float(t[k]) + t1 + t_glide
        basis = (
            f"GPS lost: dead reckoning to the target for {t1:.0f} s, then the level-flight glide "
            f"({GLIDE_AIRSPEED_MPS:.0f} m/s, sink {GLIDE_SINK_MPS:.2f} m/s) from {h1:.0f} m"
        )
    else:
        n2, e2 = site.target_north_m, site.target_east_m
        speed = max(site.cruise_speed_mps, 5.0)
        impact_t = float(t[k]) + to_target / speed
        basis = "navigation intact: the flight computer flies on to the target"
    miss = math.hypot(n2 - site.target_north_m, e2 - site.target_east_m)
    # reachable in a glide from here, with the wind along the way to the target
    along = (wind_n * (site.target_north_m - north) + wind_e * (site.target_east_m - east)) / max(to_target, 1.0)
    reach = height / GLIDE_SINK_MPS * max(0.0, GLIDE_AIRSPEED_MPS + along)
    return Prediction(
        made_at_s=round(float(t[k]), 6),
        impact_time_s=round(impact_t, 3),
        impact_north_m=round(n2, 2),
        impact_east_m=round(e2, 2),
        miss_distance_m=round(miss, 2),
        target_reachable=bool(reach >= to_target - site.strike_radius_m),
        glide_range_m=round(glide_range, 1),
        basis=basis,
    )
