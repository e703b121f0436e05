"""Turbulence, discrete gusts and per-repetition weather: seeded, physical, shared by a repetition's runs."""

import math

import numpy as np
import pytest

from sim_worker.campaign.expand import expand_campaign
from sim_worker.engine.plant import turbulence_seed
from sim_worker.engine.run import run_flight
from sim_worker.specs.campaign import CampaignSpec
from sim_worker.specs.mission import GustSpec, MissionSpec
from sim_worker.specs.run import RunSpec

# A short climb-and-level mission: 60 s is enough to see the air move the aircraft.
MISSION = MissionSpec(name="air", target_north_m=6000.0, cruise_alt_agl_m=150.0, max_duration_s=60.0)


def _fly(*, seed: int = 1, **mission: object) -> dict[str, np.ndarray]:
    return run_flight(RunSpec(mission=MISSION.model_copy(update=mission), seed=seed)).columns


@pytest.fixture(scope="module")
def calm() -> dict[str, np.ndarray]:
    return _fly()


@pytest.fixture(scope="module")
def moderate() -> dict[str, np.ndarray]:
    return _fly(turbulence="moderate")


def _level(c: dict[str, np.ndarray]) -> slice:
    return slice(int(np.argmax(c["t_s"] >= 30.0)), None)


def test_turbulence_is_a_function_of_the_seed(moderate: dict[str, np.ndarray]) -> None:
    again = _fly(turbulence="moderate")
    assert all(np.array_equal(moderate[k], again[k], equal_nan=True) for k in moderate)
    other = _fly(seed=2, turbulence="moderate")
    assert not np.array_equal(moderate["p_radps"], other["p_radps"])
    # the turbulence stream is its own: not the seed itself, stable across calls
    assert turbulence_seed(1) == turbulence_seed(1) != turbulence_seed(2)


def test_turbulence_shakes_the_aircraft_more_with_its_level(
    calm: dict[str, np.ndarray], moderate: dict[str, np.ndarray]
) -> None:
    severe = _fly(turbulence="severe")
    spread = [float(np.std(c["p_radps"][_level(c)])) for c in (calm, moderate, severe)]
    assert spread[0] < spread[1] < spread[2], spread
    # the air moves: airspeed (air-relative) wanders more than in calm air
    assert np.std(np.diff(moderate["airspeed_mps"])) > 1.5 * np.std(np.diff(calm["airspeed_mps"]))


def test_a_discrete_gust_pushes_at_its_time(calm: dict[str, np.ndarray]) -> None:
    # a 6 m/s updraft from t = 40 s (1 s rise, 2 s hold, 1 s decay)
    gusty = _fly(gusts=[GustSpec(start_s=40.0, down_mps=-6.0)])
    t = gusty["t_s"]
    before = t < 40.0
    assert np.array_equal(gusty["alt_m"][before], calm["alt_m"][before[: calm["alt_m"].size]])
    during = (t >= 40.5) & (t < 43.0)
    # an updraft lifts the aircraft relative to the calm flight and raises the angle of attack
    assert np.max(gusty["alt_m"][during] - calm["alt_m"][during]) > 1.0
    assert np.max(gusty["alpha_rad"][during] - calm["alpha_rad"][during]) > math.radians(0.5)


def test_weather_is_drawn_per_repetition_and_shared_by_its_runs() -> None:
    spec = CampaignSpec.model_validate(
        {
            "name": "weather",
            "mission": "short",
            "repetitions": 4,
            "weather": {
                "wind_speed_mps": {"min": 3.0, "max": 8.0},
                "wind_from_deg": {"min": 0.0, "max": 360.0},
                "turbulence": ["light", "moderate"],
            },
            "faults": [{"id": "servo.stuck"}],
        }
    )
    plan = expand_campaign(spec)
    by_rep: dict[int, set[tuple[float, float, str]]] = {}
    for p in plan:
        m = p.run.mission
        by_rep.setdefault(p.repetition, set()).add((m.wind_north_mps, m.wind_east_mps, m.turbulence))
        assert 3.0 - 1e-6 <= math.hypot(m.wind_north_mps, m.wind_east_mps) <= 8.0 + 1e-6
    assert all(len(v) == 1 for v in by_rep.values())  # baseline and fault runs of a repetition share it
    assert len({next(iter(v)) for v in by_rep.values()}) == 4  # repetitions differ
    assert expand_campaign(spec) == plan  # and the draw is a function of the spec


def test_wind_from_the_north_blows_south() -> None:
    spec = CampaignSpec.model_validate(
        {"name": "w", "weather": {"wind_speed_mps": 5.0, "wind_from_deg": 0.0}, "faults": []}
    )
    m = expand_campaign(spec)[0].run.mission
    assert m.wind_north_mps == pytest.approx(-5.0) and m.wind_east_mps == pytest.approx(0.0, abs=1e-9)
