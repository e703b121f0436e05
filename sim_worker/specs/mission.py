"""Mission specification: launch, target and the altitudes/speeds of each phase (docs/domain.md §3)."""

from typing import Annotated, Literal

from pydantic import BaseModel, Field

from sim_worker.specs.common import MAX_DISTANCE_M, MAX_DURATION_S, SPEC_CONFIG

Distance = Annotated[float, Field(ge=-MAX_DISTANCE_M, le=MAX_DISTANCE_M)]

# Atmospheric turbulence levels (docs/aircraft.md, "Atmosphere"): MIL-F-8785C intensities flown by JSBSim's
# Dryden/Tustin model, seeded from the run seed.
Turbulence = Literal["none", "light", "moderate", "severe"]


class GustSpec(BaseModel):
    """A discrete '1 - cosine' gust in the local NED frame: ramps up, holds, ramps down."""

    model_config = SPEC_CONFIG
    start_s: Annotated[float, Field(ge=0.0, le=MAX_DURATION_S)] = Field(description="time the gust starts")
    rise_s: Annotated[float, Field(gt=0.0, le=60.0)] = 1.0
    hold_s: Annotated[float, Field(ge=0.0, le=600.0)] = 2.0
    decay_s: Annotated[float, Field(gt=0.0, le=60.0)] = 1.0
    north_mps: Annotated[float, Field(ge=-30.0, le=30.0)] = 0.0
    east_mps: Annotated[float, Field(ge=-30.0, le=30.0)] = 0.0
    down_mps: Annotated[float, Field(ge=-30.0, le=30.0)] = 0.0


class MissionSpec(BaseModel):
    """A mission is data. Positions are geodetic; the target may also be given in metres from launch."""

    model_config = SPEC_CONFIG
    name: Annotated[str, Field(max_length=100)] = "reference"
    launch_lat_deg: Annotated[float, Field(ge=-80.0, le=80.0)] = 47.0
    launch_lon_deg: Annotated[float, Field(ge=-180.0, le=180.0)] = 8.0
    ground_elev_m: Annotated[float, Field(ge=-400.0, le=5000.0)] = 0.0
    launch_heading_deg: Annotated[float, Field(ge=0.0, lt=360.0)] = 0.0
    launch_speed_mps: Annotated[float, Field(ge=15.0, le=60.0)] = 28.0
    launch_pitch_deg: Annotated[float, Field(ge=0.0, le=45.0)] = 15.0
    launch_alt_agl_m: Annotated[float, Field(ge=1.0, le=100.0)] = 3.0
    launch_duration_s: Annotated[float, Field(ge=0.5, le=20.0)] = 3.0
    target_north_m: Distance = 12000.0
    target_east_m: Distance = 0.0
    cruise_alt_agl_m: Annotated[float, Field(ge=30.0, le=3000.0)] = 400.0
    climb_speed_mps: Annotated[float, Field(ge=18.0, le=60.0)] = 32.0
    cruise_speed_mps: Annotated[float, Field(ge=18.0, le=60.0)] = 40.0
    glide_slope_deg: Annotated[float, Field(ge=1.0, le=30.0)] = 5.0
    glide_speed_mps: Annotated[float, Field(ge=18.0, le=60.0)] = 40.0
    terminal_alt_agl_m: Annotated[float, Field(ge=0.0, le=500.0)] = 40.0
    wind_north_mps: Annotated[float, Field(ge=-20.0, le=20.0)] = 0.0
    wind_east_mps: Annotated[float, Field(ge=-20.0, le=20.0)] = 0.0
    turbulence: Turbulence = "none"
    gusts: list[GustSpec] = Field(default_factory=list, max_length=32)
    max_duration_s: Annotated[float, Field(gt=0.0, le=MAX_DURATION_S)] = 600.0
    strike_radius_m: Annotated[float, Field(gt=0.0, le=10_000.0)] = Field(
        default=30.0, description="impact within this of the target: hit"
    )


REFERENCE_MISSION = MissionSpec()

BUILTIN_MISSIONS: dict[str, MissionSpec] = {
    "reference": REFERENCE_MISSION,
    "short": MissionSpec(name="short", target_north_m=7000.0, cruise_alt_agl_m=250.0),
}
