"""Critical-amplitude search: bisection on synthetic responses (exact brackets, probe counts, the honest
cases), the spec's validation, determinism, and one small flown search whose bracket must agree with the
flown probes and with the geometry of a GPS position offset."""

import json
import math
import os
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from sim_worker.campaign.critical import CellSearch, ProbeRequest, ProbeRuns, crossed, run_searches
from sim_worker.campaign.load import SpecError, campaign_from_data, count_runs
from sim_worker.specs.common import OUTCOME_SEVERITY, Outcome
from sim_worker.specs.critical import CriticalCell, CriticalSearch, grid_points, probes_needed

Response = Callable[[float, int], Outcome]  # amplitude, repetition -> outcome


def step(*edges: tuple[float, Outcome]) -> Response:
    """Nominal below the first edge, then each edge's class from its amplitude on (same for every repetition)."""

    def f(a: float, r: int) -> Outcome:
        out = Outcome.nominal
        for edge, cls in edges:
            if a >= edge:
                out = cls
        return out

    return f


def search(response: Response, repetitions: int = 3, **kw: Any) -> tuple[CriticalCell, list[list[float]]]:
    """Run one cell against a synthetic response; the result and the amplitudes of each round."""
    spec = CriticalSearch.model_validate({"param": "a", **kw})
    cell = CellSearch(spec, line=0, fault="x.y", channels=["c"], unit="u", phase="level", repetitions=repetitions)
    rounds: list[list[float]] = []

    def fly(batch: list[ProbeRequest]) -> list[ProbeRuns]:
        rounds.append([req.amplitude for req in batch])
        return [
            ProbeRuns(
                run_ids=[f"r{r}-c{req.index:02d}" for r in range(repetitions)],
                outcomes=[response(req.amplitude, r) for r in range(repetitions)],
            )
            for req in batch
        ]

    run_searches([cell], fly)
    return cell.result(), rounds


def test_monotone_step_gives_the_exact_bracket_in_fewer_runs_than_the_grid() -> None:
    cell, rounds = search(step((3.3, Outcome.degraded)), lower=0.0, upper=10.0, tolerance=0.5)
    b = cell.boundaries[0]
    assert b.status == "found" and b.direction == "increasing"
    # 0, 10, then halvings: 5 (crossed), 2.5, 3.75 (crossed), 3.125, 3.4375 (crossed)
    assert [p.amplitude for p in cell.probes] == [0.0, 10.0, 5.0, 2.5, 3.75, 3.125, 3.4375]
    assert rounds == [[0.0, 10.0], [5.0], [2.5], [3.75], [3.125], [3.4375]]
    assert (b.bracket_low, b.bracket_high) == (3.125, 3.4375)
    assert b.bracket_low is not None and b.bracket_high is not None
    assert b.bracket_low <= 3.3 < b.bracket_high and b.bracket_high - b.bracket_low <= 0.5
    assert b.estimate == pytest.approx((3.125 + 3.4375) / 2)
    assert len(cell.probes) == probes_needed(0.0, 10.0, 0.5) == 7
    assert cell.grid_points == grid_points(0.0, 10.0, 0.5) == 21
    assert cell.runs == 7 * 3 < cell.grid_runs == 21 * 3
    assert not b.contradictions
    # the per-probe shares agree with the step: every run crossed at and above 3.3
    assert all((s.k == s.n == 3) == (s.amplitude >= 3.3) for s in b.shares)
    assert all(s.low95 <= s.k / s.n <= s.high95 for s in b.shares)


def test_a_lower_gain_is_worse_direction_decreasing() -> None:
    # like servo.damage: the surface gain falls, the outcome worsens below 0.15
    def worse_below(a: float, r: int) -> Outcome:
        return Outcome.mission_failed if a < 0.15 else Outcome.nominal

    cell, _ = search(worse_below, lower=0.0, upper=1.0, tolerance=0.05, boundaries=["mission_failed"])
    b = cell.boundaries[0]
    assert b.status == "found" and b.direction == "decreasing"
    assert b.bracket_low is not None and b.bracket_high is not None
    assert b.bracket_low < 0.15 <= b.bracket_high and b.bracket_high - b.bracket_low <= 0.05
    assert len(cell.probes) == probes_needed(0.0, 1.0, 0.05) == 7 < cell.grid_points == 21


