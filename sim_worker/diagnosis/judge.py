"""The judgement of one log: detection, component, mode, channel, evidence, causes (docs/diagnosis.md §4).

Both layers answer in the same `Diagnosis`: the residual rules always, the classifier when the diagnoser has
one. The mode is the classifier's when it has one, else the rules'; the channel is always located by the
residuals (a classifier trained on some channels cannot name others); the evidence is the statistics that
decided, against their fault-free thresholds.
"""

from __future__ import annotations

import math

import numpy as np

from sim_worker.diagnosis.calibration import stat_channel, stat_family
from sim_worker.diagnosis.detect import Analysed, analyse
from sim_worker.diagnosis.features import Segment, segment_features
from sim_worker.diagnosis.model import Diagnoser
from sim_worker.diagnosis.observables import Observables
from sim_worker.diagnosis.predict import PREDICT_AFTER_S, predict_impact, trend_of
from sim_worker.diagnosis.rules import MODES, RuleResult, component_of, rule_probabilities, score_modes
from sim_worker.specs.diagnosis import Candidate, Diagnosis, EvidenceItem, Layers

# How each statistic reads in a sentence, and its unit.
_STAT_TEXT: dict[str, tuple[str, str]] = {
    "ahrs_jump": ("AHRS attitude step the gyros do not explain", "rad"),
    "ahrs_rate": ("AHRS-gyro disagreement rate", "rad/s"),
    "ahrs_drift": ("AHRS-gyro disagreement over 8 s", "rad"),
    "grav": ("AHRS attitude against the accelerometers' gravity", "rad"),
    "mag": ("magnetometer against the site field", "gauss"),
    "gps_jump": ("GPS position jump its velocity does not explain", "m"),
    "gps_drift": ("GPS position drift against its velocity over 5 s", "m"),
    "gps_air": ("GPS velocity against air-data dead reckoning", "m/s"),
    "baro_gps": ("baro altitude against GPS altitude", "m"),
    "baro_step": ("baro step against the GPS vertical speed", "m"),
    "air_step": ("airspeed step the accelerometers do not explain", "m/s"),
    "gps_sats_drop": ("satellites below the usual count", "count"),
    "gps_fix_loss": ("loss of the 3D fix", "fix types"),
    "gps_eph_rise": ("reported accuracy worse than usual", "x usual - 1"),
    "servo": ("servo position against its command", "rad"),
    "servo_rms": ("servo position error, 0.5 s RMS", "rad"),
    "servo_mean": ("servo position error summed over 0.5 s", "rad"),
    "imu_dead": ("IMU outputs reading exact zeros", "samples"),
}
_GPS_CHANNEL = {"n": "lat", "e": "lon"}
MAX_EVIDENCE = 6
RULE_VETO = 0.05  # the rules refute a mode whose score is below this share of the best rule's ...
DEFINITIONAL = frozenset({"gps"})  # ... among the modes of a component told apart by stated facts


def diagnose(obs: Observables, diagnoser: Diagnoser) -> Diagnosis:
    """Judge a log."""
    an = analyse(obs, diagnoser.calibration)
    if an.detection_index is None:
        return Diagnosis(
            detected=False,
            summary="No fault seen: every residual stayed inside its fault-free range.",
            diagnoser=diagnoser.name,
        )
    seg = segment_features(obs, an)
    assert seg is not None
    rules = score_modes(seg)
    p_rules = rule_probabilities(rules)
    p_model = diagnoser.predict_proba(seg.vector())
    rules_mode = rules[0].mode
    model_mode = max(p_model, key=lambda m: p_model[m]) if p_model else None
    probabilities = p_model or p_rules
    mode = model_mode or rules_mode
    by_score = {r.mode: r.score for r in rules}
    if (
        model_mode is not None
        and component_of(model_mode) == component_of(rules_mode) in DEFINITIONAL
        and by_score[model_mode] < RULE_VETO * by_score[rules_mode]
    ):
        # where the modes are defined by facts the log states (satellites tracked, a fix or none), a broken
        # necessary condition refutes the classifier's choice: it may not have seen such a case in training
        mode = rules_mode
    channel, signal = locate(mode, seg, an)
    detection_t = an.detection_time_s
    assert detection_t is not None
    evidence = _evidence(an, diagnoser)
    candidates = _candidates(probabilities, rules, seg, an)
    trend = trend_of(mode=mode, channel=channel, an=an, seg=seg)
    # the prediction sees the log up to its own time only: the flight computer's reaction has begun, the
    # trend of a growing fault is measurable
    made_at = min(detection_t + PREDICT_AFTER_S, float(an.t_s[-1]))
    early_trend = trend_of(mode=mode, channel=channel, an=an, seg=seg, until_s=made_at)
    prediction = predict_impact(obs, an, made_at_s=made_at, detected_s=detection_t, mode=mode, trend=early_trend)
    by_mode = {r.mode: r for r in rules}
    return Diagnosis(
        detected=True,
        detection_time_s=round(detection_t, 6),
        component=component_of(mode),  # type: ignore[arg-type]
        mode=mode,
        channel=channel,
        signal=signal,
        probabilities={m: round(probabilities.get(m, 0.0), 6) for m in MODES},
        evidence=evidence,
        summary=_sentence(mode, channel, evidence, by_mode.get(mode), candidates),
        candidates=candidates,
        trend=trend,
        prediction=prediction,
        layers=Layers(
            rules=rules_mode, classifier=model_mode, agree=None if model_mode is None else model_mode == rules_mode
        ),
        diagnoser=diagnoser.name,
    )


