"""Fault-state features of the post-detection segment (docs/diagnosis.md §2.3).

After a detection, the log from the detection time on is summarised into a fixed vector of numbers that do
not depend on which channel is hit (a family's score is its worst channel's), so a classifier trained on one
servo or axis judges another; and into a per-channel localisation used to name the channel. Each feature is
listed in `FEATURE_DOC` with its unit and meaning.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.signal import welch

from sim_worker import portable
from sim_worker.diagnosis import fits
from sim_worker.diagnosis.calibration import stat_channel, stat_family
from sim_worker.diagnosis.detect import Analysed
from sim_worker.diagnosis.observables import POSITION_RESOLUTION_RAD, THROTTLE_RESOLUTION, Observables
from sim_worker.diagnosis.signals import AXES, servo_columns
from sim_worker.engine.columns import MODE_NAMES

FAMILIES: tuple[str, ...] = (
    "ahrs_jump",
    "ahrs_rate",
    "ahrs_drift",
    "grav",
    "mag",
    "gps_jump",
    "gps_drift",
    "gps_air",
    "baro_gps",
    "baro_step",
    "air_step",
    "gps_sats_drop",
    "gps_sats_deficit",
    "gps_sats_short",
    "gps_fix_loss",
    "gps_eph_rise",
    "servo",
    "servo_rms",
    "servo_mean",
    "imu_dead",
)
EARLY_S = 2.0  # the first seconds after the detection: the cause, before the flight computer's reaction
SEGMENT_S = 20.0  # the segment the fault is characterised on
LOCALISE_S = 5.0  # a channel is implicated if its score exceeds 1 within this of the detection
_IMU_ANGLE = {"x": "imu_roll_rad", "y": "imu_pitch_rad", "z": "imu_yaw_rad"}
_IMU_RATE = {"x": "imu_p_radps", "y": "imu_q_radps", "z": "imu_r_radps"}


def _family_doc() -> dict[str, str]:
    doc: dict[str, str] = {}
    for f in FAMILIES:
        doc[f"{f}_trig"] = f"log(1 + peak {f} score) in the trigger window (0: not among the first evidence)"
        doc[f"{f}_early"] = f"log(1 + peak {f} score) in the first {EARLY_S:g} s after detection"
        doc[f"{f}_seg"] = f"log(1 + peak {f} score) in the first {SEGMENT_S:g} s"
        doc[f"{f}_persist"] = f"fraction of the first {SEGMENT_S:g} s with a {f} score above 1"
        doc[f"{f}_late"] = f"fraction of {SEGMENT_S / 2:g}-{SEGMENT_S * 1.5:g} s after detection above 1"
        doc[f"{f}_nch"] = f"channels of {f} above 1 within {LOCALISE_S:g} s"
    return doc


FEATURE_DOC: dict[str, str] = {
    **_family_doc(),
    "imu_step_rad": "AHRS-gyro disagreement accumulated across the detection (+-0.5 s), worst axis, rad",
    "imu_growth_rad": "... accumulated from 0.5 s to 15 s after the detection, rad",
    "imu_return": "how far the accumulated disagreement returned to its value before (1: back; 0: stayed)",
    "imu_jump_events": "separate AHRS jumps (score > 1 after >= 0.2 s without) in the segment",
    "imu_corr_motion": "|correlation| of the AHRS-gyro disagreement with the gyros' attitude step, from 0.5 s after"
    " the detection (a scale factor makes the disagreement follow the motion)",
    "imu_cum_corr": "the same on the accumulated disagreement and the accumulated motion",
    "imu_scale": "least-squares slope of the accumulated disagreement on the accumulated motion (k - 1 or 1 - k)",
    "imu_step_over_angle": "the step at the detection over the attitude then (at least 1 deg): k - 1 of a scale factor",
    "imu_grav_ratio": "gravity-reference disagreement over the AHRS-gyro one (attitude vs rate faults)",
    "imu_dead_signals": "IMU signals (attitude, rate, accel) reading exact zeros",
    "servo_gain": "fitted transmission gain of the worst servo (pos = k u + d) over 10 s",
    "servo_offset": "fitted offset d of the worst servo, deg (throttle: fraction x 10)",
    "servo_r2": "R^2 of that fit",
    "servo_pos_var_ratio": "std of the servo position change over std of the command change",
    "servo_burst_frac": "fraction of 0.5 s windows with the servo residual above its threshold",
    "servo_backlash": "|correlation| of the servo residual with the direction of the command's motion",
    "servo_is_throttle": "1 when the worst servo channel is the throttle",
    "servo_moves_per_s": "position changes of more than the feedback resolution per second, to the end of the log",
    "servo_range_ratio": "range of the position over range of the command, to the end of the log",
    "servo_frozen": "1 when the position never changed again after the detection (a stuck servo does not)",
    "gps_jump_log_m": "log10(1 + largest position jump) in the segment, m",
    "gps_drift_log_m": "log10(1 + largest 5 s position inconsistency), m",
    "gps_sats_min": "fewest satellites in the segment",
    "gps_sats_drop_n": "usual satellites minus the fewest",
    "gps_fix_min": "lowest fix type in the segment",
    "gps_eph_log": "log10(largest reported eph), m",
    "gps_zero_frac": "fraction of the segment with a zero position (no solution)",
    "gps_outage_s": "longest stretch without a 3D fix in the segment, s",
    "air_step_mps": "largest airspeed step the accelerometers do not explain, m/s",
    "baro_step_m": "largest baro step the GPS vertical speed does not explain, m",
    "fc_imu_hold": "1 when the flight computer enters imu_hold after the detection",
    "fc_inertial": "1 when it enters inertial navigation",
    "fc_level_flight": "1 when it enters the level-flight strategy",
    "fc_gps_sats": "1 when it rejects the GPS for too few satellites",
    "fc_gps_jump": "1 when it rejects the GPS for an implausible jump",
    "fc_gps_fix": "1 when it rejects the GPS for a lost fix or no fix",
    "osc_roll_power": "log10 of the 0.5-5 Hz power of the roll rate in the segment over the 20 s before",
    "osc_freq_hz": "dominant roll-rate frequency in the segment, Hz",
    "burr_power": "log10 of the 5-25 Hz power of the pitch rate in the segment over the 20 s before",
    "throttle_change": "mean commanded throttle 10 s after minus 5 s before the detection",
    "gamma_change_deg": "flight-path angle change (GPS) 10 s after vs 5 s before, deg",
    "positions_measured": "1 when the bench measures servo positions",
}
FEATURE_NAMES: tuple[str, ...] = tuple(FEATURE_DOC)


@dataclass
class Localisation:
    """Which channels are implicated per family, with their peak scores near the detection."""

    by_family: dict[str, dict[str, float]] = field(default_factory=dict)

    def channels(self, family: str, *, rel: float = 0.0) -> list[str]:
        """Channels of a family above 1 (and above `rel` of the family's worst), worst first."""
        per = self.by_family.get(family, {})
        if not per:
            return []
        top = max(per.values())
        return [ch for ch, v in sorted(per.items(), key=lambda kv: -kv[1]) if v > 1.0 and v >= rel * top]


@dataclass
class Segment:
    """The features of one detection, its localisation and the worst channels."""

    values: dict[str, float]
    localisation: Localisation
    late_localisation: Localisation  # the same over the whole segment (a slow channel shows late)
    imu_axis: str | None
    servo_channel: str | None
    detection_index: int

    def vector(self) -> np.ndarray:
        """The values in FEATURE_NAMES order."""
        return np.array([self.values[n] for n in FEATURE_NAMES], dtype=np.float64)


def _range(t: np.ndarray, start_s: float, stop_s: float) -> slice:
    return slice(int(np.searchsorted(t, start_s)), int(np.searchsorted(t, stop_s, side="right")))


def _corr(a: np.ndarray, b: np.ndarray) -> float:
    if a.size < 3 or np.std(a) == 0.0 or np.std(b) == 0.0:
        return 0.0
    return abs(fits.correlation(a, b))


def _power(x: np.ndarray, fs: float, lo: float, hi: float) -> tuple[float, float]:
    """(band power, dominant frequency) by Welch."""
    if x.size < 32:
        return 0.0, 0.0
    f, p = welch(x - np.mean(x), fs=fs, nperseg=min(128, x.size))
    band = (f >= lo) & (f <= hi)
    if not band.any():
        return 0.0, 0.0
    return float(np.trapezoid(p[band], f[band])), float(f[band][np.argmax(p[band])])


def segment_features(obs: Observables, an: Analysed) -> Segment | None:
    """Features of the segment after the detection; None when nothing was detected."""
    k0 = an.detection_index
    if k0 is None:
        return None
    t = an.t_s
    td = float(t[k0])
    v: dict[str, float] = {}
    early = _range(t, td, td + EARLY_S)
    seg = _range(t, td, td + SEGMENT_S)
    late = _range(t, td + SEGMENT_S / 2, td + SEGMENT_S * 1.5)
    loc = _range(t, td, td + LOCALISE_S)
    fam_scores: dict[str, list[str]] = {f: [] for f in FAMILIES}
    for name in an.scores:
        fam = stat_family(name)
        if fam in fam_scores:
            fam_scores[fam].append(name)
    localisation = Localisation()
    late_localisation = Localisation()
    for fam, names in fam_scores.items():
        if not names:
            for suffix in ("trig", "early", "seg", "persist", "late", "nch"):
                v[f"{fam}_{suffix}"] = 0.0
            continue
        stack = np.vstack([an.scores[n] for n in names])
        worst = stack.max(axis=0)
        trig = max((an.triggers.get(n, 0.0) for n in names), default=0.0)
        v[f"{fam}_trig"] = portable.log1p(float(trig))
        v[f"{fam}_early"] = portable.log1p(float(worst[early].max())) if worst[early].size else 0.0
        v[f"{fam}_seg"] = portable.log1p(float(worst[seg].max())) if worst[seg].size else 0.0
        v[f"{fam}_persist"] = float(np.mean(worst[seg] > 1.0)) if worst[seg].size else 0.0
        v[f"{fam}_late"] = float(np.mean(worst[late] > 1.0)) if worst[late].size else 0.0
        peaks = {
            stat_channel(n): float(stack[i, loc].max()) if stack[i, loc].size else 0.0 for i, n in enumerate(names)
        }
        localisation.by_family[fam] = peaks
        late_localisation.by_family[fam] = {
            stat_channel(n): float(stack[i, seg].max()) if stack[i, seg].size else 0.0 for i, n in enumerate(names)
        }
        v[f"{fam}_nch"] = float(sum(1 for p in peaks.values() if p > 1.0))

    imu_axis = _imu_features(obs, an, v, td, seg, localisation)
    servo_channel = _servo_features(obs, an, v, td, localisation)
    _gps_features(obs, an, v, seg)
    _reaction_features(obs, an, v, td)
    v["positions_measured"] = 1.0 if obs.servo_positions_measured else 0.0
    return Segment(
        values=v,
        localisation=localisation,
        late_localisation=late_localisation,
        imu_axis=imu_axis,
        servo_channel=servo_channel,
        detection_index=k0,
    )


def _imu_features(
    obs: Observables, an: Analysed, v: dict[str, float], td: float, seg: slice, loc: Localisation
) -> str | None:
    t = an.t_s
    axis_peaks = {a: 0.0 for a in AXES}
    for fam in ("ahrs_jump", "ahrs_rate", "ahrs_drift", "imu_dead"):
        for ch, p in loc.by_family.get(fam, {}).items():
            if ch in axis_peaks:
                axis_peaks[ch] = max(axis_peaks[ch], p)
    axis = max(axis_peaks, key=lambda a: axis_peaks[a])
    cum = an.residuals[f"ahrs_gyro_cum_{axis}"]
    e = an.residuals[f"ahrs_gyro_{axis}"]
    before = cum[int(np.searchsorted(t, td - 0.5))]
    at = cum[min(cum.size - 1, int(np.searchsorted(t, td + 0.5)))]
    end = cum[min(cum.size - 1, int(np.searchsorted(t, td + 15.0)))]
    span = np.abs(cum[seg] - before)
    v["imu_step_rad"] = float(abs(at - before))
    v["imu_growth_rad"] = float(abs(end - at))
    peak = float(span.max()) if span.size else 0.0
    v["imu_return"] = float(1.0 - abs(end - before) / peak) if peak > 0 else 0.0
    jumps = an.scores.get(f"ahrs_jump_{axis}")
    if jumps is not None:
        above = jumps[seg] > 1.0
        starts = np.flatnonzero(above[1:] & ~above[:-1]) + 1
        # distinct events: separated by at least 0.2 s without
        gap = max(1, round(0.2 / obs.dt_s))
        events = int(above[0]) + int(np.sum(np.diff(np.concatenate(([-gap * 2], starts))) >= gap)) if above.any() else 0
        v["imu_jump_events"] = float(events)
    else:
        v["imu_jump_events"] = 0.0
    angle = obs[_IMU_ANGLE[axis]]
    # after the step: does the disagreement follow the motion the gyros report?
    k1 = min(cum.size - 1, int(np.searchsorted(t, td + 0.5)))
    after = slice(k1, min(cum.size, int(np.searchsorted(t, td + SEGMENT_S))))
    motion = an.residuals[f"ahrs_pred_{axis}"]
    v["imu_corr_motion"] = _corr(e[after], motion[after])
    cum_motion = np.cumsum(motion[after])
    cum_err = cum[after] - cum[k1]
    v["imu_cum_corr"] = _corr(cum_err, cum_motion)
    span = float(np.ptp(cum_motion)) if cum_motion.size else 0.0
    v["imu_scale"] = fits.line_fit(cum_motion, cum_err).slope if span > np.radians(0.5) else 0.0
    at_angle = float(angle[an.detection_index]) if an.detection_index is not None else 0.0
    if axis == "z":
        at_angle = (at_angle + np.pi) % (2 * np.pi) - np.pi
    v["imu_step_over_angle"] = float(v["imu_step_rad"] / max(abs(at_angle), np.radians(1.0)))
    grav = max(v.get("grav_seg", 0.0), v.get("mag_seg", 0.0))
    ahrs = max(v.get("ahrs_jump_seg", 0.0), v.get("ahrs_rate_seg", 0.0), v.get("ahrs_drift_seg", 0.0))
    v["imu_grav_ratio"] = float(grav / ahrs) if ahrs > 0 else 0.0
    signals = (
        ("imu_roll_rad", "imu_pitch_rad", "imu_yaw_rad"),
        ("imu_p_radps", "imu_q_radps", "imu_r_radps"),
        ("imu_ax_mps2", "imu_ay_mps2", "imu_az_mps2"),
    )
    v["imu_dead_signals"] = float(sum(any(np.mean(obs[n][seg] == 0.0) > 0.5 for n in names) for names in signals))
    return axis if axis_peaks[axis] > 1.0 else None


def _servo_features(obs: Observables, an: Analysed, v: dict[str, float], td: float, loc: Localisation) -> str | None:
    names = (
        "servo_gain",
        "servo_offset",
        "servo_r2",
        "servo_pos_var_ratio",
        "servo_burst_frac",
        "servo_backlash",
        "servo_moves_per_s",
        "servo_range_ratio",
    )
    peaks: dict[str, float] = {}
    for fam in ("servo", "servo_rms", "servo_mean"):
        for ch, p in loc.by_family.get(fam, {}).items():
            peaks[ch] = max(peaks.get(ch, 0.0), p)
    if not peaks or max(peaks.values()) <= 1.0:
        for n in names:
            v[n] = 0.0
        v["servo_gain"] = 1.0
        v["servo_r2"] = 1.0
        v["servo_pos_var_ratio"] = 1.0
        v["servo_range_ratio"] = 1.0
        v["servo_frozen"] = 0.0
        v["servo_is_throttle"] = 0.0
        return None
    ch = max(peaks, key=lambda c: peaks[c])
    t = an.t_s
    fit = _range(t, td, td + 10.0)
    ok = an.residuals[f"servo_ok_{ch}"][fit] > 0.5
    x = an.residuals[f"servo_x_{ch}"][fit][ok]
    y = an.residuals[f"servo_y_{ch}"][fit][ok]
    scale = 10.0 if ch == "throttle" else float(np.degrees(1.0))
    if x.size > 10 and np.std(x) > 0:
        a_mat = np.column_stack((x, np.ones_like(x)))
        coef = fits.least_squares(a_mat, y)
        pred = fits.combine(a_mat, coef)
        ss = float(np.sum((y - np.mean(y)) ** 2))
        v["servo_gain"] = float(coef[0])
        # the intercept is (1 - a) d: one step of the actuator passes that share of an input offset
        share = 1.0 - an.actuators[ch].a if ch in an.actuators else 1.0
        v["servo_offset"] = float(coef[1] / max(1e-9, share) * scale)
        v["servo_r2"] = float(1.0 - np.sum((y - pred) ** 2) / ss) if ss > 0 else 1.0
    else:
        v["servo_gain"], v["servo_offset"], v["servo_r2"] = 1.0, 0.0, 1.0
    cmd_name, pos_name = servo_columns(ch)
    seg = _range(t, td, td + SEGMENT_S)
    dcmd = np.diff(obs[cmd_name][seg])
    dpos = np.diff(obs[pos_name][seg])
    v["servo_pos_var_ratio"] = float(np.std(dpos) / np.std(dcmd)) if dcmd.size and np.std(dcmd) > 0 else 1.0
    rms = an.scores.get(f"servo_rms_{ch}")
    if rms is not None and rms[seg].size:
        win = max(1, round(0.5 / obs.dt_s))
        blocks = (
            rms[seg][: (rms[seg].size // win) * win].reshape(-1, win).max(axis=1) if rms[seg].size >= win else rms[seg]
        )
        v["servo_burst_frac"] = float(np.mean(blocks > 1.0))
    else:
        v["servo_burst_frac"] = 0.0
    e = an.residuals[f"servo_{ch}"][seg]
    direction = np.sign(np.diff(obs[cmd_name][seg], prepend=obs[cmd_name][seg][:1]))
    v["servo_backlash"] = _corr(e, direction)
    v["servo_is_throttle"] = 1.0 if ch == "throttle" else 0.0
    # to the end of the log: a stuck servo never moves again, a loose one does once the command pushes through
    rest = slice(int(np.searchsorted(t, td + 0.2)), None)
    pos_rest, cmd_rest = obs[pos_name][rest], obs[cmd_name][rest]
    quantum = THROTTLE_RESOLUTION if ch == "throttle" else POSITION_RESOLUTION_RAD
    duration = max(float(t[-1] - t[rest.start]), obs.dt_s) if rest.start < t.size else obs.dt_s
    v["servo_moves_per_s"] = (
        float(np.sum(np.abs(np.diff(pos_rest)) > 1.5 * quantum) / duration) if pos_rest.size > 1 else 0.0
    )
    cmd_range = float(np.ptp(cmd_rest)) if cmd_rest.size else 0.0
    v["servo_range_ratio"] = float(np.ptp(pos_rest) / cmd_range) if cmd_range > 0 else 1.0
    v["servo_frozen"] = 1.0 if pos_rest.size > 1 and np.ptp(pos_rest) == 0.0 and cmd_range > 0 else 0.0
    return ch


def _gps_features(obs: Observables, an: Analysed, v: dict[str, float], seg: slice) -> None:
    jn, je = an.residuals["gps_jump_n"][seg], an.residuals["gps_jump_e"][seg]
    jump = np.hypot(jn, je)
    v["gps_jump_log_m"] = portable.log10(float(1.0 + jump.max())) if jump.size else 0.0
    dn, de = an.stats["gps_drift_n"][seg], an.stats["gps_drift_e"][seg]
    v["gps_drift_log_m"] = portable.log10(float(1.0 + np.hypot(dn, de).max())) if dn.size else 0.0
    sats = obs["gps_satellites"][seg]
    usual = an.residuals["usual_satellites"]
    u = (
        float(np.nan_to_num(usual[seg.start], nan=float(sats[0]) if sats.size else 0.0))
        if seg.start < usual.size
        else 0.0
    )
    v["gps_sats_min"] = float(sats.min()) if sats.size else 0.0
    v["gps_sats_drop_n"] = float(u - sats.min()) if sats.size else 0.0
    fix = obs["gps_fix_type"][seg]
    v["gps_fix_min"] = float(fix.min()) if fix.size else 3.0
    eph = obs["gps_eph_m"][seg]
    v["gps_eph_log"] = portable.log10(float(max(eph.max(), 0.01))) if eph.size else 0.0
    zero = obs["gps_lat_deg"][seg] == 0.0
    v["gps_zero_frac"] = float(np.mean(zero)) if zero.size else 0.0
    no3d = fix < 3
    longest, run = 0, 0
    for bad in no3d:
        run = run + 1 if bad else 0
        longest = max(longest, run)
    v["gps_outage_s"] = float(longest * obs.dt_s)
    v["air_step_mps"] = float(an.stats["air_step"][seg].max()) if seg.stop > seg.start else 0.0
    v["baro_step_m"] = float(an.stats["baro_step"][seg].max()) if seg.stop > seg.start else 0.0


def _reaction_features(obs: Observables, an: Analysed, v: dict[str, float], td: float) -> None:
    t = an.t_s
    modes = {MODE_NAMES[int(m)] for m in np.unique(obs["mode"][_range(t, td, t[-1] + 1.0)]) if 0 <= m < len(MODE_NAMES)}
    v["fc_imu_hold"] = 1.0 if "imu_hold" in modes else 0.0
    v["fc_inertial"] = 1.0 if "inertial" in modes else 0.0
    v["fc_level_flight"] = 1.0 if "level_flight" in modes else 0.0
    reasons = [e.reason for e in obs.events if e.kind == "detection" and e.name == "gps_invalid" and e.t_s >= td - 1.0]
    v["fc_gps_sats"] = 1.0 if any("satellites" in r for r in reasons) else 0.0
    v["fc_gps_jump"] = 1.0 if any("jump" in r for r in reasons) else 0.0
    v["fc_gps_fix"] = 1.0 if any("fix" in r for r in reasons) else 0.0
    fs = 1.0 / obs.dt_s
    seg = _range(t, td, td + SEGMENT_S)
    pre = _range(t, td - SEGMENT_S, td)
    p_seg, f_seg = _power(obs["imu_p_radps"][seg], fs, 0.5, 5.0)
    p_pre, _ = _power(obs["imu_p_radps"][pre], fs, 0.5, 5.0)
    v["osc_roll_power"] = portable.log10(float((p_seg + 1e-12) / (p_pre + 1e-12)))
    v["osc_freq_hz"] = f_seg
    b_seg, _ = _power(obs["imu_q_radps"][seg], fs, 5.0, fs / 2)
    b_pre, _ = _power(obs["imu_q_radps"][pre], fs, 5.0, fs / 2)
    v["burr_power"] = portable.log10(float((b_seg + 1e-12) / (b_pre + 1e-12)))
    thr = obs["cmd_throttle_norm"]
    after = thr[_range(t, td, td + 10.0)]
    before = thr[_range(t, td - 5.0, td)]
    v["throttle_change"] = float(np.mean(after) - np.mean(before)) if after.size and before.size else 0.0
    vn, ve = obs["gps_vn_mps"], obs["gps_ve_mps"]
    vd = obs.get("gps_vd_mps")
    if vd is not None:
        gamma = np.degrees(portable.atan2(-vd, np.maximum(np.hypot(vn, ve), 1.0)))
        g_after = gamma[_range(t, td + 5.0, td + 10.0)]
        g_before = gamma[_range(t, td - 5.0, td)]
        v["gamma_change_deg"] = float(np.mean(g_after) - np.mean(g_before)) if g_after.size and g_before.size else 0.0
    else:
        v["gamma_change_deg"] = 0.0