def test_two_boundaries_share_their_probes() -> None:
    response = step((2.2, Outcome.degraded), (6.6, Outcome.mission_failed))
    cell, _ = search(response, lower=0.0, upper=10.0, tolerance=0.5, boundaries=["degraded", "mission_failed"])
    deg, fail = cell.boundaries
    assert deg.status == fail.status == "found"
    assert deg.bracket_low <= 2.2 < deg.bracket_high and fail.bracket_low <= 6.6 < fail.bracket_high  # type: ignore[operator]
    assert deg.probes == fail.probes == 7
    assert len(cell.probes) < deg.probes + fail.probes  # 0, 10 and 5 flown once for both
    assert len({p.amplitude for p in cell.probes}) == len(cell.probes)


def test_not_crossed_and_crossed_throughout_are_reported_as_such_not_as_numbers() -> None:
    never, _ = search(step((50.0, Outcome.degraded)), lower=0.0, upper=10.0, tolerance=1.0)
    b = never.boundaries[0]
    assert b.status == "not_crossed" and b.estimate is None and b.bracket_low is None and b.direction is None
    assert "not bracketed in [0, 10] u: neither end" in b.message
    assert len(never.probes) == 2  # the two ends tell it
    always, _ = search(step((-1.0, Outcome.lost_control)), lower=0.0, upper=10.0, tolerance=1.0)
    assert always.boundaries[0].status == "crossed_throughout" and always.boundaries[0].estimate is None


def test_a_non_monotone_response_is_flagged_by_the_probes_that_contradict() -> None:
    # mission failed between 3 and 6, only degraded beyond: worse in the middle (like a GPS offset too big to trust)
    def bump(a: float, r: int) -> Outcome:
        if 3.0 <= a < 6.0:
            return Outcome.mission_failed
        return Outcome.degraded if a >= 6.0 else Outcome.nominal

    cell, _ = search(bump, lower=0.0, upper=10.0, tolerance=0.5, boundaries=["degraded", "mission_failed"])
    deg, fail = cell.boundaries
    assert deg.status == "found" and deg.bracket_low <= 3.0 < deg.bracket_high  # type: ignore[operator]
    assert fail.status == "not_crossed"  # both ends below mission_failed ...
    assert fail.contradictions and all(3.0 <= a < 6.0 for a in fail.contradictions)  # ... but not in between
    assert "non-monotone" in fail.message


def test_the_fraction_of_repetitions_sets_the_crossing() -> None:
    # repetition r degrades from 3.0 + 0.2 r: with 4 repetitions half have crossed from 3.2, all from 3.6
    def spread(a: float, r: int) -> Outcome:
        return Outcome.degraded if a >= 3.0 + 0.2 * r else Outcome.nominal

    half, _ = search(spread, repetitions=4, lower=0.0, upper=8.0, tolerance=0.01, fraction=0.5)
    every, _ = search(spread, repetitions=4, lower=0.0, upper=8.0, tolerance=0.01, fraction=1.0)
    h, e = half.boundaries[0], every.boundaries[0]
    assert h.bracket_low <= 3.2 < h.bracket_high  # type: ignore[operator]
    assert e.bracket_low <= 3.6 < e.bracket_high  # type: ignore[operator]
    assert crossed([Outcome.degraded, Outcome.nominal, Outcome.error], "degraded", 0.5) == (1, 2, True)
    assert crossed([Outcome.error], "degraded", 0.5) == (0, 0, None)


def test_a_probe_with_no_judged_run_stops_the_search_with_an_error() -> None:
    def broken(a: float, r: int) -> Outcome:
        return Outcome.error if a == 5.0 else step((3.0, Outcome.degraded))(a, r)

    cell, _ = search(broken, lower=0.0, upper=10.0, tolerance=0.5)
    b = cell.boundaries[0]
    assert b.status == "error" and b.estimate is not None  # the bracket so far is kept, the status says it is not final
    assert "no run at 5 u was judged" in b.message


