"""The live telemetry frame a running run streams (to the backend, the UI, MAVLink out): `TelemetryFrame`."""

from pydantic import BaseModel, ConfigDict, Field

from sim_worker.specs.common import FlightMode, Phase


class TelemetryFrame(BaseModel):
    """One decimated snapshot of a running run (true state). SI units, NED frame, body FRD attitude.

    `sim_worker.engine.run.run_flight` builds one every `1 / frame_rate_hz` and hands it to `on_frame`; the backend
    streams it (with the run's database id) to the browser, MAVLink out turns it into messages.
    """

    model_config = ConfigDict(extra="forbid")
    run_id: str = Field(description="the run spec's id")
    t_s: float
    phase: Phase
    mode: FlightMode
    lat_deg: float
    lon_deg: float
    north_m: float
    east_m: float
    alt_m: float
    alt_agl_m: float
    roll_rad: float
    pitch_rad: float
    yaw_rad: float
    p_radps: float
    q_radps: float
    r_radps: float
    airspeed_mps: float
    groundspeed_mps: float
    climb_rate_mps: float
    vn_mps: float = 0.0  # velocity NED (MAVLink out's GLOBAL_POSITION_INT)
    ve_mps: float = 0.0
    vd_mps: float = 0.0
    throttle_norm: float
    servo_pos_rad: dict[str, float] = Field(default_factory=dict, description="surface servos' actual positions")
    # what the flight computer was told and what it believes (the map's GPS and estimate tracks); None: unknown
    gps_lat_deg: float | None = None
    gps_lon_deg: float | None = None
    nav_north_m: float | None = None
    nav_east_m: float | None = None
    gps_satellites: int = 0
    gps_fix_type: int = 0
    active_faults: list[str] = Field(default_factory=list, description="ids of the faults active now")
