"""The damage effect (docs/analysis.md "Damage effect"): each figure computed as its definition says, limits
applied as docs/aircraft.md §8 gives them, and real faults that hurt the platform show it."""

import dataclasses
import math

import numpy as np
import pytest
from support.flights import fly

from sim_worker.analysis import damage as D
from sim_worker.analysis.assess import assess_run, fault_onset_s
from sim_worker.engine.result import RunResult
from sim_worker.engine.run import run_flight
from sim_worker.pipeline import run_pipeline
from sim_worker.specs.mission import BUILTIN_MISSIONS
from sim_worker.specs.run import RunSpec
from sim_worker.units import G0_MPS2, isa_density_kgpm3_array


@pytest.fixture(scope="module")
def baseline() -> RunResult:
    return run_flight(RunSpec(mission=BUILTIN_MISSIONS["short"], seed=5))


def _edited(run: RunResult, **cols: np.ndarray) -> RunResult:
    columns = {k: v.copy() for k, v in run.columns.items()}
    columns.update(cols)
    return dataclasses.replace(run, columns=columns)


def test_figures_follow_their_definitions_on_a_doctored_flight(baseline: RunResult) -> None:
    c = baseline.columns
    n = c["t_s"].size
    dt = float(c["t_s"][1] - c["t_s"][0])
    k = n // 2
    az = c["az_mps2"].copy()
    az[k : k + 10] = -4.5 * G0_MPS2  # 10 samples at 4.5 g
    az[k + 20] = 2.0 * G0_MPS2  # one sample at -2 g
    v = c["airspeed_mps"].copy()
    v[k : k + 50] = 60.0  # 50 samples above V_NE
    pos = c["pos_left_ruddervator_rad"].copy()
    pos[k : k + 30] = -0.436  # 30 samples on the stop
    alpha = c["alpha_rad"].copy()
    alpha[k : k + 40] = math.radians(15.0)  # 40 samples past CLmax, in the air
    run = _edited(baseline, az_mps2=az, airspeed_mps=v, pos_left_ruddervator_rad=pos, alpha_rad=alpha)
    _, metrics = assess_run(run=run, baseline=None, mission=run.spec.mission)
    eff = D.damage_effect(run=run, baseline=None, metrics=metrics, onset_s=None)
    p = eff.platform
    assert p.peak_load_factor_g == pytest.approx(4.5)
    assert p.min_load_factor_g == pytest.approx(-2.0)
    assert p.overspeed_time_s == pytest.approx(50 * dt)
    assert p.peak_airspeed_mps == pytest.approx(60.0)
    assert p.surface_saturation_time_s == pytest.approx(30 * dt)
    assert p.stall_time_s == pytest.approx(40 * dt)
    rho = isa_density_kgpm3_array(c["alt_m"][k : k + 50])
    assert p.peak_dynamic_pressure_pa == pytest.approx(float(np.max(0.5 * rho * 60.0**2)))
    exceeded = {lim.name for lim in eff.limits if lim.exceeded}
    every = {"load factor, positive", "load factor, negative", "dynamic pressure", "airspeed", "time stalled"}
    assert exceeded == every
    # the undoctored flight is within every limit
    _, m0 = assess_run(run=baseline, baseline=None, mission=baseline.spec.mission)
    clean = D.damage_effect(run=baseline, baseline=None, metrics=m0, onset_s=None)
    assert not [lim.name for lim in clean.limits if lim.exceeded]
    assert 0.9 < clean.platform.peak_load_factor_g < D.LOAD_FACTOR_MAX_G
    assert clean.platform.impact_speed_mps is not None and clean.platform.impact_flight_path_rad is not None
    assert clean.platform.impact_flight_path_rad < 0.0  # it comes down
    vn, ve, vd = (c[f"{x}_mps"][-1] for x in ("vn", "ve", "vd"))
    assert clean.platform.impact_speed_mps == pytest.approx(math.sqrt(vn * vn + ve * ve + vd * vd))
    soc = c["battery_soc_norm"]
    assert clean.platform.battery_used_norm == pytest.approx(soc[0] - soc[-1]) and clean.platform.battery_used_norm > 0


def test_reachability_is_the_glide_range_against_the_distance_left() -> None:
    """After a fault the mission asks: can it still glide to the target? Height x L/D against the distance."""
    run = fly("gps.spoofing", phase="level", offset_s=10.0)
    base = fly(None)
    onset = fault_onset_s(run)
    assert onset is not None
    _, metrics = assess_run(run=run, baseline=base, mission=run.spec.mission)
    eff = D.damage_effect(run=run, baseline=base, metrics=metrics, onset_s=onset)
    m = eff.mission
    c = run.columns
    k = int(np.searchsorted(c["t_s"], onset))
    assert m.assessed_at == "onset" and m.assessed_at_s == pytest.approx(c["t_s"][k])
    assert m.glide_range_m == pytest.approx(c["alt_agl_m"][k] * D.BEST_GLIDE_RATIO)
    mission = run.spec.mission
    dist = math.hypot(mission.target_north_m - c["north_m"][k], mission.target_east_m - c["east_m"][k])
    assert m.target_distance_m == pytest.approx(dist)
    assert m.target_reachable == (m.glide_range_m >= dist - mission.strike_radius_m)
    assert m.time_to_impact_s == pytest.approx(run.end_time_s - onset)
    assert m.target_reached == (metrics.impact and metrics.miss_distance_m <= mission.strike_radius_m)
    assert eff.baseline_platform is not None  # the same stretch of the fault-free flight, for comparison


def test_a_stuck_servo_takes_the_airframe_past_its_limits_and_the_baseline_stays_inside() -> None:
    """A surface stuck in level flight: the aircraft departs, dives past V_NE; its baseline never does."""
    base = fly(None)
    run = fly("servo.stuck", phase="level")
    onset = fault_onset_s(run)
    outcome, metrics = assess_run(run=run, baseline=base, mission=run.spec.mission)
    eff = D.damage_effect(run=run, baseline=base, metrics=metrics, onset_s=onset)
    assert outcome == "lost_control"
    assert eff.baseline_platform is not None
    exceeded = {lim.name for lim in eff.limits if lim.exceeded}
    assert {"airspeed", "dynamic pressure"} <= exceeded
    assert eff.platform.overspeed_time_s > 0.0 and eff.baseline_platform.overspeed_time_s == 0.0
    assert eff.baseline_platform.peak_airspeed_mps < D.V_NE_MPS < eff.platform.peak_airspeed_mps
    assert eff.platform.peak_load_factor_g > eff.baseline_platform.peak_load_factor_g


def test_the_pipeline_puts_the_damage_effect_beside_the_judgement() -> None:
    rec = run_pipeline(RunSpec(mission=BUILTIN_MISSIONS["short"], seed=5))
    assert rec.analysis is not None and rec.analysis.error is None
    assert rec.analysis.damage is not None and rec.analysis.diagnosis is not None
    assert rec.analysis.damage.mission.target_reached == (rec.outcome == "nominal")