def test_same_spec_same_probes_same_answer() -> None:
    response = step((1.7, Outcome.degraded), (4.1, Outcome.lost_control))
    kw: dict[str, Any] = {"lower": 0.0, "upper": 8.0, "tolerance": 0.1, "boundaries": ["degraded", "lost_control"]}
    a, ra = search(response, **kw)
    b, rb = search(response, **kw)
    assert ra == rb and a.model_dump() == b.model_dump()


# --------------------------------------------------------------------------------------- validation


def _spec(**critical: Any) -> dict[str, Any]:
    line: dict[str, Any] = {"id": "imu.bias", "channels": ["x"], "params": {"signal": "attitude"}}
    line["critical"] = {"param": "bias_x", "lower": 0.0, "upper": 16.0, "tolerance": 0.5, **critical}
    return {"name": "c", "mission": "short", "phases": ["level", "glide"], "repetitions": 3, "faults": [line]}


@pytest.mark.parametrize(
    ("change", "field", "text"),
    [
        ({"upper": -1.0}, "faults[0].critical.upper", "must be above lower"),
        ({"tolerance": 0.0}, "faults[0].critical.tolerance", "greater than 0"),
        ({"tolerance": 20.0}, "faults[0].critical.tolerance", "below upper - lower"),
        ({"tolerance": 1e-9}, "faults[0].critical.tolerance", "more than max_probes (16)"),
        ({"max_probes": 65}, "faults[0].critical.max_probes", "less than or equal to 64"),
        ({"fraction": 0.0}, "faults[0].critical.fraction", "greater than 0"),
        ({"fraction": 1.5}, "faults[0].critical.fraction", "less than or equal to 1"),
        ({"boundaries": ["nominal"]}, "faults[0].critical.boundaries[0]", "degraded"),
        ({"boundaries": ["degraded", "degraded"]}, "faults[0].critical.boundaries", "each class once"),
        ({"param": "gain"}, "faults[0].critical.param", "is not a parameter of imu.bias"),
        ({"lower": -500.0}, "faults[0].critical.lower", "-500"),
        ({"upper": 500.0}, "faults[0].critical.upper", "500"),
        ({"lower": float("nan")}, "faults[0].critical.lower", "finite"),
        ({"speed": 1.0}, "faults[0].critical.speed", "unknown field"),
    ],
)
def test_a_bad_search_is_refused_naming_the_field(change: dict[str, Any], field: str, text: str) -> None:
    with pytest.raises(SpecError) as ei:
        campaign_from_data(json.loads(json.dumps(_spec(**change))))
    assert ei.value.field == field and text in ei.value.message, ei.value.line()


def test_a_search_cannot_be_combined_with_what_it_replaces() -> None:
    swept = _spec()
    swept["faults"][0]["sweep"] = {"bias_y": [1.0, 2.0]}
    fixed = _spec()
    fixed["faults"][0]["params"]["bias_x"] = 2.0
    random = _spec()
    random["faults"][0] = {"random_of": ["imu.bias"], "critical": random["faults"][0]["critical"]}
    for data, text in ((swept, "either sweeps or searches"), (fixed, "bias_x is searched"), (random, "give id")):
        with pytest.raises(SpecError) as ei:
            campaign_from_data(data)
        assert ei.value.field == "faults[0].critical" and text in ei.value.message, ei.value.line()
    counted = _spec(param="satellites", lower=0.0, upper=20.0, tolerance=1.0)
    counted["faults"][0] = {"id": "gps.weak_signal", "critical": counted["faults"][0]["critical"]}
    with pytest.raises(SpecError) as ei:
        campaign_from_data(counted)
    assert ei.value.field == "faults[0].critical.param" and "not a continuous parameter" in ei.value.message
    no_baselines = {**_spec(), "baselines": False}
    with pytest.raises(SpecError) as ei:
        campaign_from_data(no_baselines)
    assert ei.value.field == "baselines"


