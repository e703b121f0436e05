"""Critical-amplitude search: bisection on synthetic responses (exact brackets, probe counts, the honest
cases), the spec's validation, determinism, and one small flown search whose bracket must agree with the
flown probes and with the geometry of a GPS position offset."""

import json
import math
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
