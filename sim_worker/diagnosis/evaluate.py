"""Scoring a diagnoser on a campaign it never saw (docs/diagnosis.md §5).

The paired baseline (same seed, same weather, no fault) is used to *score* only: it decides whether a run
has a signature at all (some observable differs from the baseline beyond that channel's noise:
`SIGNATURE_SIGMAS` noise levels for `SIGNATURE_HOLD_S`, or `SIGNATURE_SPIKE_SIGMAS` for `SIGNATURE_SPIKE_S`),
and the truth it knows (fault id, channels, onset,
where the aircraft came down) grades the judgement, which was made from the run's own observables alone.
Runs without a signature are reported on their own line; they are never dropped silently.
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from sim_worker.diagnosis.judge import diagnose
from sim_worker.diagnosis.model import Diagnoser
from sim_worker.diagnosis.observables import Observables
from sim_worker.diagnosis.rules import component_of
from sim_worker.diagnosis.train import LabelledRun, campaign_runs, load_observables
from sim_worker.engine.parquet import read_run_parquet
from sim_worker.specs.diagnosis import Diagnosis

SIGNATURE_SIGMAS = 3.0
SIGNATURE_HOLD_S = 1.0
SIGNATURE_SPIKE_SIGMAS = 10.0  # ... or by this much for SIGNATURE_SPIKE_S: a spike no noise explains
SIGNATURE_SPIKE_S = 0.1
# One noise level per observable channel (docs/diagnosis.md §5): the sensor's 1-sigma noise, or its
# resolution for codes and counts. SI units as the channel's name says.
NOISE: dict[str, float] = {
    **{f"imu_{a}_rad": math.radians(0.1) for a in ("roll", "pitch")},
    "imu_yaw_rad": math.radians(0.2),
    **{f"imu_{a}_radps": math.radians(0.05) for a in ("p", "q", "r")},
    **{f"imu_a{a}_mps2": 0.03 for a in "xyz"},
    **{f"mag_{a}_gauss": 0.002 for a in "xyz"},
    "gps_lat_deg": 2.25 / 111_195.0,
    "gps_lon_deg": 2.25 / 75_840.0,
    "gps_alt_m": 3.4,
    "gps_vn_mps": 0.1,
    "gps_ve_mps": 0.1,
    "gps_vd_mps": 0.15,
    "gps_satellites": 1.0,
    "gps_fix_type": 0.5,
    "gps_eph_m": 0.5,
    "air_diff_pressure_pa": 1.0,
    "baro_alt_m": 0.17,
    **{
        f"cmd_{s}_rad": math.radians(0.1)
        for s in ("front_left_aileron", "front_right_aileron", "left_ruddervator", "right_ruddervator")
    },
    "cmd_throttle_norm": 0.01,
    **{
        f"pos_{s}_rad": math.radians(0.1)
        for s in ("front_left_aileron", "front_right_aileron", "left_ruddervator", "right_ruddervator")
    },
    "pos_throttle_norm": 0.01,
}


def signature(run: Observables, baseline: Observables, onset_s: float) -> list[str]:
    """Observable channels of the run that differ from its baseline beyond their noise after the onset."""
    n = min(run.n, baseline.n)
    k0 = int(np.searchsorted(run.t_s[:n], onset_s))
    hold = max(1, round(SIGNATURE_HOLD_S / run.dt_s))
    spike = max(1, round(SIGNATURE_SPIKE_S / run.dt_s))
    out: list[str] = []
    for name, sigma in NOISE.items():
        a, b = run.get(name), baseline.get(name)
        if a is None or b is None:
            continue
        d = np.abs(a[k0:n] - b[k0:n])
        if name == "imu_yaw_rad":
            d = np.abs((a[k0:n] - b[k0:n] + np.pi) % (2 * np.pi) - np.pi)
        if _sustained(d > SIGNATURE_SIGMAS * sigma, hold) or _sustained(d > SIGNATURE_SPIKE_SIGMAS * sigma, spike):
            out.append(name)
    if abs(run.n - baseline.n) > hold and not out:
        out.append("t_s")  # the flight ended at another time: that is seen too
    return out


def _sustained(mask: np.ndarray, n: int) -> bool:
    """True when mask holds for n consecutive samples somewhere."""
    m = mask.astype(np.int64)
    return m.size >= n and int(np.convolve(m, np.ones(n, dtype=np.int64), "valid").max()) >= n


def _pct(values: list[float], q: float) -> float | None:
    return float(np.percentile(values, q)) if values else None


def _impact_truth(run: LabelledRun) -> tuple[float, float, float] | None:
    """(north, east, distance flown after the onset) of the run's truth, for scoring the prediction."""
    res = read_run_parquet(run.path)
    c = res.columns
    if res.end_reason != "impact" or run.onset_s is None:
        return None
    k = int(np.searchsorted(c["t_s"], run.onset_s))
    flown = float(np.sum(np.hypot(np.diff(c["north_m"][k:]), np.diff(c["east_m"][k:]))))
    return float(c["north_m"][-1]), float(c["east_m"][-1]), flown


