"""Detection: the first moment a residual statistic leaves its fault-free range (docs/diagnosis.md §3.1).

The score of a statistic is its value over its calibrated threshold at the reported phase; a log is judged
faulty at the first sample where any score exceeds 1. The statistics that exceed at that moment (and over the
next `TRIGGER_WINDOW_S`) are the triggers: the first evidence of where the fault is.

`Detector` runs the same computation chunk by chunk (the worker's online detector): its detection is the one
the offline analysis finds, emitted as soon as the chunk holding it arrives.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from sim_worker.diagnosis.calibration import (
    AIR_SENSITIVE,
    EVIDENCE_ONLY,
    Calibration,
    activity_factor,
    phase_index,
    stat_family,
)
from sim_worker.diagnosis.observables import Observables, Site
from sim_worker.diagnosis.signals import ActuatorModel, SignalStream

TRIGGER_WINDOW_S = 0.5


@dataclass
class Analysed:
    """A whole log through the signal stream: residuals, statistics and scores, aligned with `t_s`."""

    t_s: np.ndarray
    phase: np.ndarray
    residuals: dict[str, np.ndarray]
    stats: dict[str, np.ndarray]
    scores: dict[str, np.ndarray]
    detection_index: int | None
    triggers: dict[str, float] = field(default_factory=dict)  # statistic -> peak score in the trigger window
    actuators: dict[str, ActuatorModel] = field(default_factory=dict)

    def truncated(self, stop: int) -> Analysed:
        """The analysis of the first `stop` samples: every value is causal, so this is a slice."""
        sl = slice(0, stop)
        idx = self.detection_index if self.detection_index is not None and self.detection_index < stop else None
        scores = {k: v[sl] for k, v in self.scores.items()}
        return Analysed(
            t_s=self.t_s[sl],
            phase=self.phase[sl],
            residuals={k: v[sl] for k, v in self.residuals.items()},
            stats={k: v[sl] for k, v in self.stats.items()},
            scores=scores,
            detection_index=idx,
            triggers=triggers_at(scores, self.t_s[sl], idx) if idx is not None else {},
            actuators=self.actuators,
        )

    @property
    def detection_time_s(self) -> float | None:
        """Time of the detection, if any."""
        return None if self.detection_index is None else float(self.t_s[self.detection_index])


def scores_of(
    stats: Mapping[str, np.ndarray], phase: np.ndarray, calibration: Calibration, activity: np.ndarray
) -> dict[str, np.ndarray]:
    """statistic / threshold, per sample (the air-disturbed checks' thresholds grown with rough air)."""
    idx = phase_index(phase)
    rough = activity_factor(activity, calibration.activity_ref)
    out: dict[str, np.ndarray] = {}
    for name, v in stats.items():
        thr = calibration.table(name)[idx]
        out[name] = v / (thr * rough) if stat_family(name) in AIR_SENSITIVE else v / thr
    return out


def first_detection(scores: Mapping[str, np.ndarray]) -> int | None:
    """Index of the first sample where any detecting score exceeds 1."""
    best: int | None = None
    for name, s in scores.items():
        if stat_family(name) in EVIDENCE_ONLY:
            continue
        idx = np.flatnonzero(s > 1.0)
        if idx.size and (best is None or idx[0] < best):
            best = int(idx[0])
    return best


def triggers_at(scores: Mapping[str, np.ndarray], t_s: np.ndarray, index: int) -> dict[str, float]:
    """Peak score of each statistic that exceeds 1 within TRIGGER_WINDOW_S of the detection."""
    stop = int(np.searchsorted(t_s, t_s[index] + TRIGGER_WINDOW_S, side="right"))
    out: dict[str, float] = {}
    for name, s in scores.items():
        peak = float(np.max(s[index:stop])) if stop > index else 0.0
        if peak > 1.0:
            out[name] = peak
    return dict(sorted(out.items(), key=lambda kv: -kv[1]))


def analyse(obs: Observables, calibration: Calibration) -> Analysed:
    """Residuals, statistics, scores and the detection of a whole log."""
    stream = calibration.stream(obs)
    residuals, stats = stream.push(obs.columns)
    phase = obs["phase"]
    scores = scores_of(stats, phase, calibration, residuals["air_activity"])
    idx = first_detection(scores)
    trig = triggers_at(scores, obs.t_s, idx) if idx is not None else {}
    return Analysed(
        t_s=obs.t_s,
        phase=phase,
        residuals=residuals,
        stats=stats,
        scores=scores,
        detection_index=idx,
        triggers=trig,
        actuators=stream.actuators,
    )


@dataclass(frozen=True, slots=True)
class OnlineDetection:
    """What the online detector reports the moment it detects."""

    t_s: float
    triggers: dict[str, float]


class Detector:
    """The online detector: feed consecutive chunks of observables; it reports the first detection once."""

    def __init__(
        self,
        *,
        site: Site,
        dt_s: float,
        calibration: Calibration,
        positions_measured: bool,
        fdm_rate_hz: float | None = None,
    ) -> None:
        self.calibration = calibration
        actuators = calibration.actuators(record_rate_hz=1.0 / dt_s, fdm_rate_hz=fdm_rate_hz)
        self._stream = SignalStream(site=site, dt_s=dt_s, actuators=actuators, positions_measured=positions_measured)
        self.detection: OnlineDetection | None = None
        self._pending: tuple[float, dict[str, np.ndarray], np.ndarray] | None = None

    def push(self, chunk: Mapping[str, np.ndarray]) -> OnlineDetection | None:
        """Process a chunk; returns the detection when it is found (once), else None."""
        if self.detection is not None:
            return None
        res, stats = self._stream.push(chunk)
        t = np.asarray(chunk["t_s"], dtype=np.float64)
        scores = scores_of(stats, chunk["phase"], self.calibration, res["air_activity"])
        if self._pending is not None:
            # the trigger window of a detection found at the end of the previous chunk
            t_det, prev_scores, _ = self._pending
            merged = {k: np.concatenate((prev_scores[k], scores[k])) for k in scores}
            tt = np.concatenate((self._pending[2], t))
            self._pending = None
            self.detection = OnlineDetection(t_s=t_det, triggers=triggers_at(merged, tt, 0))
            return self.detection
        idx = first_detection(scores)
        if idx is None:
            return None
        if t[-1] < t[idx] + TRIGGER_WINDOW_S:
            self._pending = (float(t[idx]), {k: v[idx:] for k, v in scores.items()}, t[idx:])
            return None
        self.detection = OnlineDetection(t_s=float(t[idx]), triggers=triggers_at(scores, t, idx))
        return self.detection
