"""Open and initialise the JSBSim flight dynamics model of an aircraft from `AIRCRAFT_ROOT`.

Servo property contract (angles in rad, trailing edge down positive):

- inputs: ``fcs/<servo>-cmd-rad`` for each servo in `SERVOS`, and ``fcs/throttle-cmd-norm`` (0..1);
- outputs: ``fcs/<servo>-pos-rad`` (actual positions after lag, rate limit and travel clip) and
  ``fcs/throttle-pos-norm``;
- effective deflections used by the aero model: ``fcs/aileron-eff-rad`` = (fl - fr)/2,
  ``fcs/flap-eff-rad`` = (fl + fr)/2, ``fcs/elevator-eff-rad`` = (lrv + rrv)/2,
  ``fcs/rudder-eff-rad`` = (lrv - rrv)/2.

Each servo's command also adds the JSBSim normalised commands (driven by JSBSim's own trim) times
`MAX_DEFLECTION_RAD`: front-left = +aileron, front-right = -aileron, left ruddervator =
elevator + pitch-trim + rudder, right ruddervator = elevator + pitch-trim - rudder. Signs (JSBSim/aero
convention): positive aileron = right roll, positive elevator = trailing edge down = nose down, positive
rudder = side force to the right at the tail = nose left.
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
from collections.abc import Iterator

import jsbsim

from sim_worker.aircraft import AIRCRAFT_ROOT
from sim_worker.units import KT_TO_MPS, M_TO_FT

MAX_DEFLECTION_RAD = 0.436332  # +-25 deg servo travel
SERVO_RATE_LIMIT_RAD_S = 5.236  # 300 deg/s
SERVO_LAG_TAU_S = 0.04  # first-order lag time constant (JSBSim <lag> = 1/tau = 25)
THROTTLE_LAG_TAU_S = 0.1

# Sign conventions of the normalised-command mixing (JSBSim convention).
AILERON_POSITIVE = "right roll (front-left TE down, front-right TE up)"
ELEVATOR_POSITIVE = "trailing edge down, nose down"
RUDDER_POSITIVE = "left ruddervator TE down / right TE up: tail side force right, nose left"

SERVOS: tuple[str, ...] = (
    "front_left_aileron",
    "front_right_aileron",
    "left_ruddervator",
    "right_ruddervator",
)


def servo_cmd_prop(servo: str) -> str:
    """JSBSim command property (rad) of a servo named as in `SERVOS`."""
    return f"fcs/{servo.replace('_', '-')}-cmd-rad"


def servo_pos_prop(servo: str) -> str:
    """JSBSim actual-position property (rad) of a servo named as in `SERVOS`."""
    return f"fcs/{servo.replace('_', '-')}-pos-rad"


THROTTLE_CMD_PROP = "fcs/throttle-cmd-norm"
THROTTLE_POS_PROP = "fcs/throttle-pos-norm"
EFFECTIVE_PROPS: dict[str, str] = {
    "aileron": "fcs/aileron-eff-rad",
    "flap": "fcs/flap-eff-rad",
    "elevator": "fcs/elevator-eff-rad",
    "rudder": "fcs/rudder-eff-rad",
}
NORM_CMD_PROPS: tuple[str, ...] = (
    "fcs/aileron-cmd-norm",
    "fcs/elevator-cmd-norm",
    "fcs/rudder-cmd-norm",
    "fcs/pitch-trim-cmd-norm",
)
BATTERY_POWER_PROP = "systems/battery/power-w"
BATTERY_ENERGY_PROP = "systems/battery/energy-used-wh"
BATTERY_SOC_PROP = "systems/battery/soc-norm"
# Engine outputs JSBSim leaves uninitialised until the engine's first Calculate() (`zero_engine_outputs`).
ENGINE_OUTPUT_PROPS: tuple[str, ...] = ("power-hp", "current-a")


@contextlib.contextmanager
def _stdout_to_stderr() -> Iterator[None]:
    """Send anything written to OS-level fd 1 to fd 2 (JSBSim prints its banner on stdout)."""
    try:
        sys.stdout.flush()
        saved = os.dup(1)
    except (OSError, ValueError):
        yield
        return
    try:
        os.dup2(2, 1)
        yield
    finally:
        with contextlib.suppress(OSError, ValueError):
            sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)


def open_exec(*, aircraft: str = "coyote", rate_hz: float = 150.0) -> jsbsim.FGFDMExec:
    """Load `aircraft` from `AIRCRAFT_ROOT` with output disabled, debug level 0 and dt = 1/rate_hz."""
    if not (AIRCRAFT_ROOT / aircraft / f"{aircraft}.xml").is_file():
        raise FileNotFoundError(f"no aircraft definition {aircraft!r} under {AIRCRAFT_ROOT}")
    os.environ.setdefault("JSBSIM_DEBUG", "0")
    with _stdout_to_stderr():
        fdm = jsbsim.FGFDMExec(str(AIRCRAFT_ROOT))
        fdm.set_debug_level(0)
        fdm.disable_output()
        fdm.set_aircraft_path(".")
        fdm.set_engine_path(".")
        fdm.set_systems_path(".")
        # dt before loading: the FCS components (lags, rate limits) take their dt at load time
        fdm.set_dt(1.0 / rate_hz)
        if not fdm.load_model(aircraft):
            raise RuntimeError(f"JSBSim could not load aircraft {aircraft!r}")
        fdm.set_dt(1.0 / rate_hz)
    zero_engine_outputs(fdm)
    return fdm


def zero_engine_outputs(fdm: jsbsim.FGFDMExec) -> None:
    """Zero the engines' output properties, which JSBSim leaves uninitialised until the first frame.

    FGBrushLessDCMotor computes `power-hp` and `current-a` only in its first Calculate(), and within a frame
    the systems (the battery) run before propulsion: without this the battery integrates whatever the heap
    held there, which depends on what the process did before (an infinite value made the state of charge
    NaN from t = 0 and cut the motor; docs/aircraft.md, battery).
    """
    for i in range(fdm.get_propulsion().get_num_engines()):
        for name in ENGINE_OUTPUT_PROPS:
            fdm[f"propulsion/engine[{i}]/{name}"] = 0.0


def initialize(
    fdm: jsbsim.FGFDMExec,
    *,
    lat_deg: float,
    lon_deg: float,
    alt_msl_m: float,
    ground_elev_m: float,
    heading_rad: float,
    airspeed_mps: float,
    pitch_rad: float = 0.0,
    roll_rad: float = 0.0,
    alpha_rad: float = 0.0,
    wind_north_mps: float = 0.0,
    wind_east_mps: float = 0.0,
) -> None:
    """Set the initial conditions (true airspeed, attitude, wind), run_ic() and start the motor.

    The air-relative velocity is (airspeed, alpha, zero sideslip) in the body axes given by roll, pitch and
    heading; the ground-relative velocity written to JSBSim is that plus the wind, so airspeed, alpha and
    attitude come out exactly as asked whatever the wind.
    """
    fdm["ic/lat-geod-deg"] = lat_deg
    fdm["ic/long-gc-deg"] = lon_deg
    fdm["ic/terrain-elevation-ft"] = ground_elev_m * M_TO_FT
    fdm["ic/h-sl-ft"] = alt_msl_m * M_TO_FT
    # JSBSim's IC wind: magnitude and the direction the wind blows towards (0 = to the north).
    fdm["ic/vw-mag-fps"] = math.hypot(wind_north_mps, wind_east_mps) * M_TO_FT
    fdm["ic/vw-dir-deg"] = math.degrees(math.atan2(wind_east_mps, wind_north_mps))
    fdm["ic/phi-rad"] = roll_rad
    fdm["ic/theta-rad"] = pitch_rad
    fdm["ic/psi-true-rad"] = heading_rad
    cph, sph = math.cos(roll_rad), math.sin(roll_rad)
    cth, sth = math.cos(pitch_rad), math.sin(pitch_rad)
    cps, sps = math.cos(heading_rad), math.sin(heading_rad)
    u = airspeed_mps * math.cos(alpha_rad)
    w = airspeed_mps * math.sin(alpha_rad)
    # body -> NED rotation applied to (u, 0, w), plus the wind
    v_n = cth * cps * u + (cph * sth * cps + sph * sps) * w + wind_north_mps
    v_e = cth * sps * u + (cph * sth * sps - sph * cps) * w + wind_east_mps
    v_d = -sth * u + cph * cth * w
    fdm["ic/vn-fps"] = v_n * M_TO_FT
    fdm["ic/ve-fps"] = v_e * M_TO_FT
    fdm["ic/vd-fps"] = v_d * M_TO_FT
    fdm["ic/p-rad_sec"] = 0.0
    fdm["ic/q-rad_sec"] = 0.0
    fdm["ic/r-rad_sec"] = 0.0
    with _stdout_to_stderr():
        if not fdm.run_ic():
            raise RuntimeError("JSBSim run_ic() failed")
        fdm["propulsion/set-running"] = -1


# MIL-F-8785C turbulence (docs/aircraft.md, "Atmosphere"): JSBSim's probability-of-exceedance index for
# the high-altitude intensities and the wind speed at 20 ft that sets the low-altitude ones.
TURBULENCE_LEVELS: dict[str, tuple[int, float]] = {
    "none": (0, 0.0),
    "light": (3, 15.0 * KT_TO_MPS),
    "moderate": (4, 30.0 * KT_TO_MPS),
    "severe": (6, 45.0 * KT_TO_MPS),
}
TURBULENCE_TUSTIN = 4  # atmosphere/turb-type: Dryden spectrum, Tustin discretisation (Yeager 1998)
JSBSIM_SEED_MODULUS = 2**31 - 1  # simulation/randomseed is a C int


def set_turbulence(fdm: jsbsim.FGFDMExec, *, level: str, seed: int) -> None:
    """Turn on JSBSim's MIL-F-8785C turbulence at `level`, its random generator seeded by `seed`."""
    severity, w20_mps = TURBULENCE_LEVELS[level]
    # the generator is the FDM's own: seeding it makes the gust sequence a function of the run seed alone
    fdm["simulation/randomseed"] = seed % JSBSIM_SEED_MODULUS
    if severity == 0:
        fdm["atmosphere/turb-type"] = 0
        return
    fdm["atmosphere/turb-type"] = TURBULENCE_TUSTIN
    fdm["atmosphere/turbulence/milspec/windspeed_at_20ft_AGL-fps"] = w20_mps * M_TO_FT
    fdm["atmosphere/turbulence/milspec/severity"] = severity


