"""The scoring rules of `uavsim diagnose evaluate` as pure functions (docs/diagnosis.md §5): the service scores
its stored judgements with these same functions, so their rules are pinned here on hand-made judgements."""

import numpy as np

from sim_worker.diagnosis.evaluate import aggregate, baseline_case, fault_case, impact_truth
from sim_worker.specs.diagnosis import Diagnosis, Prediction

STUCK = {"id": "servo.stuck", "channels": ["left_ruddervator"]}
SPOOF = {"id": "gps.spoofing", "channels": []}


def judged(mode: str | None, t_s: float | None, channel: str | None = None, component: str = "servo") -> Diagnosis:
    if mode is None:
        return Diagnosis(detected=False)
    return Diagnosis(detected=True, detection_time_s=t_s, component=component, mode=mode, channel=channel)  # type: ignore[arg-type]


def test_cases_aggregate_into_the_campaign_figures() -> None:
    cases = [
        baseline_case(run_id="b1", judged=judged(None, None), flight_s=1800.0),
        baseline_case(run_id="b2", judged=judged("servo.loose", 30.0), flight_s=1800.0),  # a false alarm
        # right on all three counts, 0.5 s after the onset
        fault_case(
            run_id="f1",
            fault=STUCK,
            onset_s=10.0,
            judged=judged("servo.stuck", 10.5, "left_ruddervator"),
            signature_channels=["pos_left_ruddervator_rad"],
        ),
        # right component, wrong mode
        fault_case(
            run_id="f2",
            fault=STUCK,
            onset_s=10.0,
            judged=judged("servo.loose", 12.0, "left_ruddervator"),
            signature_channels=["pos_left_ruddervator_rad"],
        ),
        # "detected" before the onset: an early alarm, not a detection
        fault_case(
            run_id="f3",
            fault=STUCK,
            onset_s=10.0,
            judged=judged("servo.stuck", 4.0, "left_ruddervator"),
            signature_channels=["imu_q_radps"],
        ),
        # no signature: a miss on its own line, whatever was judged
        fault_case(run_id="f4", fault=SPOOF, onset_s=10.0, judged=judged(None, None), signature_channels=[]),
        # never active
        fault_case(run_id="f5", fault=SPOOF, onset_s=None, judged=judged(None, None), signature_channels=None),
    ]
    s = aggregate(cases, campaign="c", diagnoser="d")
    assert (s["runs"], s["fault_runs"], s["with_signature"], s["without_signature"]) == (7, 5, 3, 1)
    assert s["without_signature_runs"] == ["f4"] and s["fault_never_active"] == 1
    assert (s["false_alarms"], s["fault_free_hours"], s["early_alarms"]) == (1, 1.0, 1)
    assert s["detected"] == 2
    assert s["component_accuracy"] == 2 / 3 and s["mode_accuracy"] == 1 / 3 and s["channel_accuracy"] == 2 / 3
    assert s["detection_delay_s"]["p50"] == 1.25 and s["detection_delay_s"]["mean"] == 1.25
    assert s["confusion_mode"] == {"servo.stuck": {"servo.stuck": 2, "servo.loose": 1}}
    # both matrices show what was judged (the early alarm's judgement too; it is not counted as detected)
    assert s["confusion_component"] == {"servo": {"servo": 3}}
    assert s["per_mode"]["servo.stuck"]["recall"] == 1 / 3
    assert [e["id"] for e in s["errors"]] == ["f2", "f3"]


def test_an_unpaired_run_counts_as_having_a_signature() -> None:
    case = fault_case(run_id="u", fault=STUCK, onset_s=1.0, judged=judged(None, None), signature_channels=None)
    assert case["signature"] and case["signature_channels"] == ["unpaired"]


def test_the_impact_prediction_is_scored_against_the_distance_flown_after_the_onset() -> None:
    t = np.arange(0.0, 11.0)
    north, east = 100.0 * t, np.zeros_like(t)
    truth = impact_truth(t_s=t, north_m=north, east_m=east, onset_s=5.0, impacted=True)
    assert truth == (1000.0, 0.0, 500.0)
    assert impact_truth(t_s=t, north_m=north, east_m=east, onset_s=5.0, impacted=False) is None
    dx = judged("gps.spoofing", 5.5, component="gps")
    dx.prediction = Prediction(
        made_at_s=5.5,
        impact_time_s=10.0,
        impact_north_m=950.0,
        impact_east_m=0.0,
        miss_distance_m=0.0,
        target_reachable=False,
        glide_range_m=1.0,
    )
    case = fault_case(run_id="g", fault=SPOOF, onset_s=5.0, judged=dx, signature_channels=["gps_lat_deg"], impact=truth)
    assert case["impact_error_m"] == 50.0 and case["impact_error_frac"] == 0.1
