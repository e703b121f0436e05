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

from sim_worker.diagnosis import fits
from sim_worker.diagnosis.detect import Analysed
from sim_worker.diagnosis.features import Segment
from sim_worker.diagnosis.observables import Observables
from sim_worker.specs.diagnosis import Prediction, Trend

DR_LIMIT_S = 30.0  # the reference flight computer's dead-reckoning limit before it gives up and glides
FC_JUMP_GATE_M = 60.0  # ... and the position jump past which it rejects a fix (docs/domain.md, flight computer)
# The glide of the level-flight strategy (pitch ~3 deg, throttle 0), measured in the training campaign
# (docs/diagnosis.md §4.2): airspeed and sink rate; its ratio is the glide ratio for the range figure.
GLIDE_AIRSPEED_MPS = 25.2
GLIDE_SINK_MPS = 1.85
TRUST_MARGIN_S = 1.0  # the last fix trusted is this long before the detection
TREND_WINDOW_S = 20.0
EXTRAPOLATE = False
PREDICT_AFTER_S = 10.0  # the impact is predicted this long after the detection, from the log up to then
# Limits the trend is measured against.
ATTITUDE_LIMIT_RAD = math.radians(10.0)  # an attitude error the flight computer can no longer fly through
POSITION_LIMIT_M = 100.0  # a navigation error that misses any strike
EPH_LIMIT_M = 15.0  # an accuracy the flight computer's jump gate (6 x eph) no longer protects


def trend_of(
    *, mode: str, channel: str | None, an: Analysed, seg: Segment, until_s: float | None = None
) -> Trend | None:
    """Growth of a developing fault (fitted over up to 20 s after the detection, not past `until_s`), or None
    when the mode does not develop."""
    k = seg.detection_index
    t = an.t_s
    td = float(t[k])
    end = td + TREND_WINDOW_S if until_s is None else min(td + TREND_WINDOW_S, until_s)
    stop = int(np.searchsorted(t, end, side="right"))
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
    fit = fits.line_fit(t, y)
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


def _dead_reckoned(
    obs: Observables, an: Analysed, k: int, *, trust_until_s: float, gps_velocity: bool
) -> tuple[float, float, float, float]:
    """(north, east, vn, ve) at sample k: the last fix trusted (before `trust_until_s`) carried on to now by
    the GPS velocity (a spoofer moves the position, not the velocity) or, without a usable GPS velocity, by
    air-data dead reckoning (true airspeed along the AHRS heading plus the wind learnt before)."""
    t = an.t_s
    fix = (an.residuals["fix_new"] > 0.5) & (obs["gps_fix_type"] >= 3) & (t <= trust_until_s)
    idx = np.flatnonzero(fix)
    north, east = an.residuals["gps_north_m"], an.residuals["gps_east_m"]
    if idx.size == 0:
        return float(north[k]), float(east[k]), float(obs["gps_vn_mps"][k]), float(obs["gps_ve_mps"][k])
    j = int(idx[-1])
    sl = slice(j, k + 1)
    if gps_velocity:
        vn, ve = obs["gps_vn_mps"][sl], obs["gps_ve_mps"][sl]
    else:
        tas, yaw, pitch = an.residuals["tas_mps"][sl], obs["imu_yaw_rad"][sl], obs["imu_pitch_rad"][sl]
        wind_n = float(np.nan_to_num(an.residuals["wind_n_mps"][j]))
        wind_e = float(np.nan_to_num(an.residuals["wind_e_mps"][j]))
        vn = tas * np.cos(pitch) * np.cos(yaw) + wind_n
        ve = tas * np.cos(pitch) * np.sin(yaw) + wind_e
    dt = np.diff(t[sl], prepend=t[j])
    return (
        float(north[j] + np.sum(vn * dt)),
        float(east[j] + np.sum(ve * dt)),
        float(vn[-1]),
        float(ve[-1]),
    )


