"""Labelled fault data sets from a campaign output folder (docs/datasets.md).

A data set is what a researcher trains a fault detector on: per run, the observables (the analysis's channel
set, never the true state: docs/diagnosis.md §1) and per-sample labels; per run, its metadata; optional fixed
windows with their labels; splits by seed, so that train, validation and test never share a flight seed (a
fault run and its paired baseline share one); and a data card. Everything is readable with pyarrow (Parquet)
or h5py (HDF5) alone.
"""

import hashlib
import json
import math
import os
import platform
import shutil
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import h5py
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

import sim_worker
from sim_worker.diagnosis.observables import OBSERVABLES, observable_columns
from sim_worker.diagnosis.rules import component_of
from sim_worker.diagnosis.train import LabelledRun, campaign_runs
from sim_worker.engine.columns import MODE_NAMES, PHASE_NAMES
from sim_worker.engine.parquet import read_run_parquet

Format = Literal["parquet", "hdf5"]
SPLITS = ("train", "validation", "test")
SPLIT_SHARES = (0.70, 0.15, 0.15)
MAX_WINDOW_S = 600.0
NONE = "none"  # the label of a sample (or window) without an active fault
WINDOW_FAULT_SHARE = 0.5  # a window is labelled with the fault when it is active in at least half its samples
LABELS: dict[str, str] = {
    "label_fault_active": "1 while the injected fault acts on its channel (the simulator's own flag), else 0",
    "label_component": "the faulted component (gps, imu, airspeed, baro, mag, servo) while the fault is active, "
    "else 'none'",
    "label_mode": "the fault's catalog id (e.g. gps.spoofing) while active, else 'none'",
    "label_channel": "the faulted channel(s), comma-separated (servo, IMU axis, GPS field), while active, else 'none'",
    "label_phase": "the mission phase the flight computer is in (launch, climb, level, glide, terminal)",
    "label_fc_mode": "the flight computer's mode (normal, inertial, level_flight, imu_hold, ...)",
}


class DatasetError(ValueError):
    """The campaign folder or the options cannot make a data set (the message names what)."""


@dataclass(frozen=True)
class DatasetSummary:
    """What an export wrote."""

    out: Path
    runs: int
    samples: int
    windows: int
    bytes: int
    content_sha256: str
    splits: dict[str, int]


def seed_splits(seeds: list[int]) -> dict[int, str]:
    """Assign each flight seed to train/validation/test: ranked by a hash of the seed (so the assignment does not
    follow repetition order), cut at the shares; with three or more seeds each split gets at least one."""
    unique = sorted(set(seeds), key=lambda s: hashlib.sha256(str(s).encode()).hexdigest())
    n = len(unique)
    n_val = round(SPLIT_SHARES[1] * n)
    n_test = round(SPLIT_SHARES[2] * n)
    if n >= 3:
        n_val, n_test = max(1, n_val), max(1, n_test)
    n_train = n - n_val - n_test
    names = [SPLITS[0]] * n_train + [SPLITS[1]] * n_val + [SPLITS[2]] * n_test
    return dict(zip(unique, names, strict=True))