def test_the_run_count_bounds_a_search_before_anything_flies() -> None:
    spec = campaign_from_data(_spec(boundaries=["degraded", "mission_failed"], max_probes=8))
    # 3 repetitions x (baseline + 2 phases x (2 shared ends + 2 boundaries x 6 halvings))
    assert count_runs(spec) == 3 * (1 + 2 * (2 + 2 * 6))
    with pytest.raises(SpecError) as ei:
        campaign_from_data(_spec(max_probes=64), max_runs=100)
    assert ei.value.field == "faults[0].critical.max_probes"


def test_probe_counts_and_grid_sizes() -> None:
    assert probes_needed(0.0, 1.0, 0.25) == 4 and grid_points(0.0, 1.0, 0.25) == 5
    assert probes_needed(0.0, 1.0, 0.3) == 4 and grid_points(0.0, 1.0, 0.3) == 5  # 4 spans of 0.25 cover it
    for lo, hi, tol in ((0.0, 16.0, 0.5), (0.0, 1.0, 0.05), (0.0, 0.0008, 0.00002)):
        assert probes_needed(lo, hi, tol) == 2 + math.ceil(math.log2((hi - lo) / tol))
        assert probes_needed(lo, hi, tol) < grid_points(lo, hi, tol)
    assert OUTCOME_SEVERITY[Outcome.degraded] < OUTCOME_SEVERITY[Outcome.mission_failed]


# --------------------------------------------------------------------------------------- through the runner


@pytest.fixture
def fake_flights(monkeypatch: pytest.MonkeyPatch) -> list[tuple[str, str | None]]:
    """Threads and a fake flight whose class is a step of the searched amplitude (different per phase)."""
    import threading
    from concurrent.futures import ThreadPoolExecutor

    import numpy as np

    from sim_worker import pipeline
    from sim_worker.campaign import runner
    from sim_worker.engine.result import RunResult
    from sim_worker.specs.results import EndReason, Metrics

    judged: list[tuple[str, str | None]] = []
    lock = threading.Lock()
    edges = {"level": (2.2, 6.6), "glide": (1.1, 3.3)}

    def fake_flight(spec: Any) -> RunResult:
        t = np.arange(0.0, 5.0, 0.02)
        cols = {"t_s": t, "alt_m": np.full_like(t, 100.0), "mode": np.zeros(t.size, np.int8)}
        return RunResult(spec=spec, columns=cols, events=[], end_reason=EndReason.impact)

    def fake_assess(*, run: Any, baseline: Any, mission: Any) -> tuple[Outcome, Metrics]:
        with lock:
            judged.append((run.spec.id, baseline.spec.id if baseline is not None else None))
        if not run.spec.faults:
            return Outcome.nominal, Metrics()
        fault = run.spec.faults[0]
        if fault.id == "servo.stuck":
            return Outcome.lost_control, Metrics()
        degraded, failed = edges[fault.onset_phase.value]
        a = float(fault.params["bias_x"]) + 0.05 * (run.spec.seed % 3)  # the repetitions differ a little
        cls = Outcome.mission_failed if a >= failed else Outcome.degraded if a >= degraded else Outcome.nominal
        return cls, Metrics()

    monkeypatch.setattr(pipeline, "run_flight", fake_flight)
    monkeypatch.setattr(pipeline, "assess_run", fake_assess)
    monkeypatch.setattr(runner, "_make_pool", lambda n: ThreadPoolExecutor(max_workers=n))
    return judged


