"""Names shared by every contract: phases, servo channels, flight-computer modes, outcome classes, bounds."""

from enum import StrEnum

from pydantic import ConfigDict

# Every spec model: unknown fields and non-finite numbers (NaN, +-Infinity, overflowing literals) are errors
# naming the field. Every number also has a physical range (docs/cli.md, "bounds").
SPEC_CONFIG = ConfigDict(extra="forbid", allow_inf_nan=False)
MAX_DURATION_S = 3600.0  # a run (and any time inside one): the battery lasts about 25 min
MAX_DISTANCE_M = 100_000.0  # a target from the launch point: missions span a few kilometres
# Recorded rows and flight-computer ticks of one run (duration x rate): bounds a worker's buffers to ~100 MB.
MAX_RUN_TICKS = 200_000


class Phase(StrEnum):
    """Mission phases, in flight order (docs/domain.md §3)."""

    launch = "launch"
    climb = "climb"
    level = "level"
    glide = "glide"
    terminal = "terminal"


PHASE_ORDER: tuple[Phase, ...] = tuple(Phase)
PHASE_CODE: dict[Phase, int] = {p: i for i, p in enumerate(PHASE_ORDER)}


class ServoChannel(StrEnum):
    """Actuator channels, each its own servo (docs/domain.md §2). Surfaces in rad, trailing edge down positive."""

    front_left_aileron = "front_left_aileron"
    front_right_aileron = "front_right_aileron"
    left_ruddervator = "left_ruddervator"
    right_ruddervator = "right_ruddervator"
    throttle = "throttle"


SURFACE_CHANNELS: tuple[ServoChannel, ...] = (
    ServoChannel.front_left_aileron,
    ServoChannel.front_right_aileron,
    ServoChannel.left_ruddervator,
    ServoChannel.right_ruddervator,
)
SERVO_CHANNELS: tuple[ServoChannel, ...] = (*SURFACE_CHANNELS, ServoChannel.throttle)


class FlightMode(StrEnum):
    """Flight-computer modes (docs/domain.md §7)."""

    nominal = "nominal"  # GPS/INS navigation, full mission guidance
    inertial = "inertial"  # GPS judged invalid: inertial dead reckoning
    level_flight = "level_flight"  # dead reckoning diverged: pitch ~3 deg, heading held, throttle 0
    imu_hold = "imu_hold"  # IMU lost/implausible: last surface deflections held, speed control kept


MODE_ORDER: tuple[FlightMode, ...] = tuple(FlightMode)
MODE_CODE: dict[FlightMode, int] = {m: i for i, m in enumerate(MODE_ORDER)}


class Outcome(StrEnum):
    """Damage classes of a run against its baseline, from best to worst (docs/domain.md §8)."""

    nominal = "nominal"
    degraded = "degraded"
    mission_failed = "mission_failed"
    lost_control = "lost_control"
    error = "error"  # the run itself failed (not a flight outcome)


OUTCOME_SEVERITY: dict[Outcome, int] = {o: i for i, o in enumerate(Outcome)}
