"""`uavsim flights import`, `uavsim validate compare|replay` and the validation report, as an operator runs them."""

import json
from pathlib import Path

import pytest
from test_cli import one_error_line, uavsim

from sim_worker.engine.parquet import write_run_parquet
from sim_worker.engine.run import run_flight
from sim_worker.flights import export
from sim_worker.flights.compare import compare
from sim_worker.flights.record import import_flight
from sim_worker.flights.store import load_record, write_flight
from sim_worker.reports.validation import Side, compare_report
from sim_worker.specs.mission import MissionSpec
from sim_worker.specs.run import RunSpec


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("flights-cli")
    run = run_flight(RunSpec(id="cli-run", mission=MissionSpec(max_duration_s=15.0)))
    write_run_parquet(run, root / "run.parquet")
    export.write_dataflash(run.columns, root / "log.bin")
    export.write_csv(run.columns, root / "log.csv", root / "map.json")
    return {"root": root, "run": root / "run.parquet", "bin": root / "log.bin", "csv": root / "log.csv",
            "map": root / "map.json"}  # fmt: skip


def test_import_writes_a_flight_record_and_compare_and_replay_read_it(files: dict[str, Path]) -> None:
    out = files["root"] / "flight"
    proc = uavsim("flights", "import", str(files["bin"]), "--out", str(out), "--json")
    assert proc.returncode == 0, proc.stderr
    meta = json.loads(proc.stdout)
    assert meta["source_format"] == "dataflash" and meta["n_samples"] == 751 and (out / "flight.parquet").is_file()
    proc = uavsim("validate", "compare", str(files["run"]), str(out), "--align-channel", "imu_pitch_rad", "--json")
    assert proc.returncode == 0, proc.stderr
    cmp = json.loads(proc.stdout)
    assert cmp["lag_s"] == 0.0 and cmp["alignment"] == "xcorr"
    pitch = next(c for c in cmp["channels"] if c["channel"] == "imu_pitch_rad")
    assert pitch["max_abs_error"] < 1e-4 and pitch["theil_u"] < 1e-3  # ATT's 0.01 deg resolution
    proc = uavsim("validate", "replay", str(files["run"]), "--json")
    assert proc.returncode == 0, proc.stderr
    rep = json.loads(proc.stdout)
    assert rep["reference"] == "truth" and max(rep["max_abs_error"].values()) == 0.0
    proc = uavsim("validate", "replay", str(out))
    assert proc.returncode == 0 and "open-loop replay over 15.0 s against its observables" in proc.stdout


def test_bad_inputs_are_one_error_line_and_exit_2(files: dict[str, Path]) -> None:
    cut = files["root"] / "cut.bin"
    cut.write_bytes(files["bin"].read_bytes()[:5000])
    cases = [
        (("flights", "import", str(cut)), "truncated DataFlash log"),
        (("flights", "import", str(files["csv"])), "needs a column mapping file"),
        (("flights", "import", str(files["root"] / "nope.ulg")), "no such file"),
        (("flights", "import", str(files["map"])), "unknown log format"),
        (("flights", "import", str(files["bin"]), "--max-samples", "100"), "too many samples: 751 at 50 Hz"),
        (("flights", "import", str(files["bin"]), "--max-samples", "1"), "--max-samples"),
        (("validate", "compare", str(files["run"]), str(files["bin"])), "neither a run nor a flight record"),
        (("validate", "replay", str(files["run"]), "--channel-map", str(files["map"])), "channel map"),
        (("validate", "compare", str(files["run"]), str(files["run"]), "--report", "v.txt"), "name a .html or .pdf"),
    ]
    for args, text in cases:
        proc = uavsim(*args)
        assert proc.returncode == 2, (args, proc.stderr)
        assert text in one_error_line(proc), (args, proc.stderr)
    proc = uavsim("flights", "import", str(files["csv"]), "--mapping", str(files["map"]), "--out",
                  str(files["root"] / "csvflight"))  # fmt: skip
    assert proc.returncode == 0 and "csv, 751 samples at 50 Hz" in proc.stdout


def test_compare_writes_a_self_contained_validation_report(files: dict[str, Path]) -> None:
    out = files["root"] / "flight-report"
    write_flight(import_flight(files["bin"]), out)  # in process: the import's CLI is the test above's
    page = files["root"] / "v.html"
    proc = uavsim("validate", "compare", str(files["run"]), str(out), "--align-channel", "imu_pitch_rad",
                  "--channels", "imu_pitch_rad,imu_q_radps,baro_alt_m", "--report", str(page))  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert f"validation report written to {page}" in proc.stdout
    text = page.read_text()
    # the inputs, the alignment, a metrics row per channel with its meaning, an overlay per channel, inline
    assert "Validation report: cli-run vs log" in text and "uavsim " in text and "&quot;seed&quot;:" in text
    assert "xcorr: by the lag maximising the cross-correlation" in text and "+0.000 s" in text
    assert "sha256" in text and "dataflash" in text and "Theil&#x27;s U" in text and "0 a perfect match" in text
    for ch in ("imu_pitch_rad", "imu_q_radps", "baro_alt_m"):
        assert f"<tr><td>{ch}</td><td>751</td>" in text
    assert text.count("<img alt=") == 3 and text.count("src='data:image/png;base64,") == 3
    assert "http://" not in text and "https://" not in text and "<script" not in text and "<link" not in text
    assert "@media print" in text and "break-after:avoid" in text
    # the same report as a PDF (in process: the CLI's path is the same function with fmt="pdf")
    a, b = load_record(files["run"]), load_record(out)
    c = compare(a.columns, b.columns, a_name=a.name, b_name=b.name, channels=["imu_pitch_rad"])
    pdf = compare_report(a.columns, b.columns, c, a=Side(a.name), b=Side(b.name), fmt="pdf")
    assert pdf[:5] == b"%PDF-" and b"/Subtype /Image" in pdf
