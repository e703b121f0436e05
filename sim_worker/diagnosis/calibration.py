"""Fault-free calibration: the detection thresholds and the healthy actuator models (docs/diagnosis.md §3.1).

A threshold is `margin` times the largest value the statistic took in fault-free flight, per mission phase as
the flight computer reports it (a climb is livelier than a cruise), never below the statistic's floor. The
actuator models are identified from the same flights by least squares. Everything here is learnt from
baselines only: no fault run takes part.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from sim_worker.diagnosis import fits
from sim_worker.diagnosis.observables import POSITION_RESOLUTION_RAD, THROTTLE_RESOLUTION, Observables
from sim_worker.diagnosis.signals import (
    ACTUATOR_LAGS_S,
    DEFAULT_FDM_RATE_HZ,
    SERVO_CHANNELS,
    ActuatorModel,
    SignalStream,
    default_actuators,
    servo_columns,
)

PHASES = (1, 2, 3, 4)  # climb, level, glide, terminal (launch is never evidence: see signals.SETTLE_S)
DEFAULT_MARGIN = 1.5
# Lowest thresholds, for statistics that are exactly 0 in healthy flight (codes, counts, dead outputs).
FLOORS: dict[str, float] = {
    "gps_fix_loss": 0.5,  # any loss of the 3D fix
    "gps_sats_drop": 1.5,  # two satellites below the usual count (one is ordinary wander)
    "gps_sats_deficit": 1.0,  # one satellite below the usual count on average over 20 s
    "gps_eph_rise": 0.5,  # accuracy 1.5x worse than usual
    "imu_dead": 2.5,  # three consecutive exact zeros
}
FLOOR_DEFAULT = 1e-6
UNKNOWN_AIR_FACTOR = 2.0  # moderate turbulence is about twice the calibration's light air
ACTIVITY_PERCENTILE = 75.0  # the roughness of a typical calibration flight in its roughest (light) air
# Checks the air itself disturbs (gusts move the airspeed, the gravity reference and the GPS-air comparison):
# their thresholds scale with the air activity above the calibration's.
AIR_SENSITIVE: frozenset[str] = frozenset({"grav", "gps_air", "air_step", "ahrs_rate"})
# Checks that describe a fault once it is seen but do not raise the alarm: the gravity reference and the
# GPS-against-air-data comparison move with the wind and the air's roughness far more than the catalog's
# faults move them, and every fault they would see another check sees first (docs/diagnosis.md §3.1).
EVIDENCE_ONLY: frozenset[str] = frozenset({"grav", "gps_air"})


def stat_family(name: str) -> str:
    """`ahrs_jump_x` -> `ahrs_jump`, `servo_rms_throttle` -> `servo_rms`, `gps_air_n` -> `gps_air`."""
    for prefix in ("servo_rms_", "servo_mean_"):
        if name.startswith(prefix):
            return prefix[:-1]
    if name.startswith("servo_"):
        return "servo"
    head, _, tail = name.rpartition("_")
    if tail in ("x", "y", "z", "n", "e", "norm", "along", "cross", "roll", "pitch"):
        return head
    return name


def stat_channel(name: str) -> str:
    """The channel a statistic belongs to: an axis, a servo, a GPS component, or '' for a single one."""
    fam = stat_family(name)
    return name[len(fam) + 1 :] if len(name) > len(fam) else ""


# Servo statistics cannot be trusted below the position feedback's resolution: a throttle pinned at full power
# in the climb gives a calibration peak of exactly 0, and the first quantisation step would look like a fault.
_SERVO_FLOOR_STEPS = {"servo": 2.0, "servo_rms": 1.0, "servo_mean": 6.0}


# Limit checks: a count whose healthy range the calibration saw exactly (no margin but half a count).
LIMIT_CHECKS: frozenset[str] = frozenset({"gps_sats_short"})


def _threshold(name: str, peak: float, margin: float) -> float:
    if stat_family(name) in LIMIT_CHECKS:
        return peak + 0.5
    return max(margin * peak, floor_of(name))


def floor_of(name: str) -> float:
    """The floor of a statistic's threshold."""
    fam = stat_family(name)
    if fam in _SERVO_FLOOR_STEPS:
        step = THROTTLE_RESOLUTION if stat_channel(name) == "throttle" else POSITION_RESOLUTION_RAD
        return _SERVO_FLOOR_STEPS[fam] * step
    return FLOORS.get(fam, FLOOR_DEFAULT)


