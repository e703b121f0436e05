"""Training a diagnoser from campaign outputs (docs/diagnosis.md §3.3).

Baselines calibrate the thresholds; the fault runs the analysis detects become the classifier's examples:
their segment features (on the whole segment and cut short at `HORIZONS_S`, so the online judgement has seen
short segments too) labelled with the catalog id of the fault flown. Only observables enter the features;
the label is the campaign's own record of what it injected.
"""

from __future__ import annotations

import json
from collections import Counter
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sim_worker.diagnosis.calibration import calibrate
from sim_worker.diagnosis.detect import analyse
from sim_worker.diagnosis.features import FEATURE_NAMES, segment_features
from sim_worker.diagnosis.model import Diagnoser
from sim_worker.diagnosis.observables import Observables, from_run
from sim_worker.engine.parquet import read_run_parquet

HORIZONS_S = (3.0, 8.0)  # truncated copies of each training segment (plus the whole log)
N_TREES = 300
MAX_FEATURES = 0.3  # a share of the features per split: trees that look past the few loudest residuals
RANDOM_STATE = 20261216


@dataclass(frozen=True)
class LabelledRun:
    """A campaign run as the analysis and its scoring see it."""

    id: str
    campaign: str
    fault: dict[str, Any] | None  # the campaign's record of the injected fault (None: a baseline)
    onset_s: float | None
    baseline_id: str | None
    path: Path
    summary: dict[str, Any]


def campaign_runs(directory: str | Path) -> list[LabelledRun]:
    """The runs of a campaign output folder (summary.json + runs/*.parquet), in plan order."""
    d = Path(directory)
    summary_path = d / "summary.json"
    if not summary_path.is_file():
        raise FileNotFoundError(f"{d}: no summary.json (not a campaign output folder)")
    summary = json.loads(summary_path.read_text())
    name = str(summary.get("campaign", {}).get("name", d.name))
    out: list[LabelledRun] = []
    for r in summary.get("runs", []):
        if not r.get("timeseries"):
            continue  # a run that errored has no series
        onset = next((e["t_s"] for e in r.get("events", []) if e.get("kind") == "fault_onset"), None)
        out.append(
            LabelledRun(
                id=str(r["id"]),
                campaign=name,
                fault=r.get("fault"),
                onset_s=float(onset) if onset is not None else None,
                baseline_id=r.get("baseline_id"),
                path=d / str(r["timeseries"]),
                summary=r,
            )
        )
    return out


def load_observables(run: LabelledRun) -> Observables:
    """The run's observables (never its truth)."""
    return from_run(read_run_parquet(run.path))


def train(
    directories: Iterable[str | Path],
    *,
    name: str = "uavsim-default",
    progress: Callable[[str, float], None] | None = None,
) -> Diagnoser:
    """Calibrate on the campaigns' baselines and train the classifier on their detected fault runs."""
    from sklearn.ensemble import RandomForestClassifier

    dirs = [Path(d) for d in directories]
    runs = [r for d in dirs for r in campaign_runs(d)]
    baselines = [r for r in runs if r.fault is None]
    faults = [r for r in runs if r.fault is not None and r.onset_s is not None]
    if not baselines:
        raise ValueError("training needs fault-free baselines to calibrate on")
    if not faults:
        raise ValueError("training needs fault runs whose fault became active")
    total = len(baselines) + len(faults)
    done = 0

    def step(what: str) -> None:
        nonlocal done
        done += 1
        if progress is not None:
            progress(what, done / total)

    flights = []
    for r in baselines:
        flights.append(load_observables(r))
        step(f"calibrating on {r.id}")
    calibration = calibrate(flights)
    rows: list[np.ndarray] = []
    labels: list[str] = []
    detected = Counter[str]()
    seen = Counter[str]()
    for r in faults:
        assert r.fault is not None
        label = str(r.fault["id"])
        seen[label] += 1
        obs = load_observables(r)
        an = analyse(obs, calibration)
        step(f"features of {r.id}")
        if an.detection_index is None or an.detection_time_s is None or r.onset_s is None:
            continue
        if an.detection_time_s < r.onset_s - 1e-6:
            continue  # a false alarm before the fault: not an example of the fault
        detected[label] += 1
        for stop_s in (*[an.detection_time_s + h for h in HORIZONS_S], None):
            stop = obs.n if stop_s is None else int(np.searchsorted(obs.t_s, stop_s, side="right"))
            seg = segment_features(obs.window(0, stop), an.truncated(stop))
            if seg is None:
                continue
            rows.append(seg.vector())
            labels.append(label)
    if not rows:
        raise ValueError("no fault run was detected: nothing to train the classifier on")
    x = np.vstack(rows)
    y = np.array(labels)
    clf = RandomForestClassifier(
        n_estimators=N_TREES,
        max_features=MAX_FEATURES,
        min_samples_leaf=2,
        class_weight="balanced_subsample",
        random_state=RANDOM_STATE,
        n_jobs=1,
    )
    clf.fit(x, y)
    meta = {
        # the campaigns by name, never by folder: the file must not depend on where its runs were written
        "campaign_names": sorted({r.campaign for r in runs}),
        "baselines": len(baselines),
        "fault_runs": len(faults),
        "examples": int(x.shape[0]),
        "features": len(FEATURE_NAMES),
        "per_mode": {m: {"runs": seen[m], "detected": detected[m]} for m in sorted(seen)},
        "calibration_hours": round(calibration.flight_hours, 3),
        "classifier": f"RandomForestClassifier(n_estimators={N_TREES}, max_features={MAX_FEATURES}, "
        f"min_samples_leaf=2, random_state={RANDOM_STATE})",
    }
    return Diagnoser(calibration=calibration, classifier=clf, name=name, meta=meta)
