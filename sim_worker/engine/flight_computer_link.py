"""The flight computer as the run engine sees it: packets in, actuator command out.

`BuiltinLink` runs the built-in flight computer in process. An external flight computer (MAVLink HIL)
implements the same protocol, so the run engine never changes when the computer under test does.
A link may also define `bind_injector(injector)`: the engine hands it the run's `FaultInjector` before
`initialize` (the ArduPilot JSON link builds its own per-frame IMU from the FDM and applies the faults to it,
and drives ArduPilot's own sensor models' parameters from the active faults).
"""

from functools import lru_cache
from typing import Protocol

from sim_worker.fcc.computer import AirframeTrim, FlightComputer
from sim_worker.fcc.packets import ActuatorCommand, GpsPacket, SensorPacket
from sim_worker.model.trim import trim_level
from sim_worker.sensors.truth import Truth
from sim_worker.specs.common import FlightMode, Phase
from sim_worker.specs.results import Event
from sim_worker.specs.run import RunSpec


class FlightComputerLink(Protocol):
    """What the run engine needs from a flight computer in the loop."""

    events: list[Event]

    @property
    def phase(self) -> Phase:
        """Current mission phase (as the flight computer reports or the engine infers it)."""

    @property
    def mode(self) -> FlightMode:
        """Current flight-computer mode."""

    def initialize(self, *, truth: Truth) -> None:
        """Called once at launch."""

    def step(self, sensor: SensorPacket, gps: GpsPacket, cmd: ActuatorCommand) -> bool:
        """One tick; fill `cmd`. False when the link is lost."""

    def recorded(self) -> tuple[float, ...]:
        """The flight computer's estimates and targets, in `FC_COLUMNS` order (NaN when unknown)."""

    def close(self) -> None:
        """Release the link."""


@lru_cache(maxsize=16)
def airframe_trim(*, aircraft: str, alt_msl_m: float, airspeed_mps: float) -> AirframeTrim:
    """Trim at the cruise point, as a flight computer's parameters would hold it."""
    tr = trim_level(aircraft=aircraft, alt_msl_m=alt_msl_m, airspeed_mps=airspeed_mps)
    if not tr.converged:
        return AirframeTrim()
    return AirframeTrim(pitch_rad=tr.pitch_rad, elevator_rad=tr.elevator_rad, throttle_norm=tr.throttle_norm)


class BuiltinLink:
    """The built-in flight computer, called directly."""

    def __init__(self, *, computer: FlightComputer) -> None:
        self.fc = computer
        self.events = computer.events

    @property
    def phase(self) -> Phase:
        """Current mission phase."""
        return self.fc.phase

    @property
    def mode(self) -> FlightMode:
        """Current flight-computer mode."""
        return self.fc.mode

    def initialize(self, *, truth: Truth) -> None:
        """The launcher hands over its state."""
        self.fc.initialize(
            vn_mps=truth.vn_mps, ve_mps=truth.ve_mps, vd_mps=truth.vd_mps, alt_agl_m=truth.alt_agl_m, t_s=truth.t_s
        )

    def step(self, sensor: SensorPacket, gps: GpsPacket, cmd: ActuatorCommand) -> bool:
        """One tick of the built-in computer."""
        self.fc.step(sensor, gps, cmd)
        return True

    def recorded(self) -> tuple[float, ...]:
        """Estimates and targets for the recorder."""
        fc = self.fc
        nav = fc.nav
        return (
            nav.north_m,
            nav.east_m,
            nav.alt_agl_m,
            nav.vz_up_mps,
            fc.airspeed_mps,
            fc.roll_cmd_rad,
            fc.pitch_cmd_rad,
            fc.airspeed_cmd_mps,
            fc.alt_cmd_agl_m,
            fc.target_distance_m,
        )

    def close(self) -> None:
        """Nothing to release."""


def builtin_link(*, spec: RunSpec, fc_rate_hz: float) -> BuiltinLink:
    """The built-in flight computer for this run, trimmed for its mission's cruise point."""
    m = spec.mission
    trim = airframe_trim(
        aircraft=spec.aircraft,
        alt_msl_m=round(m.ground_elev_m + m.cruise_alt_agl_m, 1),
        airspeed_mps=round(m.cruise_speed_mps, 2),
    )
    return BuiltinLink(computer=FlightComputer(mission=m, rate_hz=fc_rate_hz, trim=trim))
