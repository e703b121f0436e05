"""Campaign report and data-set export on a 100-run campaign (printed as ratios, not asserted).

Issue targets: the campaign report for 100 runs in <= 10 s; the data-set export's throughput in samples/s
against the time-series read speed measured in the same run (reading every run's stored series once).
"""

import json
import time
from pathlib import Path

import pytest

from sim_worker.campaign.load import load_campaign
from sim_worker.campaign.runner import run_campaign
from sim_worker.campaign.statistics import campaign_statistics, diagnosis_scores
from sim_worker.datasets.export import export_dataset
from sim_worker.engine.parquet import read_run_parquet
from sim_worker.reports.campaign import render_html, render_pdf
from sim_worker.specs.common import Outcome

# 20 repetitions of three faults (one swept over two gains) on the short mission: 80 fault runs + 20 baselines
SPEC = """
name: bench-100
mission: short
seed: 2026
repetitions: 20
phases: [level]
onset_offset_s: {min: 2.0, max: 8.0}
faults:
  - {id: gps.spoofing}
  - {id: servo.stuck, channels: random}
  - {id: servo.damage, sweep: {gain: [0.3, 0.6]}}
"""


@pytest.mark.bench
def test_report_and_export_of_a_100_run_campaign(tmp_path: Path) -> None:
    (tmp_path / "spec.yaml").write_text(SPEC)
    spec = load_campaign(tmp_path / "spec.yaml")
    camp = tmp_path / "camp"
    report = run_campaign(spec=spec, out_dir=camp, workers=2, progress=False)
    errors = [r.error or "" for r in report.runs if r.outcome == Outcome.error]
    assert not errors, errors[0]
    rows = json.loads((camp / "summary.json").read_text())["runs"]
    n_runs = len(rows)
    assert n_runs == 100

    # baseline: read every stored series once
    t0 = time.perf_counter()
    samples = sum(len(read_run_parquet(camp / r["timeseries"]).columns["t_s"]) for r in rows if r.get("timeseries"))
    read_s = time.perf_counter() - t0

    t0 = time.perf_counter()
    st = campaign_statistics(rows)
    scores = diagnosis_scores(rows)
    html = render_html(st, title="bench", meta=[], scores=scores)
    html_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    pdf = render_pdf(st, title="bench", meta=[], scores=scores)
    pdf_s = time.perf_counter() - t0
    assert "<img" in html and pdf.startswith(b"%PDF")

    t0 = time.perf_counter()
    ds = export_dataset(camp, tmp_path / "set", fmt="parquet", window_s=2.0)
    export_s = time.perf_counter() - t0
    assert ds.samples == samples

    print(
        f"\n{n_runs}-run campaign, {samples} samples: read all series {read_s:.2f} s "
        f"({samples / read_s:.0f} samples/s); "
        f"report HTML {html_s:.2f} s, PDF {pdf_s:.2f} s ({len(pdf) / 1e3:.0f} kB; target <= 10 s; "
        f"PDF / series read {pdf_s / read_s:.2f}x); data-set export {export_s:.2f} s "
        f"({samples / export_s:.0f} samples/s, {ds.bytes / 1e6:.1f} MB, {ds.windows} windows; "
        f"export / series read {export_s / read_s:.2f}x)"
    )