def start_gust(
    fdm: jsbsim.FGFDMExec,
    *,
    rise_s: float,
    hold_s: float,
    decay_s: float,
    north_mps: float,
    east_mps: float,
    down_mps: float,
) -> None:
    """Start a '1 - cosine' gust in the local NED frame now (JSBSim's cosine-gust model)."""
    magnitude = math.sqrt(north_mps * north_mps + east_mps * east_mps + down_mps * down_mps)
    if magnitude == 0.0:
        return
    fdm["atmosphere/cosine-gust/startup-duration-sec"] = rise_s
    fdm["atmosphere/cosine-gust/steady-duration-sec"] = hold_s
    fdm["atmosphere/cosine-gust/end-duration-sec"] = decay_s
    fdm["atmosphere/cosine-gust/magnitude-ft_sec"] = magnitude * M_TO_FT
    fdm["atmosphere/cosine-gust/frame"] = 3  # local NED
    fdm["atmosphere/cosine-gust/X-velocity-ft_sec"] = north_mps * M_TO_FT
    fdm["atmosphere/cosine-gust/Y-velocity-ft_sec"] = east_mps * M_TO_FT
    fdm["atmosphere/cosine-gust/Z-velocity-ft_sec"] = down_mps * M_TO_FT
    fdm["atmosphere/cosine-gust/start"] = 1


def zero_norm_commands(fdm: jsbsim.FGFDMExec) -> None:
    """Zero the normalised JSBSim commands so the servos follow only their own rad commands."""
    for prop in NORM_CMD_PROPS:
        fdm[prop] = 0.0