def locate(mode: str, seg: Segment, an: Analysed) -> tuple[str | None, str | None]:
    """The channel(s) a mode is on, from the residuals; and for IMU faults the signal hit."""
    loc = seg.localisation
    comp = component_of(mode)
    if comp == "gps":
        if mode != "gps.spoofing":
            return ("all" if mode == "gps.interruption" else "satellites"), None
        chans: set[str] = set()
        for fam in ("gps_jump", "gps_drift"):
            chans.update(_GPS_CHANNEL[c] for c in loc.channels(fam, rel=0.1) if c in _GPS_CHANNEL)
        return ",".join(c for c in ("lat", "lon") if c in chans) or "lat,lon", None
    if comp == "imu":
        axes: set[str] = set()
        # a dead axis names itself; the others' consistency checks lean on it through the kinematics
        families = ("imu_dead",) if mode == "imu.disconnection" else ("ahrs_jump", "ahrs_rate", "ahrs_drift")
        for fam in families:
            axes.update(c for c in loc.channels(fam, rel=0.1) if c in ("x", "y", "z"))
        if mode == "imu.drift":  # a slow axis crosses its threshold later: look over the whole segment (a
            # strong drift leaks into the other axes' kinematics later on, far below its own size)
            for fam in families:
                axes.update(c for c in seg.late_localisation.channels(fam, rel=0.3) if c in ("x", "y", "z"))
        signal = _imu_signal(mode, seg)
        return ",".join(a for a in ("x", "y", "z") if a in axes) or seg.imu_axis, signal
    if comp == "mag":
        axes = {c for c in loc.channels("mag", rel=0.15) if c in ("x", "y", "z")}
        return ",".join(a for a in ("x", "y", "z") if a in axes) or None, None
    if comp == "airspeed":
        return "airspeed", None
    if comp == "baro":
        return "altitude", None
    if comp == "servo":
        order = ("front_left_aileron", "front_right_aileron", "left_ruddervator", "right_ruddervator", "throttle")
        chans = set()
        for fam in ("servo", "servo_rms", "servo_mean"):
            chans.update(loc.channels(fam, rel=0.1))
        return ",".join(c for c in order if c in chans) or seg.servo_channel, None
    return None, None


def _imu_signal(mode: str, seg: Segment) -> str:
    v = seg.values
    if mode == "imu.disconnection":
        return "all" if v["imu_dead_signals"] >= 3 else "attitude"
    # an attitude fault makes the AHRS disagree with gravity or the magnetometer too; a gyro fault does not
    return "attitude" if v["imu_grav_ratio"] > 0.35 else "rate"


def _evidence(an: Analysed, diagnoser: Diagnoser) -> list[EvidenceItem]:
    out: list[EvidenceItem] = []
    k = an.detection_index
    assert k is not None
    phase = an.phase[k : k + 1]
    for name, score in list(an.triggers.items())[:MAX_EVIDENCE]:
        fam = stat_family(name)
        text, unit = _STAT_TEXT.get(fam, (name, ""))
        thr = float(diagnoser.calibration.threshold_array(name, phase)[0])
        value = score * thr
        ch = stat_channel(name)
        where = f" ({ch.replace('_', ' ')})" if ch else ""
        out.append(
            EvidenceItem(
                feature=name,
                value=round(value, 9),
                unit=unit,
                reference=round(thr, 9),
                ratio=round(score, 3),
                text=f"{text}{where}: {_fmt(value, unit)}, {score:.1f}x its fault-free level",
            )
        )
    return out


def _fmt(value: float, unit: str) -> str:
    if unit == "rad":
        return f"{math.degrees(value):.2f} deg"
    if unit == "rad/s":
        return f"{math.degrees(value):.2f} deg/s"
    return f"{value:.3g} {unit}".strip()


def _candidates(
    probabilities: dict[str, float], rules: list[RuleResult], seg: Segment, an: Analysed
) -> list[Candidate]:
    by_mode = {r.mode: r for r in rules}
    ranked = sorted(probabilities.items(), key=lambda kv: -kv[1])[:3]
    out: list[Candidate] = []
    for mode, p in ranked:
        r = by_mode[mode]
        channel, _ = locate(mode, seg, an)
        out.append(
            Candidate(
                component=component_of(mode),  # type: ignore[arg-type]
                mode=mode,
                channel=channel or "",
                score=round(float(np.clip(p, 0.0, 1.0)), 6),
                evidence_for=r.evidence_for,
                evidence_against=r.evidence_against,
            )
        )
    return out


def _sentence(
    mode: str, channel: str | None, evidence: list[EvidenceItem], rule: RuleResult | None, cands: list[Candidate]
) -> str:
    what = f"{mode}" + (f" on {channel.replace('_', ' ')}" if channel else "")
    seen = "; ".join(e.text for e in evidence[:2])
    why = "; ".join(rule.evidence_for[:2]) if rule is not None and rule.evidence_for else ""
    tie = ""
    if len(cands) > 1 and cands[0].score - cands[1].score < 0.1:
        tie = f" A close second is {cands[1].mode} ({cands[1].score:.0%} vs {cands[0].score:.0%})."
    return f"{seen}{'; ' + why if why else ''}: {what}.{tie}"