@dataclass
class Calibration:
    """Thresholds per statistic and phase, the actuator lags, and what they were learnt from."""

    thresholds: dict[str, dict[int, float]]
    actuator_lags_s: dict[str, float]
    margin: float = DEFAULT_MARGIN
    # the air activity (signals: spread of the airspeed's change) the calibration flights stayed under; in
    # rougher air the thresholds of the air-disturbed checks grow in proportion
    activity_ref: float = 0.0
    runs: int = 0
    flight_hours: float = 0.0
    sources: list[str] = field(default_factory=list)

    def actuators(self, *, record_rate_hz: float, fdm_rate_hz: float | None) -> dict[str, ActuatorModel]:
        """The actuator models for a log's rates."""
        return default_actuators(
            record_rate_hz=record_rate_hz, fdm_rate_hz=fdm_rate_hz or DEFAULT_FDM_RATE_HZ, lags_s=self.actuator_lags_s
        )

    def stream(self, obs: Observables) -> SignalStream:
        """A signal stream for this log."""
        return SignalStream(
            site=obs.site,
            dt_s=obs.dt_s,
            actuators=self.actuators(record_rate_hz=1.0 / obs.dt_s, fdm_rate_hz=obs.fdm_rate_hz),
            positions_measured=obs.servo_positions_measured,
        )

    def table(self, name: str) -> np.ndarray:
        """Thresholds of statistic `name` indexed by phase code 0..7 (inf for an unknown statistic)."""
        per = self.thresholds.get(name)
        out = np.full(8, max(per.values()) if per else np.inf)
        for code, value in (per or {}).items():
            out[code] = value
        return out

    def threshold_array(self, name: str, phase: np.ndarray) -> np.ndarray:
        """The threshold of statistic `name` at each sample (by the reported phase)."""
        return self.table(name)[phase_index(phase)]

    def as_json(self) -> dict[str, Any]:
        """For the model file."""
        return {
            "thresholds": {k: {str(p): v for p, v in per.items()} for k, per in self.thresholds.items()},
            "actuator_lags_s": dict(self.actuator_lags_s),
            "margin": self.margin,
            "activity_ref": self.activity_ref,
            "runs": self.runs,
            "flight_hours": self.flight_hours,
            "sources": self.sources,
        }

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> Calibration:
        """Inverse of `as_json`."""
        return cls(
            thresholds={k: {int(p): float(v) for p, v in per.items()} for k, per in d["thresholds"].items()},
            actuator_lags_s={k: float(v) for k, v in d["actuator_lags_s"].items()},
            margin=float(d.get("margin", DEFAULT_MARGIN)),
            activity_ref=float(d.get("activity_ref", 0.0)),
            runs=int(d.get("runs", 0)),
            flight_hours=float(d.get("flight_hours", 0.0)),
            sources=list(d.get("sources", [])),
        )


def activity_factor(activity: np.ndarray, ref: float) -> np.ndarray:
    """How much rougher than the calibration's the air is (1 at or below it; UNKNOWN_AIR_FACTOR while it is not
    known yet: the first seconds of a flight in rough air must not read as a fault)."""
    if ref <= 0:
        return np.ones_like(activity)
    return np.where(np.isnan(activity), UNKNOWN_AIR_FACTOR, np.maximum(1.0, activity / ref))


def phase_index(phase: np.ndarray) -> np.ndarray:
    """Phase codes as table indices (an unknown phase counts as level flight)."""
    return np.clip(np.nan_to_num(phase, nan=2.0), 0, 7).astype(np.int64)


def fit_actuators(flights: Iterable[Observables]) -> dict[str, ActuatorModel]:
    """Healthy actuator models identified from fault-free flights by least squares (a check of the documented
    lags: a throttle that sits at full power in the climb does not excite the fit well enough to replace them)."""
    pos: dict[str, list[np.ndarray]] = {ch: [] for ch in SERVO_CHANNELS}
    cmd: dict[str, list[np.ndarray]] = {ch: [] for ch in SERVO_CHANNELS}
    for obs in flights:
        if not obs.servo_positions_measured:
            continue
        # the linear model holds away from the travel limits and the launch
        for ch in SERVO_CHANNELS:
            cname, pname = servo_columns(ch)
            if pname in obs:
                pos[ch].append(obs[pname])
                cmd[ch].append(obs[cname])
    out = default_actuators()
    for ch in SERVO_CHANNELS:
        rows_p, rows_c = [], []
        for p, c in zip(pos[ch], cmd[ch], strict=True):
            keep = np.abs(c - p) < 0.1
            keep[:50] = False
            idx = np.flatnonzero(keep[2:] & keep[1:-1] & keep[:-2])
            if idx.size > 100:
                rows_p.append(np.stack((p[idx], p[idx + 1], p[idx + 2])))
                rows_c.append(np.stack((c[idx], c[idx + 1], c[idx + 2])))
        if not rows_p:
            continue
        pp = np.concatenate(rows_p, axis=1)
        cc = np.concatenate(rows_c, axis=1)
        a = np.column_stack((pp[1], cc[0], cc[1]))
        coef = fits.least_squares(a, pp[2])
        out[ch] = ActuatorModel(a=float(coef[0]), b1=float(coef[1]), b0=float(coef[2]))
    return out


def calibrate(flights: list[Observables], *, margin: float = DEFAULT_MARGIN) -> Calibration:
    """Thresholds and actuator models from fault-free flights."""
    if not flights:
        raise ValueError("calibration needs at least one fault-free flight")
    cal = Calibration(thresholds={}, actuator_lags_s=dict(ACTUATOR_LAGS_S), margin=margin)
    peaks: dict[str, dict[int, float]] = {}
    seconds = 0.0
    activity: list[np.ndarray] = []
    for obs in flights:
        res, stats = cal.stream(obs).push(obs.columns)
        act = res["air_activity"][res["valid"] > 0]
        activity.append(act[~np.isnan(act)])
        phase = np.nan_to_num(obs["phase"], nan=2.0).astype(np.int64)
        seconds += float(obs.t_s[-1] - obs.t_s[0]) if obs.n > 1 else 0.0
        for name, values in stats.items():
            per = peaks.setdefault(name, {})
            for code in PHASES:
                sel = values[phase == code]
                if sel.size:
                    per[code] = max(per.get(code, 0.0), float(np.max(sel)))
    thresholds = {
        name: {code: _threshold(name, peak, margin) for code, peak in per.items()} for name, per in peaks.items()
    }
    # a phase no calibration flight reached takes the strictest known threshold's neighbour: the largest
    for per in thresholds.values():
        top = max(per.values()) if per else 0.0
        for code in PHASES:
            per.setdefault(code, top)
    cal.thresholds = thresholds
    acts = np.concatenate(activity) if activity else np.zeros(0)
    cal.activity_ref = float(np.percentile(acts, ACTIVITY_PERCENTILE)) if acts.size else 0.0
    cal.runs = len(flights)
    cal.flight_hours = seconds / 3600.0
    cal.sources = [o.source for o in flights]
    return cal
