"""`uavsim dataset export` (docs/datasets.md): a data set re-read with pyarrow / h5py alone agrees with the
campaign's summary.json, no seed crosses splits, truth never gets in, and bad input is one error line."""

import hashlib
import json
from pathlib import Path

import h5py
import numpy as np
import pyarrow.parquet as pq
import pytest
from test_cli import one_error_line, uavsim

from sim_worker.datasets.export import NONE, SPLITS, seed_splits
from sim_worker.diagnosis.observables import OBSERVABLE_NAMES
from sim_worker.engine.columns import TRUE_COLUMNS

# Five repetitions (five seeds: every split gets one) of two faults on the short mission.
SPEC = """
name: dataset-test
mission: short
seed: 91
repetitions: 5
phases: [level]
onset_offset_s: 6.0
faults:
  - {id: gps.spoofing}
  - {id: servo.stuck, channels: [right_ruddervator]}
"""


@pytest.fixture(scope="module")
def campaign(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("dataset")
    (root / "spec.yaml").write_text(SPEC)
    out = root / "out"
    proc = uavsim("campaign", "run", str(root / "spec.yaml"), "--out", str(out), "--quiet")
    assert proc.returncode == 0, proc.stderr
    return out


@pytest.fixture(scope="module")
def parquet_set(campaign: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("ds") / "set"
    proc = uavsim("dataset", "export", str(campaign), "--out", str(out), "--window-s", "2")
    assert proc.returncode == 0, proc.stderr
    assert "15 runs" in proc.stdout
    return out


def test_labels_agree_with_the_campaign_summary(campaign: Path, parquet_set: Path) -> None:
    summary = {r["id"]: r for r in json.loads((campaign / "summary.json").read_text())["runs"]}
    runs = pq.read_table(parquet_set / "runs.parquet").to_pylist()
    assert {r["run_id"] for r in runs} == set(summary)
    for meta in runs:
        s = summary[meta["run_id"]]
        assert meta["seed"] == s["seed"] and meta["outcome"] == s["outcome"]
        samples = pq.read_table(parquet_set / meta["file"]).to_pydict()
        active = np.asarray(samples["label_fault_active"])
        modes = np.asarray(samples["label_mode"], dtype=object)
        assert meta["samples"] == active.size
        if s["fault"] is None:
            assert meta["is_baseline"] and not active.any() and set(modes) == {NONE}
            continue
        assert meta["fault_id"] == s["fault"]["id"] and meta["channel"] == s["fault"]["channel"]
        onset = next(e["t_s"] for e in s["events"] if e["kind"] == "fault_onset")
        assert meta["onset_s"] == pytest.approx(onset)
        t = np.asarray(samples["t_s"])
        first = int(np.argmax(active))
        assert active.any() and t[first] == pytest.approx(onset, abs=0.021)  # the first active sample
        assert set(modes[active == 1]) == {s["fault"]["id"]} and set(modes[active == 0]) <= {NONE}
        comps = np.asarray(samples["label_component"], dtype=object)
        assert set(comps[active == 1]) == {s["fault"].get("sensor") or s["fault"]["location"]}  # gps, servo, ...
        assert meta["component"] == (s["fault"].get("sensor") or "servo")
        chans = np.asarray(samples["label_channel"], dtype=object)
        assert set(chans[active == 1]) == {s["fault"]["channel"]}
        assert set(samples["label_phase"]) <= {"launch", "climb", "level", "glide", "terminal"}


def test_no_seed_crosses_splits_and_every_split_is_used(parquet_set: Path) -> None:
    runs = pq.read_table(parquet_set / "runs.parquet").to_pylist()
    split_of: dict[int, set[str]] = {}
    for r in runs:
        split_of.setdefault(r["seed"], set()).add(r["split"])
    assert all(len(s) == 1 for s in split_of.values()), split_of
    assert {r["split"] for r in runs} == set(SPLITS)
    # a fault run is in its baseline's split
    by_id = {r["run_id"]: r for r in runs}
    assert all(by_id[r["baseline_id"]]["split"] == r["split"] for r in runs if r["baseline_id"])
    windows = pq.read_table(parquet_set / "windows.parquet").to_pylist()
    assert windows and all(w["split"] == by_id[w["run_id"]]["split"] for w in windows)


def test_seed_splits_are_a_partition_with_shares() -> None:
    seeds = list(range(1000, 1100))
    s = seed_splits(seeds + seeds[:10])  # repeated seeds: one split each
    assert set(s) == set(seeds)
    counts = {name: sum(1 for v in s.values() if v == name) for name in SPLITS}
    assert counts == {"train": 70, "validation": 15, "test": 15}
    assert seed_splits(list(reversed(seeds))) == s  # the order of the runs does not matter


def test_windows_are_labelled_by_the_fault_share(parquet_set: Path) -> None:
    windows = pq.read_table(parquet_set / "windows.parquet").to_pylist()
    runs = {r["run_id"]: r for r in pq.read_table(parquet_set / "runs.parquet").to_pylist()}
    for w in windows[:400]:
        samples = pq.read_table(parquet_set / runs[w["run_id"]]["file"], columns=["label_fault_active"])
        active = np.asarray(samples["label_fault_active"])[w["row_start"] : w["row_stop"]]
        assert w["row_stop"] - w["row_start"] == 100  # 2 s at 50 Hz
        assert w["fault_active_share"] == pytest.approx(active.mean())
        assert (w["label_mode"] != NONE) == (active.mean() >= 0.5)


def test_truth_never_gets_in_and_the_card_describes_every_column(parquet_set: Path) -> None:
    card = json.loads((parquet_set / "datacard.json").read_text())
    runs = pq.read_table(parquet_set / "runs.parquet").to_pylist()
    cols = pq.read_schema(parquet_set / runs[0]["file"]).names
    leaked = set(cols) & (set(TRUE_COLUMNS) | {"fault_active"})  # phase and mode: the computer reports them
    assert not leaked
    assert {c for c in cols if not c.startswith("label_")} <= OBSERVABLE_NAMES
    assert {d["name"] for d in card["schema"]} == set(cols)
    assert all(d["rate_hz"] > 0 and d["description"] for d in card["schema"] if d["group"] != "label")
    seeds = card["splits"]["seeds"]
    assert sum(len(v) for v in seeds.values()) == 5
    # the content hash is the hash of the files it names (a re-export would reproduce it)
    files = [parquet_set / r["file"] for r in runs]  # in run order, then the tables
    h = hashlib.sha256()
    for p in [*files, parquet_set / "runs.parquet", parquet_set / "windows.parquet"]:
        h.update(p.name.encode())
        h.update(p.read_bytes())
    assert card["content_sha256"] == h.hexdigest()


def test_a_re_export_is_bit_identical(campaign: Path, parquet_set: Path, tmp_path: Path) -> None:
    proc = uavsim("dataset", "export", str(campaign), "--out", str(tmp_path / "again"), "--window-s", "2")
    assert proc.returncode == 0, proc.stderr
    card = json.loads((parquet_set / "datacard.json").read_text())
    again = json.loads((tmp_path / "again" / "datacard.json").read_text())
    assert again["content_sha256"] == card["content_sha256"]


def test_hdf5_holds_the_same_samples(campaign: Path, parquet_set: Path, tmp_path: Path) -> None:
    out = tmp_path / "h5set"
    proc = uavsim("dataset", "export", str(campaign), "--out", str(out), "--format", "hdf5")
    assert proc.returncode == 0, proc.stderr
    runs = pq.read_table(parquet_set / "runs.parquet").to_pylist()
    with h5py.File(out / "dataset.h5", "r") as f:
        assert set(f["samples"]) == {r["run_id"] for r in runs}
        r = next(r for r in runs if not r["is_baseline"])
        g = f["samples"][r["run_id"]]
        pqt = pq.read_table(parquet_set / r["file"]).to_pydict()
        assert np.array_equal(g["imu_roll_rad"][()], np.asarray(pqt["imu_roll_rad"]))
        assert [m.decode() for m in g["label_mode"][()]] == pqt["label_mode"]


@pytest.mark.parametrize(
    ("args", "names"),
    [
        (["--window-s", "0"], "--window-s"),
        (["--window-s", "1e9"], "--window-s"),
        (["--format", "csv"], "--format"),
    ],
)
def test_bad_options_are_one_error_line(campaign: Path, tmp_path: Path, args: list[str], names: str) -> None:
    proc = uavsim("dataset", "export", str(campaign), "--out", str(tmp_path / "x"), *args)
    assert proc.returncode == 2
    assert names in one_error_line(proc)
    assert not (tmp_path / "x").exists()  # nothing half-written


def test_not_a_campaign_folder_and_an_existing_out(tmp_path: Path, parquet_set: Path, campaign: Path) -> None:
    proc = uavsim("dataset", "export", str(tmp_path), "--out", str(tmp_path / "y"))
    assert proc.returncode == 2 and "summary.json" in one_error_line(proc)
    proc = uavsim("dataset", "export", str(campaign), "--out", str(parquet_set))
    assert proc.returncode == 2 and "--overwrite" in one_error_line(proc)