def _labels(run: LabelledRun, cols: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    n = cols["t_s"].size
    active = np.asarray(cols["fault_active"], dtype=np.float64) > 0.5
    fault = run.fault or {}

    def when_active(value: str | None) -> np.ndarray:
        return np.where(active, value or NONE, NONE).astype(object)

    phase_codes = np.asarray(cols["phase"], dtype=np.int64)
    mode_codes = np.asarray(cols["mode"], dtype=np.int64)
    return {
        "label_fault_active": active.astype(np.int8),
        "label_component": when_active(component_of(fault["id"]) if fault else None),
        "label_mode": when_active(fault.get("id")),
        "label_channel": when_active(fault.get("channel")),
        "label_phase": np.array([PHASE_NAMES[c] for c in phase_codes], dtype=object) if n else np.array([], object),
        "label_fc_mode": np.array([MODE_NAMES[c] for c in mode_codes], dtype=object) if n else np.array([], object),
    }


def _windows(run_id: str, split: str, t: np.ndarray, labels: dict[str, np.ndarray], window_s: float) -> list[dict]:
    dt = float(np.median(np.diff(t))) if t.size > 1 else 0.02
    size = max(1, round(window_s / dt))
    out = []
    for start in range(0, t.size - size + 1, size):
        stop = start + size
        share = float(labels["label_fault_active"][start:stop].mean())
        faulty = share >= WINDOW_FAULT_SHARE
        mode = next((m for m in labels["label_mode"][start:stop] if m != NONE), NONE) if faulty else NONE
        comp = next((m for m in labels["label_component"][start:stop] if m != NONE), NONE) if faulty else NONE
        chan = next((m for m in labels["label_channel"][start:stop] if m != NONE), NONE) if faulty else NONE
        out.append(
            {
                "run_id": run_id,
                "split": split,
                "row_start": start,
                "row_stop": stop,
                "t_start_s": float(t[start]),
                "t_end_s": float(t[stop - 1]),
                "fault_active_share": share,
                "label_component": comp,
                "label_mode": mode,
                "label_channel": chan,
                "label_phase": str(labels["label_phase"][start]),
            }
        )
    return out


def _meta_row(run: LabelledRun, split: str, n: int, file: str, t_end: float) -> dict[str, Any]:
    f = run.fault or {}
    s = run.summary
    return {
        "run_id": run.id,
        "split": split,
        "seed": int(s["seed"]),
        "repetition": int(s.get("repetition", 0)),
        "baseline_id": run.baseline_id or "",
        "is_baseline": run.fault is None,
        "fault_id": f.get("id", NONE),
        "component": component_of(f["id"]) if f else NONE,
        "channel": f.get("channel", NONE),
        "params_json": json.dumps(f.get("params", {}), sort_keys=True),
        "planned_phase": s.get("phase") or "",
        "onset_s": float(run.onset_s) if run.onset_s is not None else math.nan,
        "end_s": t_end,
        "outcome": s.get("outcome", ""),
        "samples": n,
        "file": file,
    }


def _schema_doc(channels: list[str]) -> list[dict[str, Any]]:
    defs = {o.name: o for o in OBSERVABLES}
    doc: list[dict[str, Any]] = [
        {"name": c, "unit": defs[c].unit, "rate_hz": defs[c].rate_hz, "group": defs[c].group.value,
         "description": defs[c].description}
        for c in channels
    ]
    doc += [{"name": k, "unit": "", "rate_hz": None, "group": "label", "description": v} for k, v in LABELS.items()]
    return doc


def _sha256_files(paths: list[Path]) -> str:
    h = hashlib.sha256()
    for p in paths:
        h.update(p.name.encode())
        with p.open("rb") as fh:
            while chunk := fh.read(1 << 20):
                h.update(chunk)
    return h.hexdigest()


def export_dataset(
    campaign_dir: str | Path,
    out: str | Path,
    *,
    fmt: Format = "parquet",
    window_s: float | None = None,
    servo_positions_measured: bool = True,
    overwrite: bool = False,
    progress: Callable[[str, float], None] | None = None,
) -> DatasetSummary:
    """Write the data set of a campaign output folder to `out` (a new folder; docs/datasets.md)."""
    if fmt not in ("parquet", "hdf5"):
        raise DatasetError(f"--format: {fmt!r} is not one of parquet, hdf5")
    if window_s is not None and not (math.isfinite(window_s) and 0.0 < window_s <= MAX_WINDOW_S):
        raise DatasetError(f"--window-s: {window_s} is not within (0, {MAX_WINDOW_S:g}] s")
    try:
        runs = campaign_runs(campaign_dir)
    except FileNotFoundError as exc:
        raise DatasetError(str(exc)) from exc
    if not runs:
        raise DatasetError(f"{campaign_dir}: the campaign has no run with a time series")
    out = Path(out)
    if out.exists():
        if not overwrite:
            raise DatasetError(f"--out: {out} exists (pass --overwrite to replace it)")
        shutil.rmtree(out)
    tmp = out.with_name(out.name + ".partial")
    shutil.rmtree(tmp, ignore_errors=True)
    (tmp / "samples").mkdir(parents=True)
    summary = json.loads((Path(campaign_dir) / "summary.json").read_text())
    splits = seed_splits([int(r.summary["seed"]) for r in runs])
    meta_rows: list[dict[str, Any]] = []
    window_rows: list[dict[str, Any]] = []
    files: list[Path] = []
    channels: list[str] | None = None
    samples = 0
    h5: h5py.File | None = h5py.File(tmp / "dataset.h5", "w") if fmt == "hdf5" else None
    try:
        for i, run in enumerate(runs):
            if progress is not None:
                progress(run.id, (i + 1) / len(runs))
            result = read_run_parquet(run.path)
            obs = observable_columns(result.columns, servo_positions_measured=servo_positions_measured)
            labels = _labels(run, result.columns)
            names = list(obs)
            if channels is None:
                channels = names
            elif names != channels:
                raise DatasetError(f"run {run.id}: its channels differ from the first run's (mixed campaigns?)")
            split = splits[int(run.summary["seed"])]
            t = np.asarray(obs["t_s"], dtype=np.float64)
            if h5 is None:
                table = pa.table({**{k: np.asarray(v, dtype=np.float64) for k, v in obs.items()},
                                  **{k: pa.array(v.tolist()) if v.dtype == object else v for k, v in labels.items()}})
                path = tmp / "samples" / f"{run.id}.parquet"
                pq.write_table(table, path, compression="zstd")
                files.append(path)
                rel = f"samples/{run.id}.parquet"
            else:
                g = h5.create_group(f"samples/{run.id}")
                for k, v in obs.items():
                    g.create_dataset(k, data=np.asarray(v, dtype=np.float64), compression="gzip", compression_opts=1)
                for k, v in labels.items():
                    data = v.astype("S") if v.dtype == object else v
                    g.create_dataset(k, data=data, compression="gzip", compression_opts=1)
                rel = f"dataset.h5:/samples/{run.id}"
            samples += t.size
            meta_rows.append(_meta_row(run, split, int(t.size), rel, float(t[-1]) if t.size else 0.0))
            if window_s is not None:
                window_rows += _windows(run.id, split, t, labels, window_s)
    finally:
        if h5 is not None:
            h5.close()
    if h5 is not None:
        files.append(tmp / "dataset.h5")
    runs_path = tmp / "runs.parquet"
    pq.write_table(pa.Table.from_pylist(meta_rows), runs_path, compression="zstd")
    files.append(runs_path)
    if window_rows:
        pq.write_table(pa.Table.from_pylist(window_rows), tmp / "windows.parquet", compression="zstd")
        files.append(tmp / "windows.parquet")
    content = _sha256_files(files)
    split_counts = {s: sum(1 for r in meta_rows if r["split"] == s) for s in SPLITS}
    card = {
        "name": f"{summary['campaign'].get('name', Path(campaign_dir).name)} fault data set",
        "format": fmt,
        "layout": "docs/datasets.md",
        "runs": len(meta_rows),
        "samples": samples,
        "windows": len(window_rows),
        "window_s": window_s,
        "window_rule": f"fixed, non-overlapping; labelled with the fault when it is active in >= "
        f"{WINDOW_FAULT_SHARE:.0%} of the window's samples, else 'none'",
        "record_rate_hz": summary["campaign"].get("execution", {}).get("record_rate_hz"),
        "servo_positions_measured": servo_positions_measured,
        "schema": _schema_doc(channels or []),
        "labels": LABELS,
        "splits": {
            "rule": "by flight seed (a fault run and its paired baseline share one): seeds ranked by sha256 of the "
            "seed, cut at 70/15/15 %; no seed is in two splits",
            "runs": split_counts,
            "seeds": {s: sorted({int(r["seed"]) for r in meta_rows if r["split"] == s}) for s in SPLITS},
        },
        "generated_by": {
            "uavsim": sim_worker.__version__,
            "python": platform.python_version(),
            "numpy": np.__version__,
            "pyarrow": pa.__version__,
            "h5py": h5py.__version__,
        },
        "campaign": summary["campaign"],
        "content_sha256": content,
    }
    (tmp / "datacard.json").write_text(json.dumps(card, indent=2, default=str) + "\n")
    os.replace(tmp, out)  # a data set appears whole or not at all
    size = sum(p.stat().st_size for p in out.rglob("*") if p.is_file())
    return DatasetSummary(
        out=out, runs=len(meta_rows), samples=samples, windows=len(window_rows), bytes=size,
        content_sha256=content, splits=split_counts,
    )
