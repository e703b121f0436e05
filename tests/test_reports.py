"""Campaign statistics and the campaign report (docs/reports.md): Wilson intervals as published, cells and
curves from the summary's rows, and a report whose HTML/PDF/CSV hold what the numbers say."""

import csv
import json
from pathlib import Path

import pytest
from test_cli import one_error_line, uavsim

from sim_worker.campaign.statistics import campaign_statistics, wilson_interval

# Two repetitions of a three-point sweep and a plain fault, level and glide, short mission.
SPEC = """
name: report-test
mission: short
seed: 55
repetitions: 2
phases: [level, glide]
onset_offset_s: 5.0
faults:
  - {id: servo.damage, channels: [left_ruddervator], sweep: {gain: [0.2, 0.6, 0.9]}}
  - {id: gps.spoofing}
"""


@pytest.mark.parametrize(
    ("k", "n", "low", "high"),
    [(0, 10, 0.0, 0.2775), (5, 10, 0.2366, 0.7634), (10, 10, 0.7225, 1.0), (1, 3, 0.0615, 0.7923)],
)
def test_wilson_interval_matches_published_values(k: int, n: int, low: float, high: float) -> None:
    lo, hi = wilson_interval(k, n)
    assert lo == pytest.approx(low, abs=5e-5) and hi == pytest.approx(high, abs=5e-5)


