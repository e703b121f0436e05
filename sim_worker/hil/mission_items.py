"""A `MissionSpec` as a MAVLink mission (waypoint items), as uploaded to ArduPlane and served by MAVLink out.

Items (MAVLink mission protocol, item 0 is home):

| seq | command | where | altitude (relative to home = the launcher) | phase it flies |
|---|---|---|---|---|
| 0 | NAV_WAYPOINT (home) | launch point | launcher altitude MSL (frame GLOBAL) | - |
| 1 | NAV_TAKEOFF, param1 = launch pitch | launch point | cruise | launch, climb |
| 2 | NAV_WAYPOINT | glide start: cruise_alt / tan(slope) before the target | cruise | level |
| 3 | NAV_WAYPOINT | terminal start: terminal_alt / tan(slope) before the target | terminal | glide |
| 4 | NAV_WAYPOINT | the target | ground | terminal |

The glide start and terminal start lie on the line from the launch point to the target, so a flight
computer flying straight between items 2, 3 and 4 glides on the mission's slope, as the built-in one does.
"""

import math
from dataclasses import dataclass

from pymavlink.dialects.v20 import common as mavlink

from sim_worker.specs.common import Phase
from sim_worker.specs.mission import MissionSpec
from sim_worker.units import DEG_TO_RAD, DEGE7, geodetic_from_ned

TAKEOFF_SEQ, GLIDE_START_SEQ, TERMINAL_START_SEQ, TARGET_SEQ = 1, 2, 3, 4
# the phase flown while an item is the current one (launch is the first launch_duration_s of item 1)
PHASE_OF_ITEM: dict[int, Phase] = {
    TAKEOFF_SEQ: Phase.climb,
    GLIDE_START_SEQ: Phase.level,
    TERMINAL_START_SEQ: Phase.glide,
    TARGET_SEQ: Phase.terminal,
}
ITEM_OF_PHASE: dict[Phase, int] = {Phase.launch: TAKEOFF_SEQ, **{p: s for s, p in PHASE_OF_ITEM.items()}}


@dataclass(frozen=True, slots=True)
class MissionItem:
    """One MAVLink mission item (MISSION_ITEM_INT fields, SI/degrees)."""

    seq: int
    command: int
    frame: int
    lat_deg: float
    lon_deg: float
    alt_m: float  # MSL (frame GLOBAL) or above home (GLOBAL_RELATIVE_ALT)
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0


def home_alt_msl_m(m: MissionSpec) -> float:
    """Home: the launcher's altitude (ArduPilot's `--home` altitude; JSON down = 0 there)."""
    return m.ground_elev_m + m.launch_alt_agl_m


def mission_items(m: MissionSpec) -> list[MissionItem]:
    """The mission's items, home first."""
    dn, de = m.target_north_m, m.target_east_m
    dist = math.hypot(dn, de)
    un, ue = (dn / dist, de / dist) if dist > 0.0 else (1.0, 0.0)
    tan_slope = math.tan(m.glide_slope_deg * DEG_TO_RAD)

    def before_target(back_m: float) -> tuple[float, float]:
        back = min(back_m, dist)
        return geodetic_from_ned(
            north_m=dn - un * back, east_m=de - ue * back, lat0_deg=m.launch_lat_deg, lon0_deg=m.launch_lon_deg
        )

    rel = -m.launch_alt_agl_m  # AGL -> relative to home
    glide_lat, glide_lon = before_target(m.cruise_alt_agl_m / tan_slope)
    term_lat, term_lon = before_target(m.terminal_alt_agl_m / tan_slope)
    tgt_lat, tgt_lon = before_target(0.0)
    rel_frame = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT
    wp = mavlink.MAV_CMD_NAV_WAYPOINT
    return [
        MissionItem(0, wp, mavlink.MAV_FRAME_GLOBAL, m.launch_lat_deg, m.launch_lon_deg, home_alt_msl_m(m)),
        MissionItem(
            TAKEOFF_SEQ,
            mavlink.MAV_CMD_NAV_TAKEOFF,
            rel_frame,
            m.launch_lat_deg,
            m.launch_lon_deg,
            m.cruise_alt_agl_m + rel,
            param1=m.launch_pitch_deg,
        ),
        MissionItem(GLIDE_START_SEQ, wp, rel_frame, glide_lat, glide_lon, m.cruise_alt_agl_m + rel),
        MissionItem(TERMINAL_START_SEQ, wp, rel_frame, term_lat, term_lon, m.terminal_alt_agl_m + rel),
        MissionItem(TARGET_SEQ, wp, rel_frame, tgt_lat, tgt_lon, rel),
    ]


def encode_item(
    mav: mavlink.MAVLink, it: MissionItem, *, target: tuple[int, int], current: bool
) -> mavlink.MAVLink_message:
    """MISSION_ITEM_INT for `it` (lat/lon degE7)."""
    return mav.mission_item_int_encode(
        target[0],
        target[1],
        it.seq,
        it.frame,
        it.command,
        1 if current else 0,
        1,
        it.param1,
        it.param2,
        it.param3,
        it.param4,
        round(it.lat_deg * DEGE7),
        round(it.lon_deg * DEGE7),
        it.alt_m,
        mavlink.MAV_MISSION_TYPE_MISSION,
    )
