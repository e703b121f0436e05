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


def impact_truth(
    *, t_s: np.ndarray, north_m: np.ndarray, east_m: np.ndarray, onset_s: float | None, impacted: bool
) -> tuple[float, float, float] | None:
    """(north, east, distance flown after the onset) of a run's truth that came down, for scoring the prediction."""
    if not impacted or onset_s is None or t_s.size == 0:
        return None
    k = int(np.searchsorted(t_s, onset_s))
    flown = float(np.sum(np.hypot(np.diff(north_m[k:]), np.diff(east_m[k:]))))
    return float(north_m[-1]), float(east_m[-1]), flown


def _impact_truth(run: LabelledRun) -> tuple[float, float, float] | None:
    res = read_run_parquet(run.path)
    c = res.columns
    return impact_truth(
        t_s=c["t_s"], north_m=c["north_m"], east_m=c["east_m"], onset_s=run.onset_s, impacted=res.end_reason == "impact"
    )


def baseline_case(*, run_id: str, judged: Diagnosis, flight_s: float) -> dict[str, Any]:
    """The scoring case of a fault-free run: any detection is a false alarm."""
    return {"id": run_id, "baseline": True, "false_alarm": bool(judged.detected), "flight_s": float(flight_s)}


def fault_case(
    *,
    run_id: str,
    fault: dict[str, Any],
    onset_s: float | None,
    judged: Diagnosis,
    signature_channels: list[str] | None,
    impact: tuple[float, float, float] | None = None,
) -> dict[str, Any]:
    """The scoring case of a fault run: its judgement graded against the campaign's truth.

    `signature_channels` is `signature()` against the paired baseline (None: no baseline, scored as present);
    `impact` is `impact_truth()` of the run, used for GPS faults whose judgement predicted an impact point."""
    true_mode = str(fault["id"])
    if onset_s is None:
        return {"id": run_id, "baseline": False, "mode": true_mode, "onset": False}
    sig = signature_channels if signature_channels is not None else ["unpaired"]
    true_channel = ",".join(sorted(str(c) for c in fault.get("channels", []) or []))
    judged_channel = ",".join(sorted((judged.channel or "").split(","))) if judged.channel else ""
    early = judged.detected and judged.detection_time_s is not None and judged.detection_time_s < onset_s - 1e-6
    ok = judged.detected and not early
    case: dict[str, Any] = {
        "id": run_id,
        "baseline": False,
        "mode": true_mode,
        "onset": True,
        "signature": bool(sig),
        "signature_channels": sig,
        "detected": bool(ok),
        "early_alarm": bool(early),
        "delay_s": (judged.detection_time_s - onset_s) if ok and judged.detection_time_s is not None else None,
        "judged_mode": judged.mode,
        "judged_component": judged.component,
        "judged_channel": judged.channel,
        "component": component_of(true_mode),
        "component_ok": ok and judged.component == component_of(true_mode),
        "mode_ok": ok and judged.mode == true_mode,
        "channel_ok": ok and judged_channel == true_channel,
        "agree": judged.layers.agree,
    }
    if judged.prediction is not None and component_of(true_mode) == "gps" and impact is not None and impact[2] > 0:
        err = math.hypot(judged.prediction.impact_north_m - impact[0], judged.prediction.impact_east_m - impact[1])
        case["impact_error_m"] = err
        case["impact_error_frac"] = err / impact[2]
    return case


def aggregate(cases: list[dict[str, Any]], *, campaign: str, diagnoser: str) -> dict[str, Any]:
    """A campaign's scores from its runs' cases (`baseline_case`, `fault_case`), as docs/diagnosis.md §5 says."""
    baselines = [c for c in cases if c["baseline"]]
    faults = [c for c in cases if not c["baseline"]]
    with_sig = [c for c in faults if c.get("onset") and c.get("signature")]
    without = [c for c in faults if c.get("onset") and not c.get("signature")]
    never = [c for c in faults if not c.get("onset")]
    n = len(with_sig)
    delays = [c["delay_s"] for c in with_sig if c["delay_s"] is not None]
    confusion: dict[str, dict[str, int]] = defaultdict(lambda: defaultdict(int))
    confusion_component: dict[str, dict[str, int]] = defaultdict(lambda: defaultdict(int))
    for c in with_sig:
        confusion[c["mode"]][c["judged_mode"] or "none"] += 1
        # as the mode matrix: what was judged, an early alarm's judgement included (it is not `detected`)
        confusion_component[c["component"]][c["judged_component"] or "none"] += 1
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
        "campaign": campaign,
        "diagnoser": diagnoser,
        "runs": len(cases),
        "fault_runs": len(faults),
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
        "false_alarms": sum(c["false_alarm"] for c in baselines),
        "early_alarms": sum(c.get("early_alarm", False) for c in faults),
        "fault_free_hours": sum(c["flight_s"] for c in baselines) / 3600.0,
        "rules_classifier_agreement": (sum(agree) / len(agree)) if agree else None,
        "impact_error_frac": {"p50": _pct(impact, 50), "p90": _pct(impact, 90), "runs": len(impact)},
        "confusion_mode": {k: dict(v) for k, v in sorted(confusion.items())},
        "confusion_component": {k: dict(v) for k, v in sorted(confusion_component.items())},
        "per_mode": per_mode,
        "errors": [
            {k: c[k] for k in ("id", "mode", "judged_mode", "judged_channel", "delay_s")}
            for c in with_sig
            if not c["mode_ok"] or not c["channel_ok"]
        ],
    }


def evaluate(
    directory: str | Path,
    diagnoser: Diagnoser,
    *,
    progress: Callable[[str, float], None] | None = None,
) -> dict[str, Any]:
    """Accuracy, delays, false alarms and the confusion matrix of `diagnoser` on one campaign."""
    runs = campaign_runs(directory)
    baseline_obs: dict[str, Observables] = {}
    judged: list[tuple[LabelledRun, Diagnosis, Observables]] = []
    cases: list[dict[str, Any]] = []
    for i, r in enumerate(runs):
        if progress is not None:
            progress(r.id, (i + 1) / len(runs))
        obs = load_observables(r)
        dx = diagnose(obs, diagnoser)
        if r.fault is None:
            baseline_obs[r.id] = obs
            cases.append(baseline_case(run_id=r.id, judged=dx, flight_s=float(obs.t_s[-1] - obs.t_s[0])))
        else:
            judged.append((r, dx, obs))
    for r, dx, obs in judged:
        assert r.fault is not None
        base = baseline_obs.get(r.baseline_id or "")
        sig = signature(obs, base, r.onset_s) if base is not None and r.onset_s is not None else None
        impact = (
            _impact_truth(r)
            if r.onset_s is not None and dx.prediction is not None and component_of(str(r.fault["id"])) == "gps"
            else None
        )
        cases.append(
            fault_case(run_id=r.id, fault=r.fault, onset_s=r.onset_s, judged=dx, signature_channels=sig, impact=impact)
        )
    return aggregate(cases, campaign=str(directory), diagnoser=diagnoser.name)
