"""Reference data: the fault catalog, aircraft, built-in missions."""

from fastapi import APIRouter

from backend.api.deps import CurrentUser
from backend.catalog.schemas import AircraftInfo, MissionOut
from backend.core.errors import NotFound
from sim_worker.faults.catalog import CATALOG, catalog_info
from sim_worker.specs.common import SERVO_CHANNELS
from sim_worker.specs.faults import FaultInfo
from sim_worker.specs.mission import BUILTIN_MISSIONS

router = APIRouter(tags=["catalog"])

AIRCRAFT = [
    AircraftInfo(
        id="coyote",
        name="Coyote-like tube-launched tandem-wing UAV",
        takeoff_mass_kg=9.0,
        wingspan_front_m=1.67,
        wingspan_rear_m=1.335,
        wing_area_front_m2=0.20,
        wing_area_rear_m2=0.135,
        length_m=1.005,
        mac_m=0.21,
        cruise_speed_mps=25.0,
        endurance_min=20.0,
        servo_channels=list(SERVO_CHANNELS),
    )
]


@router.get("/faults", tags=["faults"], response_model=list[FaultInfo])
def list_faults(_: CurrentUser) -> list[FaultInfo]:
    """The fault catalog: every entry with its parameters, units, defaults and ranges."""
    return catalog_info()


@router.get("/faults/{fault_id}", tags=["faults"], response_model=FaultInfo)
def get_fault(_: CurrentUser, fault_id: str) -> FaultInfo:
    """One catalog entry."""
    entry = CATALOG.get(fault_id)
    if entry is None:
        raise NotFound("fault", fault_id, field="fault_id")
    return entry.info()


@router.get("/aircraft", tags=["aircraft"], response_model=list[AircraftInfo])
def list_aircraft(_: CurrentUser) -> list[AircraftInfo]:
    """Aircraft models available to runs."""
    return AIRCRAFT


@router.get("/missions", tags=["missions"], response_model=list[MissionOut])
def list_missions(_: CurrentUser) -> list[MissionOut]:
    """Built-in missions (a campaign may also give a full mission inline)."""
    return [MissionOut(id=k, **m.model_dump()) for k, m in BUILTIN_MISSIONS.items()]


@router.get("/missions/{mission_id}", tags=["missions"], response_model=MissionOut)
def get_mission(_: CurrentUser, mission_id: str) -> MissionOut:
    """One built-in mission."""
    m = BUILTIN_MISSIONS.get(mission_id)
    if m is None:
        raise NotFound("mission", mission_id, field="mission_id")
    return MissionOut(id=mission_id, **m.model_dump())