def test_the_search_through_the_runner_is_the_same_on_one_and_two_workers(
    fake_flights: list[tuple[str, str | None]], tmp_path: Path
) -> None:
    from sim_worker.campaign.expand import repetition_seed
    from sim_worker.campaign.runner import run_campaign
    from sim_worker.specs.critical import CriticalReport

    data = _spec(lower=0.0, upper=8.0, tolerance=0.25, boundaries=["degraded", "mission_failed"])
    data["repetitions"] = 2
    data["faults"].append({"id": "servo.stuck"})  # an ordinary line beside the search
    spec = campaign_from_data(data)
    one = run_campaign(spec=spec, out_dir=tmp_path / "one", workers=1, progress=False)
    judged = dict(fake_flights)
    two = run_campaign(spec=spec, out_dir=tmp_path / "two", workers=2, progress=False)
    assert one.critical is not None and one.critical == two.critical
    assert [r.id for r in one.runs] == [r.id for r in two.runs]
    assert [r.outcome for r in one.runs] == [r.outcome for r in two.runs]

    report = CriticalReport.model_validate(json.loads((tmp_path / "one" / "critical.json").read_text()))
    summary = json.loads((tmp_path / "one" / "summary.json").read_text())
    assert summary["critical"] == report.model_dump(mode="json") == one.critical
    probes = [r for r in one.runs if r.fault is not None and r.fault["id"] == "imu.bias"]
    assert len(probes) == report.runs == sum(len(c.probes) * 2 for c in report.cells)
    assert report.baseline_runs == 2 and report.total_runs == report.runs + 2
    assert report.grid_runs == 2 * 2 * 33 and report.runs < report.grid_runs
    # every probe, in every round, judged against its repetition's baseline (flown before the first round)
    for r in probes:
        assert judged[r.id] == f"baseline-r{r.repetition}"
        assert r.fault is not None and r.id.endswith(f"-c{r.fault['probe']:02d}")
    by_cell = {c.phase: c for c in report.cells}
    # repetition r crosses at edge - shift_r; with half of the two needed, the earlier one decides
    shift = max(0.05 * (repetition_seed(spec.seed, r) % 3) for r in range(2))
    for phase, (degraded, failed) in {"level": (2.2, 6.6), "glide": (1.1, 3.3)}.items():
        deg, fail = by_cell[phase].boundaries
        assert deg.bracket_low <= degraded - shift < deg.bracket_high  # type: ignore[operator]
        assert fail.bracket_low <= failed - shift < fail.bracket_high  # type: ignore[operator]
        assert deg.bracket_high - deg.bracket_low <= 0.25  # type: ignore[operator]
    stuck = [r for r in one.runs if r.fault is not None and r.fault["id"] == "servo.stuck"]
    assert len(stuck) == 4 and all(r.outcome is Outcome.lost_control for r in stuck)


def _uavsim(*args: str) -> subprocess.CompletedProcess[str]:
    root = Path(__file__).resolve().parents[1]
    env = {**os.environ, "PYTHONPATH": str(root), "COLUMNS": "200", "NO_COLOR": "1"}
    cmd = [sys.executable, "-m", "sim_worker.cli", *args]
    return subprocess.run(cmd, cwd=root, env=env, capture_output=True, text=True, timeout=600)


# Metres per degree of latitude on WGS84 at latitude phi (the meridian arc series).
def _m_per_deg_lat(phi_deg: float) -> float:
    phi = math.radians(phi_deg)
    return 111132.92 - 559.82 * math.cos(2 * phi) + 1.175 * math.cos(4 * phi)