def predict_impact(
    obs: Observables,
    an: Analysed,
    *,
    made_at_s: float,
    detected_s: float,
    mode: str | None,
    trend: Trend | None = None,
) -> Prediction | None:
    """Where and when the aircraft will come down, as seen at `made_at_s` (nothing later is used)."""
    t = an.t_s
    k = min(int(np.searchsorted(t, made_at_s)), t.size - 1)
    site = obs.site
    height = float(obs["baro_alt_m"][k] - site.ground_elev_m)
    if height <= 1.0:
        return None
    gps_fault = mode is not None and mode.startswith("gps.")
    north, east, vn, ve = _dead_reckoned(
        obs,
        an,
        k,
        trust_until_s=detected_s - TRUST_MARGIN_S if gps_fault else made_at_s,
        gps_velocity=mode not in ("gps.interruption", "gps.weaker_signal"),
    )
    wind_n = float(np.nan_to_num(an.residuals["wind_n_mps"][k]))
    wind_e = float(np.nan_to_num(an.residuals["wind_e_mps"][k]))
    glide_range = height * GLIDE_AIRSPEED_MPS / GLIDE_SINK_MPS
    gs = max(math.hypot(vn, ve), 5.0)
    k0 = max(0, k - round(2.0 / obs.dt_s))
    climb = float(obs["baro_alt_m"][k] - obs["baro_alt_m"][k0]) / max(float(t[k] - t[k0]), 1e-3)
    to_target = math.hypot(site.target_north_m - north, site.target_east_m - east)
    if _gps_rejected(obs, an, k, mode):
        # dead reckoning on towards the target for the flight computer's limit (climbing to cruise or sinking
        # as it was), then the level-flight glide along that course with the throttle cut, drifting with the
        # wind (the slow-down to the glide speed costs about the height it could have gained: drag)
        course = math.atan2(site.target_east_m - east, site.target_north_m - north)
        leg = min(DR_LIMIT_S * gs, to_target)
        t1 = leg / gs
        n1 = north + leg * math.cos(course)
        e1 = east + leg * math.sin(course)
        ceiling = max(height, site.cruise_alt_agl_m)
        h1 = min(ceiling, max(1.0, height + climb * t1))
        t_glide = h1 / GLIDE_SINK_MPS
        n2 = n1 + (GLIDE_AIRSPEED_MPS * math.cos(course) + wind_n) * t_glide
        e2 = e1 + (GLIDE_AIRSPEED_MPS * math.sin(course) + wind_e) * t_glide
        impact_t = float(t[k]) + t1 + t_glide
        basis = (
            f"GPS rejected: dead reckoning towards the target for {t1:.0f} s, then the level-flight glide "
            f"({GLIDE_AIRSPEED_MPS:.0f} m/s, sink {GLIDE_SINK_MPS:.2f} m/s) from {h1:.0f} m"
        )
    elif mode == "gps.spoofing":
        # the flight computer still trusts the spoofed fix: it steers the spoofed position onto the target,
        # so the aircraft lands the spoofing offset away from it (the offset growing at its trend)
        off_n, off_e = _spoof_offset(an, k)
        impact_t = float(t[k]) + to_target / gs
        if EXTRAPOLATE and trend is not None and trend.rate_per_s > 0:
            scale = 1.0 + trend.rate_per_s * (impact_t - float(t[k])) / max(math.hypot(off_n, off_e), 1.0)
            off_n, off_e = off_n * scale, off_e * scale
        n2, e2 = site.target_north_m - off_n, site.target_east_m - off_e
        basis = "spoofed fix still trusted: the flight computer steers the spoofed position onto the target"
    else:
        n2, e2 = site.target_north_m, site.target_east_m
        impact_t = float(t[k]) + to_target / max(site.cruise_speed_mps, 5.0)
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


def _gps_rejected(obs: Observables, an: Analysed, k: int, mode: str | None) -> bool:
    """Will the flight computer navigate without GPS? What it reported up to now, or what its documented
    checks make of the judged fault (no fix, too few satellites, a jump past its gate)."""
    t_now = float(an.t_s[k])
    if any(e.kind == "detection" and e.name == "gps_invalid" and e.t_s <= t_now for e in obs.events):
        return True
    if mode in ("gps.interruption", "gps.weaker_signal"):
        return True
    if mode == "gps.spoofing":
        jump = float(np.max(np.hypot(an.residuals["gps_jump_n"][: k + 1], an.residuals["gps_jump_e"][: k + 1])))
        return jump > FC_JUMP_GATE_M
    return False


def _spoof_offset(an: Analysed, k: int) -> tuple[float, float]:
    """Spoofed minus dead-reckoned position now: the position inconsistency accumulated since it began."""
    start = max(0, k - round(60.0 / max(float(an.t_s[1] - an.t_s[0]), 1e-3))) if an.t_s.size > 1 else 0
    return float(np.sum(an.residuals["gps_jump_n"][start : k + 1])), float(
        np.sum(an.residuals["gps_jump_e"][start : k + 1])
    )
