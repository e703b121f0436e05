"""The explainable layer: residual rules that score every catalog mode from the segment features
(docs/diagnosis.md §3.2), with the evidence for and against each — the fault catalog read backwards.

A rule is a product of soft conditions on features; each condition contributes its sentence to the evidence
for (when it holds) or against (when it does not). The thresholds are the physics of the mode, stated in its
units (a stuck servo's position does not move while its command does; a transient returns; spoofing moves the
position and not the velocity), not fitted numbers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from sim_worker.diagnosis.features import Segment
from sim_worker.faults.catalog import CATALOG

# The satellite count that separates a weak signal (still usable) from a weaker one: below it a receiver's
# solution is too poor to navigate on (docs/diagnosis.md §3.2; the reference flight computer rejects it too).
USABLE_SATELLITES = 8
MODES: tuple[str, ...] = tuple(CATALOG)  # every catalog mode, in catalog order


def component_of(mode: str | None) -> str:
    """`servo.stuck` -> `servo`; None -> `none`."""
    return mode.split(".", 1)[0] if mode else "none"


@dataclass
class RuleResult:
    """A mode's rule score and its reasons."""

    mode: str
    score: float
    evidence_for: list[str] = field(default_factory=list)
    evidence_against: list[str] = field(default_factory=list)


class _Rule:
    """Accumulates soft conditions: each multiplies the score by its truth degree in [floor, 1]."""

    def __init__(self, mode: str) -> None:
        self.result = RuleResult(mode=mode, score=1.0)

    def need(self, degree: float, text: str, *, floor: float = 0.02) -> _Rule:
        d = min(1.0, max(floor, degree))
        self.result.score *= d
        (self.result.evidence_for if d >= 0.5 else self.result.evidence_against).append(text)
        return self

    def avoid(self, degree: float, text: str, *, floor: float = 0.02) -> _Rule:
        d = min(1.0, max(0.0, degree))
        self.result.score *= max(floor, 1.0 - d)
        (self.result.evidence_against if d >= 0.5 else self.result.evidence_for).append(text)
        return self


def _ramp(x: float, lo: float, hi: float) -> float:
    """0 at or below lo, 1 at or above hi, linear between."""
    if hi == lo:
        return 1.0 if x >= hi else 0.0
    return min(1.0, max(0.0, (x - lo) / (hi - lo)))


def _hit(v: dict[str, float], family: str) -> float:
    """How strongly a residual family is evidence (0: below threshold, 1: twice it or more)."""
    return _ramp(math.expm1(v.get(f"{family}_seg", 0.0)), 1.0, 2.0)


def _first(v: dict[str, float], family: str) -> float:
    """1 when the family was among the first evidence at the detection."""
    return 1.0 if v.get(f"{family}_trig", 0.0) > 0.0 else 0.0


def _gps_any(v: dict[str, float]) -> float:
    families = (
        "gps_jump",
        "gps_drift",
        "gps_sats_drop",
        "gps_sats_deficit",
        "gps_sats_short",
        "gps_fix_loss",
        "gps_eph_rise",
    )
    return max(_first(v, f) for f in families)


def _imu_any(v: dict[str, float]) -> float:
    return max(_first(v, f) for f in ("ahrs_jump", "ahrs_rate", "ahrs_drift", "imu_dead"))


def _servo_any(v: dict[str, float]) -> float:
    return max(_first(v, f) for f in ("servo", "servo_rms", "servo_mean"))


