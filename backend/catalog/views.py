"""Reference data: the fault catalog, aircraft, built-in missions."""

from typing import Any

from fastapi import APIRouter

from backend.api.deps import CurrentUser
from backend.core.errors import NotFound
from sim_worker.specs.mission import BUILTIN_MISSIONS

router = APIRouter(tags=["catalog"])

AIRCRAFT = [
    {
        "id": "coyote",
        "name": "Coyote-like tube-launched tandem-wing UAV",
        "takeoff_mass_kg": 9.0,
        "wingspan_front_m": 1.67,
        "wingspan_rear_m": 1.335,
        "wing_area_front_m2": 0.20,
        "wing_area_rear_m2": 0.135,
        "length_m": 1.005,
        "mac_m": 0.21,
        "cruise_speed_mps": 25.0,
        "endurance_min": 20.0,
        "servo_channels": [
            "front_left_aileron",
            "front_right_aileron",
            "left_ruddervator",
            "right_ruddervator",
            "throttle",
        ],
    }
]


@router.get("/faults", tags=["faults"])
def list_faults(_: CurrentUser) -> list[dict[str, Any]]:
    """The fault catalog: every entry with its parameters, units, defaults and ranges."""
    from sim_worker.faults.catalog import catalog_json

    return catalog_json()


@router.get("/faults/{fault_id}", tags=["faults"])
def get_fault(_: CurrentUser, fault_id: str) -> dict[str, Any]:
    """One catalog entry."""
    from sim_worker.faults.catalog import catalog_json

    for entry in catalog_json():
        if entry.get("id") == fault_id:
            return entry
    raise NotFound("fault", fault_id, field="fault_id")


@router.get("/aircraft", tags=["aircraft"])
def list_aircraft(_: CurrentUser) -> list[dict[str, Any]]:
    """Aircraft models available to runs."""
    return AIRCRAFT


@router.get("/missions", tags=["missions"])
def list_missions(_: CurrentUser) -> list[dict[str, Any]]:
    """Built-in missions (a campaign may also give a full mission inline)."""
    return [{"id": k, **m.model_dump(mode="json")} for k, m in BUILTIN_MISSIONS.items()]


@router.get("/missions/{mission_id}", tags=["missions"])
def get_mission(_: CurrentUser, mission_id: str) -> dict[str, Any]:
    """One built-in mission."""
    m = BUILTIN_MISSIONS.get(mission_id)
    if m is None:
        raise NotFound("mission", mission_id, field="mission_id")
    return {"id": mission_id, **m.model_dump(mode="json")}