def test_a_flown_search_brackets_the_spoofing_offset_that_moves_the_impact_out_of_the_strike_radius(
    tmp_path: Path,
) -> None:
    """A GPS jump north the flight computer does not reject moves the impact point north by the jump: the
    mission fails once the jump exceeds the strike radius (give or take the baseline's own miss)."""
    from sim_worker.specs.mission import BUILTIN_MISSIONS
    from sim_worker.specs.results import RunSummary

    data = {
        "name": "flown-critical",
        "mission": "short",
        "seed": 3,
        "phases": ["level"],
        "onset_offset_s": 5.0,
        "faults": [
            {
                "id": "gps.spoofing",
                "params": {"lon_offset_deg": 0.0},
                "critical": {
                    "param": "lat_offset_deg", "lower": 0.0, "upper": 0.0008, "tolerance": 0.0002,
                    "boundaries": ["mission_failed"],
                },
            }
        ],
    }  # fmt: skip
    spec_file = tmp_path / "flown.json"
    spec_file.write_text(json.dumps(data))
    out = tmp_path / "out"
    proc = _uavsim("campaign", "run", str(spec_file), "--out", str(out), "--workers", "1", "--quiet")
    assert proc.returncode == 0, proc.stderr
    assert "critical search: 5 runs (4 probe runs + 1 baselines); the grids of the same resolution: 6" in proc.stdout
    summary = json.loads((out / "summary.json").read_text())
    critical = json.loads((out / "critical.json").read_text())
    assert summary["critical"] == critical
    cell = critical["cells"][0]
    b = cell["boundaries"][0]
    assert b["status"] == "found" and b["direction"] == "increasing"
    assert len(cell["probes"]) == probes_needed(0.0, 0.0008, 0.0002) == 4 < cell["grid_points"] == 5
    lo, hi = b["bracket_low"], b["bracket_high"]
    assert hi - lo <= 0.0002 * (1 + 1e-9)
    runs = [RunSummary.model_validate(r) for r in summary["runs"]]
    rows = {r.id: r for r in runs}
    assert all(r.outcome is not Outcome.error for r in runs), [r.error for r in runs]
    # the bracket agrees with every flown probe's outcome
    for p in cell["probes"]:
        failed = [rows[i].outcome is Outcome.mission_failed for i in p["run_ids"]]
        if p["amplitude"] >= hi:
            assert all(failed), p
        if p["amplitude"] <= lo:
            assert not any(failed), p
    # and with the geometry: undetected jumps shift the impact by the jump
    m_per_deg = _m_per_deg_lat(BUILTIN_MISSIONS["short"].launch_lat_deg)
    base_miss = rows["baseline-r0"].metrics.miss_distance_m
    assert base_miss is not None
    for p in cell["probes"]:
        r = rows[p["run_ids"][0]]
        if r.metrics.detection_time_s is None:
            assert r.metrics.miss_distance_m == pytest.approx(p["amplitude"] * m_per_deg, abs=base_miss + 1.0)
    radius = BUILTIN_MISSIONS["short"].strike_radius_m
    assert lo <= (radius + base_miss) / m_per_deg and (radius - base_miss) / m_per_deg <= hi
    # the campaign report of the folder carries the result
    proc = _uavsim("campaign", "report", str(out), "--out", str(tmp_path / "r.html"))
    assert proc.returncode == 0, proc.stderr
    html = (tmp_path / "r.html").read_text()
    assert "<h2>Critical amplitudes</h2>" in html and f"<td>{lo:.6g}–{hi:.6g}</td>" in html


# --------------------------------------------------------------------------------------- example, report, CLI


def test_the_example_searches_the_three_faults_in_level_and_glide_in_their_units() -> None:
    from sim_worker.campaign.critical_runs import search_cells
    from sim_worker.campaign.expand import expand_campaign
    from sim_worker.campaign.load import load_campaign

    spec = load_campaign(Path(__file__).resolve().parents[1] / "examples" / "critical.yaml")
    cells = search_cells(spec)
    got = {(c.fault, c.spec.param, c.unit, c.phase, tuple(c.channels)) for c in cells}
    surfaces = ("front_left_aileron", "front_right_aileron", "left_ruddervator", "right_ruddervator")
    want = {
        *{("imu.bias", "bias_x", "deg", p, ("x",)) for p in ("level", "glide")},
        *{("servo.damage", "gain", "1", p, surfaces) for p in ("level", "glide")},
        *{("gps.spoofing", "lat_offset_deg", "deg", p, ("lat", "lon")) for p in ("level", "glide")},
    }
    assert got == want
    assert [p.id for p in expand_campaign(spec)] == ["baseline-r0", "baseline-r1", "baseline-r2"]  # probes: later
    for c in cells:
        s = c.spec
        assert probes_needed(s.lower, s.upper, s.tolerance) < grid_points(s.lower, s.upper, s.tolerance)


def _report_of(response: Response, **kw: Any) -> dict[str, Any]:
    from sim_worker.campaign.critical_runs import critical_report

    spec = CriticalSearch.model_validate({"param": "bias_x", **kw})
    cell = CellSearch(spec, line=0, fault="imu.bias", channels=["x"], unit="deg", phase="glide", repetitions=2)

    def fly(batch: list[ProbeRequest]) -> list[ProbeRuns]:
        return [ProbeRuns(run_ids=["a", "b"], outcomes=[response(q.amplitude, r) for r in range(2)]) for q in batch]

    run_searches([cell], fly)
    return critical_report([cell], baseline_runs=2).model_dump(mode="json")


