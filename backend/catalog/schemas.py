"""Reference data bodies: aircraft and missions (the fault catalog's are the core's `FaultInfo`)."""

from pydantic import BaseModel

from sim_worker.specs.common import ServoChannel
from sim_worker.specs.mission import MissionSpec


class AircraftInfo(BaseModel):
    """An aircraft model runs can fly."""

    id: str
    name: str
    takeoff_mass_kg: float
    wingspan_front_m: float
    wingspan_rear_m: float
    wing_area_front_m2: float
    wing_area_rear_m2: float
    length_m: float
    mac_m: float
    cruise_speed_mps: float
    endurance_min: float
    servo_channels: list[ServoChannel]


class MissionOut(MissionSpec):
    """A built-in mission (what a campaign's `mission: <id>` flies)."""

    id: str