def _rules(v: dict[str, float]) -> list[RuleResult]:
    out: list[_Rule] = []
    sats_min = v["gps_sats_min"]
    drop = v["gps_sats_drop_n"]
    gps = _gps_any(v)
    imu = _imu_any(v)
    servo = _servo_any(v)
    jump_m = 10 ** v["gps_jump_log_m"] - 1.0
    drift_m = 10 ** v["gps_drift_log_m"] - 1.0

    r = _Rule("gps.interruption").need(gps, "the GPS gave the first evidence")
    r.need(1.0 if sats_min == 0 else 0.0, f"{sats_min:.0f} satellites reported (a cut signal reports none)")
    r.need(max(_ramp(v["gps_zero_frac"], 0.05, 0.3), v["fc_gps_fix"]), "no GPS solution")
    out.append(r)

    r = _Rule("gps.weaker_signal").need(gps, "the GPS gave the first evidence")
    r.need(_ramp(drop, 1.5, 3.0), f"satellites fell by {drop:.0f}")
    r.need(1.0 if 0 < sats_min < USABLE_SATELLITES else 0.0, f"{sats_min:.0f} satellites left: too few to navigate on")
    out.append(r)

    r = _Rule("gps.weak_signal").need(gps, "the GPS gave the first evidence")
    r.need(
        max(_ramp(drop, 1.5, 3.0), _hit(v, "gps_sats_deficit"), _hit(v, "gps_sats_short")),
        f"satellites fell by {drop:.0f}",
    )
    r.need(1.0 if sats_min >= USABLE_SATELLITES else 0.0, f"{sats_min:.0f} satellites left: still usable")
    r.avoid(_ramp(jump_m, 30.0, 100.0), f"a position jump of {jump_m:.0f} m")
    out.append(r)

    r = _Rule("gps.spoofing").need(gps, "the GPS gave the first evidence")
    r.need(
        max(_ramp(jump_m, 20.0, 60.0), _ramp(drift_m, 20.0, 60.0)),
        f"the position moved {max(jump_m, drift_m):.0f} m more than its velocity explains",
    )
    r.avoid(_ramp(drop, 1.5, 3.0), "the satellite count fell")
    r.avoid(_ramp(v["gps_zero_frac"], 0.05, 0.3), "the GPS solution went to zero")
    out.append(r)

    r = _Rule("imu.disconnection").need(
        max(_hit(v, "imu_dead"), _ramp(v["imu_dead_signals"], 0.5, 1.0)), "IMU outputs read exact zeros"
    )
    out.append(r)

    step, growth, ret = v["imu_step_rad"], v["imu_growth_rad"], v["imu_return"]
    r = _Rule("imu.transient").need(imu, "the IMU consistency check gave the first evidence")
    r.need(_first(v, "ahrs_jump"), "an AHRS jump the gyros do not see")
    r.need(_ramp(ret, 0.5, 0.8), f"the attitude came back ({ret:.0%} of the excursion)")
    r.avoid(_hit(v, "imu_dead"), "IMU outputs read zeros")
    out.append(r)

    r = _Rule("imu.bias").need(imu, "the IMU consistency check gave the first evidence")
    r.need(
        max(_first(v, "ahrs_jump"), _ramp(v["ahrs_rate_persist"], 0.3, 0.7)),
        "a step in the AHRS attitude, or a steady gyro rate error",
    )
    r.avoid(_ramp(ret, 0.5, 0.8), "the attitude came back")
    r.avoid(
        _ramp(max(v["imu_corr_motion"], v["imu_cum_corr"]) * _ramp(abs(v["imu_scale"]), 0.03, 0.08), 0.5, 0.8),
        "the error follows the motion (a scale factor)",
    )
    r.avoid(_hit(v, "imu_dead"), "IMU outputs read zeros")
    out.append(r)

    r = _Rule("imu.drift").need(imu, "the IMU consistency check gave the first evidence")
    r.need(
        _ramp(growth, max(0.02, 1.5 * step), max(0.05, 3.0 * step)),
        f"the disagreement grew by {math.degrees(growth):.1f} deg after the detection",
    )
    r.avoid(_first(v, "ahrs_jump"), "it started with a jump")
    r.avoid(_hit(v, "imu_dead"), "IMU outputs read zeros")
    out.append(r)

    r = _Rule("imu.multiplicative").need(imu, "the IMU consistency check gave the first evidence")
    r.need(
        _ramp(max(v["imu_corr_motion"], v["imu_cum_corr"]) * _ramp(abs(v["imu_scale"]), 0.03, 0.08), 0.5, 0.8),
        "the error is proportional to the motion (a scale factor)",
    )
    r.avoid(_hit(v, "imu_dead"), "IMU outputs read zeros")
    out.append(r)

    r = _Rule("mag.bias").need(_first(v, "mag"), "the magnetometer disagrees with the attitude and the site field")
    r.avoid(imu, "the AHRS disagrees with its gyros too (an attitude fault)")
    out.append(r)

    r = _Rule("airspeed.bias").need(
        _first(v, "air_step"), f"the airspeed stepped {v['air_step_mps']:.1f} m/s with no acceleration to match"
    )
    r.avoid(max(gps, imu, servo), "another sensor or a servo gave evidence first")
    out.append(r)

    r = _Rule("baro.bias").need(
        max(_first(v, "baro_step"), _first(v, "baro_gps")),
        f"the baro altitude stepped {v['baro_step_m']:.0f} m against the GPS vertical speed",
    )
    r.avoid(max(gps, imu, servo), "another sensor or a servo gave evidence first")
    out.append(r)

    gain, offset, ratio = v["servo_gain"], v["servo_offset"], v["servo_pos_var_ratio"]
    burst, backlash = v["servo_burst_frac"], v["servo_backlash"]
    moves = v["servo_moves_per_s"]
    r = _Rule("servo.stuck").need(servo, "a servo's position disagrees with its command")
    r.need(_ramp(0.2 - ratio, 0.0, 0.15), f"its position moves {ratio:.0%} as much as its command")
    r.need(
        max(v["servo_frozen"], 0.3),
        "its position never changed again" if v["servo_frozen"] else f"it still moved ({moves:.2f} times a second)",
    )
    out.append(r)

    r = _Rule("servo.bias").need(servo, "a servo's position disagrees with its command")
    r.need(_ramp(abs(offset), 0.3, 0.8), f"a steady offset of {offset:.1f} deg")
    r.need(_ramp(0.08 - abs(gain - 1.0), 0.0, 0.05), f"the transmission gain is {gain:.2f}")
    r.avoid(_ramp(burst, 0.05, 0.2) * _ramp(0.9 - burst, 0.0, 0.2), "the disagreement comes in bursts")
    out.append(r)

    r = _Rule("servo.damage").need(servo, "a servo's position disagrees with its command")
    r.need(_ramp(0.97 - gain, 0.0, 0.05) * _ramp(gain, 0.2, 0.4), f"the transmission gain is {gain:.2f}")
    r.avoid(_ramp(backlash, 0.3, 0.5), "the error follows the direction of motion (free play)")
    r.avoid(_ramp(0.2 - ratio, 0.0, 0.15), "the position does not move")
    out.append(r)

    r = _Rule("servo.loose").need(servo, "a servo's position disagrees with its command")
    r.need(_ramp(backlash, 0.2, 0.4), f"the error follows the direction of motion (free play, r = {backlash:.2f})")
    r.need(_ramp(moves, 0.1, 0.5), f"it still moves ({moves:.2f} times a second) once the command pushes through")
    out.append(r)

    r = _Rule("servo.jitter").need(servo, "a servo's position disagrees with its command")
    r.need(_ramp(burst, 0.03, 0.1), f"in bursts ({burst:.0%} of the time)")
    r.need(_ramp(0.9 - v["servo_r2"], 0.0, 0.3), "not explained by a gain or an offset")
    out.append(r)
    return [x.result for x in out]


def score_modes(segment: Segment) -> list[RuleResult]:
    """Every mode's rule result, best first."""
    return sorted(_rules(segment.values), key=lambda r: -r.score)


def rule_probabilities(results: list[RuleResult]) -> dict[str, float]:
    """Scores normalised to sum to 1 (uniform when no rule holds at all)."""
    total = sum(r.score for r in results)
    if total <= 0:
        return {r.mode: 1.0 / len(results) for r in results}
    return {r.mode: r.score / total for r in results}