def test_the_report_shows_brackets_statuses_and_the_grid_comparison(tmp_path: Path) -> None:
    import csv

    from sim_worker.campaign.statistics import campaign_statistics
    from sim_worker.reports.campaign import critical_table, render_html, render_pdf, write_csv

    def bump(a: float, r: int) -> Outcome:
        return Outcome.mission_failed if 3.0 <= a < 6.0 else Outcome.degraded if a >= 6.0 else Outcome.nominal

    crit = _report_of(bump, lower=0.0, upper=10.0, tolerance=0.5, boundaries=["degraded", "mission_failed"])
    head, body = critical_table(crit)
    assert body[0][head.index("status")] == "found" and body[0][head.index("critical")] != "–"
    assert body[1][head.index("status")] == "not_crossed (non-monotone)" and body[1][head.index("critical")] == "–"
    assert body[0][head.index("grid runs")] == str(21 * 2) and int(body[0][head.index("runs")]) < 21 * 2
    st = campaign_statistics([])
    html = render_html(st, title="t", meta=[], scores=None, critical=crit)
    assert "<h2>Critical amplitudes</h2>" in html and "Critical-amplitude probes" in html
    assert f"= {crit['total_runs']} runs" in html and f"= {crit['grid_total_runs']} (" in html
    assert "Critical amplitudes" not in render_html(st, title="t", meta=[], scores=None)
    pdf = render_pdf(st, title="t", meta=[], scores=None, critical=crit)
    plain = render_pdf(st, title="t", meta=[], scores=None)
    pages = (
        pdf.count(b"/Type /Page\n") + pdf.count(b"/Type /Page "),
        plain.count(b"/Type /Page\n") + plain.count(b"/Type /Page "),
    )
    assert pdf.startswith(b"%PDF") and pages[0] >= pages[1] + 2  # the table page and the probe figure
    paths = write_csv(st, tmp_path, crit)
    rows = list(csv.DictReader((tmp_path / "critical.csv").open()))
    assert tmp_path / "critical.csv" in paths and len(rows) == 2
    assert rows[0]["status"] == "found" and float(rows[0]["bracket_low"]) <= 3.0 < float(rows[0]["bracket_high"])
    assert rows[1]["estimate"] == "" and rows[1]["contradictions"]


def test_cli_validate_expand_and_a_bad_search(tmp_path: Path) -> None:
    uavsim = _uavsim
    spec = campaign_from_data(json.loads(json.dumps(_load_example())))
    proc = uavsim("campaign", "validate", "examples/critical.yaml")
    assert (
        proc.returncode == 0 and proc.stdout.strip() == f"ok: examples/critical.yaml: at most {count_runs(spec)} runs"
    )
    proc = uavsim("campaign", "expand", "examples/critical.yaml")
    assert proc.returncode == 0 and "critical-amplitude search on line(s) 0, 1, 2" in proc.stdout
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(_spec(tolerance=1e-9)))
    proc = uavsim("campaign", "run", str(bad), "--out", str(tmp_path / "out"))
    assert proc.returncode == 2 and not (tmp_path / "out").exists()
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {bad}: faults[0].critical.tolerance: bracketing 16 to")


def _load_example() -> dict[str, Any]:
    import yaml

    return dict(yaml.safe_load((Path(__file__).resolve().parents[1] / "examples" / "critical.yaml").read_text()))


def test_a_bench_refuses_a_search_rather_than_skip_it(tmp_path: Path) -> None:
    from sim_worker.hil.bench import run_bench_campaign

    spec = campaign_from_data(_spec())
    with pytest.raises(ValueError, match=r"faults\[0\]\.critical: a critical-amplitude search is flown by"):
        run_bench_campaign(spec, None, out_dir=tmp_path)  # type: ignore[arg-type]  # refused before the bench
    assert not any(tmp_path.iterdir())