@pytest.fixture(scope="module")
def campaign(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("report")
    (root / "spec.yaml").write_text(SPEC)
    proc = uavsim("campaign", "run", str(root / "spec.yaml"), "--out", str(root / "out"), "--quiet")
    assert proc.returncode == 0, proc.stderr
    return root / "out"


def test_cells_count_every_fault_run_once_and_curves_follow_the_sweep(campaign: Path) -> None:
    rows = json.loads((campaign / "summary.json").read_text())["runs"]
    st = campaign_statistics(rows)
    assert st.faults == ["gps.spoofing", "servo.damage"]  # catalog order, not spec order
    assert st.phases == ["level", "glide"]  # mission order
    fault_rows = [r for r in rows if r["fault"]]
    assert sum(c.n for c in st.cells.values()) == len(fault_rows)
    for (f, p), cell in st.cells.items():
        sel = [r for r in fault_rows if r["fault"]["id"] == f and r["phase"] == p]
        for o, share in cell.shares.items():
            k = sum(1 for r in sel if r["outcome"] == o)
            assert (share.k, share.n) == (k, len(sel))
            assert (share.low, share.high) == wilson_interval(k, len(sel))
    curves = [c for c in st.curves if c.fault == "servo.damage"]
    assert [c.phase for c in curves] == ["level", "glide"]  # mission order, not alphabetical
    assert all(c.param == "gain" for c in curves)
    for c in curves:
        assert c.amplitude == [0.2, 0.6, 0.9] and c.n == [2, 2, 2]
        sel = [r for r in fault_rows if r["fault"]["id"] == "servo.damage" and r["phase"] == c.phase]
        for a, share in zip(c.amplitude, c.worse_than_nominal, strict=True):
            at = [r for r in sel if r["fault"]["sweep"]["gain"] == a]
            assert share == sum(1 for r in at if r["outcome"] != "nominal") / len(at)
    assert set(st.summaries) == set(st.faults) and all("95 %" in s for s in st.summaries.values())


def test_the_report_as_html_pdf_and_csv(campaign: Path, tmp_path: Path) -> None:
    html_path, pdf_path, csv_dir = tmp_path / "r.html", tmp_path / "r.pdf", tmp_path / "csv"
    proc = uavsim("campaign", "report", str(campaign), "--out", str(html_path), "--csv", str(csv_dir))
    assert proc.returncode == 0, proc.stderr
    text = html_path.read_text()
    assert "Campaign report: report-test" in text and "servo.damage" in text
    assert text.count("data:image/png;base64,") >= 2  # the matrix and the sensitivity curves
    proc = uavsim("campaign", "report", str(campaign), "--out", str(pdf_path))
    assert proc.returncode == 0, proc.stderr
    pdf = pdf_path.read_bytes()
    assert pdf.startswith(b"%PDF") and pdf.count(b"/Type /Page\n") + pdf.count(b"/Type /Page ") >= 3
    with (csv_dir / "cells.csv").open() as fh:
        cells = list(csv.DictReader(fh))
    assert {(r["fault"], r["phase"]) for r in cells} == {(f, p) for f in ("gps.spoofing", "servo.damage")
                                                       for p in ("level", "glide")}
    with (csv_dir / "curves.csv").open() as fh:
        assert len(list(csv.DictReader(fh))) == 6  # 3 amplitudes x 2 phases


def test_bad_report_input_is_one_error_line(campaign: Path, tmp_path: Path) -> None:
    proc = uavsim("campaign", "report", str(campaign), "--out", str(tmp_path / "r.docx"))
    assert proc.returncode == 2 and "--out" in one_error_line(proc)
    proc = uavsim("campaign", "report", str(tmp_path), "--out", str(tmp_path / "r.pdf"))
    assert proc.returncode == 2 and "summary.json" in one_error_line(proc)


def test_a_run_damage_report_holds_its_judgement_damage_figures_and_how_to_reproduce(
    campaign: Path, tmp_path: Path
) -> None:
    rows = json.loads((campaign / "summary.json").read_text())["runs"]
    row = next(r for r in rows if r["fault"] and r["fault"]["id"] == "gps.spoofing" and r["phase"] == "level")
    html_path, pdf_path = tmp_path / "run.html", tmp_path / "run.pdf"
    proc = uavsim("campaign", "report", str(campaign), "--run", row["id"], "--out", str(html_path))
    assert proc.returncode == 0, proc.stderr
    text = html_path.read_text()
    for heading in ("Mission and fault", "Judgement and evidence", "Damage effect", "Event timeline", "Reproduce"):
        assert f"<h2>{heading}</h2>" in text
    assert text.count("data:image/png;base64,") == 5  # altitude/airspeed, attitude, rates, surfaces, track
    assert row["diagnosis"]["summary"].split(":")[0] in text and str(row["seed"]) in text
    assert "fault_onset" in text and "peak_load_factor_g" in text
    proc = uavsim("campaign", "report", str(campaign), "--run", row["id"], "--out", str(pdf_path))
    assert proc.returncode == 0, proc.stderr
    pdf = pdf_path.read_bytes()
    assert pdf.startswith(b"%PDF") and pdf.count(b"/Type /Page\n") + pdf.count(b"/Type /Page ") >= 6
    proc = uavsim("campaign", "report", str(campaign), "--run", "no-such-run", "--out", str(pdf_path))
    assert proc.returncode == 2 and "--run" in one_error_line(proc)


def test_the_report_scores_the_stored_judgements_as_diagnose_evaluate_does(campaign: Path, tmp_path: Path) -> None:
    from sim_worker.campaign.statistics import diagnosis_scores

    rows = json.loads((campaign / "summary.json").read_text())["runs"]
    scores = diagnosis_scores(rows)
    proc = uavsim("diagnose", "evaluate", str(campaign), "--json")
    assert proc.returncode == 0, proc.stderr
    evaluated = json.loads(proc.stdout)
    assert scores is not None
    for key in ("with_signature", "component_accuracy", "mode_accuracy", "channel_accuracy", "false_alarms",
                "detection_delay_s", "confusion_mode"):
        assert scores[key] == evaluated[key], key
    out = tmp_path / "r.html"
    assert uavsim("campaign", "report", str(campaign), "--out", str(out)).returncode == 0
    text = out.read_text()
    assert "<h2>Diagnosis</h2>" in text and "<h2>Diagnosis confusion matrix</h2>" in text