def evaluate(
    directory: str | Path,
    diagnoser: Diagnoser,
    *,
    progress: Callable[[str, float], None] | None = None,
) -> dict[str, Any]:
    """Accuracy, delays, false alarms and the confusion matrix of `diagnoser` on one campaign."""
    runs = campaign_runs(directory)
    by_id = {r.id: r for r in runs}
    baseline_obs: dict[str, Observables] = {}
    rows: list[dict[str, Any]] = []
    false_alarms = 0
    fault_free_s = 0.0
    for i, r in enumerate(runs):
        if progress is not None:
            progress(r.id, (i + 1) / len(runs))
        obs = load_observables(r)
        dx = diagnose(obs, diagnoser)
        if r.fault is None:
            baseline_obs[r.id] = obs
            fault_free_s += float(obs.t_s[-1] - obs.t_s[0])
            if dx.detected:
                false_alarms += 1
            rows.append({"id": r.id, "baseline": True, "diagnosis": dx})
            continue
        rows.append({"id": r.id, "baseline": False, "diagnosis": dx, "obs": obs})
    cases: list[dict[str, Any]] = []
    for row in rows:
        if row["baseline"]:
            continue
        r = by_id[row["id"]]
        assert r.fault is not None
        judged: Diagnosis = row["diagnosis"]
        base = baseline_obs.get(r.baseline_id or "")
        if r.onset_s is None:
            cases.append({"id": r.id, "mode": r.fault["id"], "onset": False})
            continue
        sig = signature(row["obs"], base, r.onset_s) if base is not None else ["unpaired"]
        true_mode = str(r.fault["id"])
        true_channel = ",".join(sorted(str(c) for c in r.fault.get("channels", []) or []))
        judged_channel = ",".join(sorted((judged.channel or "").split(","))) if judged.channel else ""
        early = judged.detected and judged.detection_time_s is not None and judged.detection_time_s < r.onset_s - 1e-6
        case = {
            "id": r.id,
            "mode": true_mode,
            "onset": True,
            "signature": bool(sig),
            "signature_channels": sig,
            "detected": bool(judged.detected and not early),
            "early_alarm": bool(early),
            "delay_s": (judged.detection_time_s - r.onset_s)
            if judged.detected and not early and judged.detection_time_s is not None
            else None,
            "judged_mode": judged.mode,
            "judged_component": judged.component,
            "judged_channel": judged.channel,
            "component_ok": judged.detected and not early and judged.component == component_of(true_mode),
            "mode_ok": judged.detected and not early and judged.mode == true_mode,
            "channel_ok": judged.detected and not early and judged_channel == true_channel,
            "agree": judged.layers.agree,
        }
        if judged.prediction is not None and component_of(true_mode) == "gps":
            truth = _impact_truth(r)
            if truth is not None and truth[2] > 0:
                err = math.hypot(
                    judged.prediction.impact_north_m - truth[0], judged.prediction.impact_east_m - truth[1]
                )
                case["impact_error_m"] = err
                case["impact_error_frac"] = err / truth[2]
        cases.append(case)
    with_sig = [c for c in cases if c.get("onset") and c.get("signature")]
    without = [c for c in cases if c.get("onset") and not c.get("signature")]
    never = [c for c in cases if not c.get("onset")]
    n = len(with_sig)
    delays = [c["delay_s"] for c in with_sig if c["delay_s"] is not None]
    confusion: dict[str, dict[str, int]] = defaultdict(lambda: defaultdict(int))
    for c in with_sig:
        confusion[c["mode"]][c["judged_mode"] or "none"] += 1
    per_mode = {}
    for mode in sorted({c["mode"] for c in with_sig}):
        sel = [c for c in with_sig if c["mode"] == mode]
        per_mode[mode] = {
            "runs": len(sel),
            "recall": sum(c["mode_ok"] for c in sel) / len(sel),
            "channel_accuracy": sum(c["channel_ok"] for c in sel) / len(sel),
            "detected": sum(c["detected"] for c in sel) / len(sel),
        }
    impact = [c["impact_error_frac"] for c in with_sig if "impact_error_frac" in c]
    agree = [c["agree"] for c in with_sig if c["agree"] is not None]
    return {
        "campaign": str(directory),
        "diagnoser": diagnoser.name,
        "runs": len(cases) + sum(1 for r in rows if r["baseline"]),
        "fault_runs": len(cases),
        "with_signature": n,
        "without_signature": len(without),
        "without_signature_runs": [c["id"] for c in without],
        "fault_never_active": len(never),
        "detected": sum(c["detected"] for c in with_sig),
        "component_accuracy": sum(c["component_ok"] for c in with_sig) / n if n else None,
        "mode_accuracy": sum(c["mode_ok"] for c in with_sig) / n if n else None,
        "channel_accuracy": sum(c["channel_ok"] for c in with_sig) / n if n else None,
        "detection_delay_s": {
            "p50": _pct(delays, 50),
            "p90": _pct(delays, 90),
            "mean": float(np.mean(delays)) if delays else None,
        },
        "false_alarms": false_alarms,
        "early_alarms": sum(c.get("early_alarm", False) for c in cases),
        "fault_free_hours": fault_free_s / 3600.0,
        "rules_classifier_agreement": (sum(agree) / len(agree)) if agree else None,
        "impact_error_frac": {"p50": _pct(impact, 50), "p90": _pct(impact, 90), "runs": len(impact)},
        "confusion_mode": {k: dict(v) for k, v in sorted(confusion.items())},
        "per_mode": per_mode,
        "errors": [
            {k: c[k] for k in ("id", "mode", "judged_mode", "judged_channel", "delay_s")}
            for c in with_sig
            if not c["mode_ok"] or not c["channel_ok"]
        ],
    }
