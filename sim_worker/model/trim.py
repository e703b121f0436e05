"""Trim, stall speed, best glide and the open-loop trim-hold check of an aircraft model.

JSBSim's own ``do_trim`` re-initialises the model on every iteration, which resets the propeller to rest;
its steady-state search then cannot spin an electric motor up, so the throttle axis is reported
"not trimmable". The trim here is therefore a Newton / least-squares solve driven by JSBSim itself:
for each candidate (alpha, throttle, surface deflections) the model is initialised in straight flight,
the servos are bypassed (position = command), the translational and rotational integration is frozen
(``simulation/models/FGPropagate/enabled`` = 0) while the propeller RPM settles, and JSBSim's body
accelerations (udot, vdot, wdot, pdot, qdot, rdot) are the residuals.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import jsbsim
import numpy as np
from scipy.optimize import least_squares

from sim_worker.model.fdm import (
    MAX_DEFLECTION_RAD,
    SERVOS,
    THROTTLE_CMD_PROP,
    initialize,
    open_exec,
    servo_cmd_prop,
    servo_pos_prop,
    zero_norm_commands,
)
from sim_worker.units import (
    DEG_TO_RAD,
    FT_TO_M,
    LBF_TO_N,
    M2_TO_FT2,
    PSF_TO_PA,
    RAD_TO_DEG,
    SLUGFT3_TO_KGM3,
    wrap_pi,
)

_SETTLE_STEPS = 80  # frozen-state frames for the propeller RPM to settle (~0.5 s at 150 Hz)
_HANDOVER_STEPS = 150  # frozen-state frames for the lagged servos/throttle to reach the trim values
_TOL_LIN_MPS2 = 0.02
_TOL_ROT_RADPS2 = 0.02
_LAT0, _LON0 = 47.0, 8.0


@dataclass
class TrimResult:
    """Outcome of a trim. Angles in rad, accelerations in m/s^2 and rad/s^2."""

    converged: bool
    alt_msl_m: float
    airspeed_mps: float
    alpha_rad: float
    pitch_rad: float
    gamma_rad: float
    elevator_rad: float
    aileron_rad: float
    rudder_rad: float
    throttle_norm: float
    servos_rad: dict[str, float] = field(default_factory=dict)
    udot_mps2: float = math.nan
    vdot_mps2: float = math.nan
    wdot_mps2: float = math.nan
    pdot_radps2: float = math.nan
    qdot_radps2: float = math.nan
    rdot_radps2: float = math.nan
    message: str = ""

    def to_dict(self) -> dict[str, Any]:
        """Plain dict (JSON-ready)."""
        return asdict(self)


def servo_commands(*, elevator_rad: float, aileron_rad: float, rudder_rad: float) -> dict[str, float]:
    """Per-servo angles for effective elevator/aileron/rudder (the inverse of the effective mixing)."""
    return {
        "front_left_aileron": aileron_rad,
        "front_right_aileron": -aileron_rad,
        "left_ruddervator": elevator_rad + rudder_rad,
        "right_ruddervator": elevator_rad - rudder_rad,
    }


def _set_controls(fdm: jsbsim.FGFDMExec, *, throttle: float, elev: float, ail: float, rud: float) -> None:
    zero_norm_commands(fdm)
    for s, v in servo_commands(elevator_rad=elev, aileron_rad=ail, rudder_rad=rud).items():
        fdm[servo_cmd_prop(s)] = v
    fdm[THROTTLE_CMD_PROP] = throttle


def _accels(fdm: jsbsim.FGFDMExec) -> np.ndarray:
    return np.array(
        [
            fdm["accelerations/udot-ft_sec2"] * FT_TO_M,
            fdm["accelerations/vdot-ft_sec2"] * FT_TO_M,
            fdm["accelerations/wdot-ft_sec2"] * FT_TO_M,
            fdm["accelerations/pdot-rad_sec2"],
            fdm["accelerations/qdot-rad_sec2"],
            fdm["accelerations/rdot-rad_sec2"],
        ]
    )


def _frozen_run(fdm: jsbsim.FGFDMExec, steps: int) -> None:
    """Run the models with the state integration frozen (aircraft state unchanged)."""
    fdm["simulation/models/FGPropagate/enabled"] = 0
    try:
        for _ in range(steps):
            fdm.run()
    finally:
        fdm["simulation/models/FGPropagate/enabled"] = 1


def _evaluate(
    fdm: jsbsim.FGFDMExec,
    *,
    alt_msl_m: float,
    airspeed_mps: float,
    alpha: float,
    gamma: float,
    throttle: float,
    elev: float,
    ail: float,
    rud: float,
) -> np.ndarray:
    fdm["fcs/servo-bypass"] = 1.0
    _set_controls(fdm, throttle=throttle, elev=elev, ail=ail, rud=rud)
    initialize(
        fdm,
        lat_deg=_LAT0,
        lon_deg=_LON0,
        alt_msl_m=alt_msl_m,
        ground_elev_m=alt_msl_m - 1000.0,  # keep the ground far below: contacts never touch
        heading_rad=0.0,
        airspeed_mps=airspeed_mps,
        pitch_rad=alpha + gamma,
        alpha_rad=alpha,
    )
    _frozen_run(fdm, _SETTLE_STEPS)
    return _accels(fdm)


def _solve(
    fdm: jsbsim.FGFDMExec,
    *,
    alt_msl_m: float,
    airspeed_mps: float,
    glide: bool,
) -> tuple[np.ndarray, np.ndarray, bool, str]:
    """Unknowns: alpha, throttle (or flight-path angle when gliding power-off), elevator, aileron, rudder."""

    def unpack(x: np.ndarray) -> dict[str, float]:
        alpha, second, elev, ail, rud = (float(v) for v in x)
        if glide:
            return dict(alpha=alpha, gamma=second, throttle=0.0, elev=elev, ail=ail, rud=rud)
        return dict(alpha=alpha, gamma=0.0, throttle=second, elev=elev, ail=ail, rud=rud)

    def resid(x: np.ndarray) -> np.ndarray:
        a = _evaluate(fdm, alt_msl_m=alt_msl_m, airspeed_mps=airspeed_mps, **unpack(x))
        return np.array([a[0], a[2], a[3], a[4], a[5]])

    m = MAX_DEFLECTION_RAD
    # first guess of alpha from the weight and the nominal lift curve (CL0 0.08, CLalpha 5/rad)
    _evaluate(
        fdm,
        alt_msl_m=alt_msl_m,
        airspeed_mps=airspeed_mps,
        alpha=0.0,
        gamma=0.0,
        throttle=0.0,
        elev=0.0,
        ail=0.0,
        rud=0.0,
    )
    weight_n = fdm["inertia/weight-lbs"] * LBF_TO_N
    qs_n = fdm["aero/qbar-psf"] * fdm["metrics/Sw-sqft"] * LBF_TO_N
    a0 = float(np.clip((weight_n / qs_n - 0.08) / 5.0, -0.1, 0.2))
    if glide:
        x0 = np.array([a0, -5.0 * DEG_TO_RAD, 0.0, 0.0, 0.0])
        lo = np.array([-10 * DEG_TO_RAD, -45 * DEG_TO_RAD, -m, -m, -m])
        hi = np.array([25 * DEG_TO_RAD, 10 * DEG_TO_RAD, m, m, m])
    else:
        x0 = np.array([a0, 0.6, 0.0, 0.0, 0.0])
        lo = np.array([-10 * DEG_TO_RAD, 0.0, -m, -m, -m])
        hi = np.array([25 * DEG_TO_RAD, 1.0, m, m, m])
    sol = least_squares(
        resid,
        x0,
        bounds=(lo, hi),
        x_scale=[0.05, 0.2, 0.05, 0.02, 0.02],
        xtol=1e-10,
        ftol=1e-12,
        gtol=1e-12,
        max_nfev=200,
        diff_step=1e-4,
    )
    x = on_trim_grid(sol.x)
    r = resid(x)
    ok = bool(np.all(np.abs(r[:2]) < _TOL_LIN_MPS2) and np.all(np.abs(r[2:]) < _TOL_ROT_RADPS2))
    return x, r, ok, str(sol.message)


# least_squares' linear algebra runs on the BLAS kernels OpenBLAS picks for the CPU (AVX-512 or AVX2 or SSE), and
# its solution moves by a few ulp between them: rounded to this binary grid (exact arithmetic, 2^-30 ~ 9.3e-10 in
# rad or throttle fraction, a residual change near 1e-7 m/s^2 against tolerances of 0.02), the trim, and so every
# run flown from it, is the same on every x86-64 processor (docs/architecture.md "Determinism")
TRIM_GRID = 2.0**-30


def on_trim_grid(x: np.ndarray) -> np.ndarray:
    """`x` rounded to the nearest multiple of TRIM_GRID."""
    return np.array([round(float(v) / TRIM_GRID) * TRIM_GRID for v in x])


def trim_exec(
    *,
    aircraft: str = "coyote",
    alt_msl_m: float,
    airspeed_mps: float,
    rate_hz: float = 150.0,
    glide: bool = False,
) -> tuple[jsbsim.FGFDMExec, TrimResult]:
    """Trim in straight wings-level flight (level with power, or power-off glide) and return the FDM ready
    to fly from the trim: servos and propeller settled on the trim values, servo bypass off, rad commands
    holding the trim deflections, normalised commands zero."""
    fdm = open_exec(aircraft=aircraft, rate_hz=rate_hz)
    try:
        x, _, ok, msg = _solve(fdm, alt_msl_m=alt_msl_m, airspeed_mps=airspeed_mps, glide=glide)
    except Exception as exc:  # a failed solve is reported, never raised
        x, ok, msg = np.array([0.0, 0.0, 0.0, 0.0, 0.0]), False, f"trim solve error: {exc}"
    alpha, second, elev, ail, rud = (float(v) for v in x)
    gamma, throttle = (second, 0.0) if glide else (0.0, second)
    _evaluate(
        fdm,
        alt_msl_m=alt_msl_m,
        airspeed_mps=airspeed_mps,
        alpha=alpha,
        gamma=gamma,
        throttle=throttle,
        elev=elev,
        ail=ail,
        rud=rud,
    )
    fdm["fcs/servo-bypass"] = 0.0
    _frozen_run(fdm, _HANDOVER_STEPS)
    acc = _accels(fdm)
    ok = ok and bool(
        np.all(np.abs(acc[[0, 2]]) < _TOL_LIN_MPS2) and np.all(np.abs(acc[3:]) < _TOL_ROT_RADPS2)
    )
    res = TrimResult(
        converged=ok,
        alt_msl_m=alt_msl_m,
        airspeed_mps=airspeed_mps,
        alpha_rad=alpha,
        pitch_rad=alpha + gamma,
        gamma_rad=gamma,
        elevator_rad=float(fdm["fcs/elevator-eff-rad"]),
        aileron_rad=float(fdm["fcs/aileron-eff-rad"]),
        rudder_rad=float(fdm["fcs/rudder-eff-rad"]),
        throttle_norm=float(fdm["fcs/throttle-pos-norm"]),
        servos_rad={s: float(fdm[servo_pos_prop(s)]) for s in SERVOS},
        udot_mps2=float(acc[0]),
        vdot_mps2=float(acc[1]),
        wdot_mps2=float(acc[2]),
        pdot_radps2=float(acc[3]),
        qdot_radps2=float(acc[4]),
        rdot_radps2=float(acc[5]),
        message=msg,
    )
    return fdm, res


def trim_level(
    *, aircraft: str = "coyote", alt_msl_m: float, airspeed_mps: float, rate_hz: float = 150.0
) -> TrimResult:
    """Trim in straight level flight at a true airspeed and altitude; never raises on non-convergence."""
    return trim_exec(aircraft=aircraft, alt_msl_m=alt_msl_m, airspeed_mps=airspeed_mps, rate_hz=rate_hz)[1]


def _trimmed_cl(fdm: jsbsim.FGFDMExec, *, alt_msl_m: float, alpha: float) -> float:
    """Lift coefficient at alpha with the elevator that zeroes the pitching moment (power off)."""
    v = 30.0

    def qdot(elev: float) -> float:
        return float(
            _evaluate(
                fdm,
                alt_msl_m=alt_msl_m,
                airspeed_mps=v,
                alpha=alpha,
                gamma=0.0,
                throttle=0.0,
                elev=elev,
                ail=0.0,
                rud=0.0,
            )[4]
        )

    lo, hi = -MAX_DEFLECTION_RAD, MAX_DEFLECTION_RAD
    qlo, qhi = qdot(lo), qdot(hi)
    elev = lo if abs(qlo) < abs(qhi) else hi
    if qlo * qhi < 0.0:
        for _ in range(30):
            mid = 0.5 * (lo + hi)
            qm = qdot(mid)
            if qm * qlo > 0.0:
                lo, qlo = mid, qm
            else:
                hi = mid
        elev = 0.5 * (lo + hi)
    qdot(elev)
    qbar_pa = fdm["aero/qbar-psf"] * PSF_TO_PA
    s_m2 = fdm["metrics/Sw-sqft"] / M2_TO_FT2
    return float(fdm["aero/force/lift"] * LBF_TO_N / (qbar_pa * s_m2))


def stall_speed_mps(*, aircraft: str = "coyote", alt_msl_m: float = 0.0) -> float:
    """1-g stall speed from the maximum trimmed lift coefficient of the model (alpha sweep, power off)."""
    fdm = open_exec(aircraft=aircraft)
    cl_max = max(
        _trimmed_cl(fdm, alt_msl_m=alt_msl_m, alpha=a * DEG_TO_RAD) for a in np.arange(8.0, 18.01, 0.5)
    )
    rho = fdm["atmosphere/rho-slugs_ft3"] * SLUGFT3_TO_KGM3
    weight_n = fdm["inertia/weight-lbs"] * LBF_TO_N
    s_m2 = fdm["metrics/Sw-sqft"] / M2_TO_FT2
    return math.sqrt(2.0 * weight_n / (rho * s_m2 * cl_max))


def best_glide(*, aircraft: str = "coyote", alt_msl_m: float = 400.0) -> tuple[float, float]:
    """(max glide ratio L/D, true airspeed at it) from power-off glide trims over a speed sweep."""
    best = (0.0, math.nan)
    for v in np.arange(20.0, 44.01, 2.0):
        _, res = trim_exec(aircraft=aircraft, alt_msl_m=alt_msl_m, airspeed_mps=float(v), glide=True)
        if res.converged and res.gamma_rad < 0.0:
            ld = 1.0 / math.tan(-res.gamma_rad)
            if ld > best[0]:
                best = (ld, float(v))
    return best


def hold_check(
    *,
    aircraft: str = "coyote",
    alt_msl_m: float,
    airspeed_mps: float,
    duration_s: float = 60.0,
    rate_hz: float = 150.0,
) -> dict[str, Any]:
    """Trim, then fly `duration_s` with the controls frozen at the trim values; report the drifts."""
    fdm, res = trim_exec(aircraft=aircraft, alt_msl_m=alt_msl_m, airspeed_mps=airspeed_mps, rate_hz=rate_hz)
    h0 = fdm["position/h-sl-ft"] * FT_TO_M
    psi0 = fdm["attitude/psi-rad"]
    v0 = fdm["velocities/vt-fps"] * FT_TO_M
    h_min = h_max = h0
    v_min = v_max = v0
    for _ in range(round(duration_s * rate_hz)):
        fdm.run()
        h = fdm["position/h-sl-ft"] * FT_TO_M
        v = fdm["velocities/vt-fps"] * FT_TO_M
        h_min, h_max, v_min, v_max = min(h_min, h), max(h_max, h), min(v_min, v), max(v_max, v)
    return {
        "trim": res.to_dict(),
        "duration_s": duration_s,
        "alt_start_m": h0,
        "alt_end_m": fdm["position/h-sl-ft"] * FT_TO_M,
        "alt_drift_m": fdm["position/h-sl-ft"] * FT_TO_M - h0,
        "alt_range_m": [h_min, h_max],
        "airspeed_start_mps": v0,
        "airspeed_end_mps": fdm["velocities/vt-fps"] * FT_TO_M,
        "airspeed_drift_mps": fdm["velocities/vt-fps"] * FT_TO_M - v0,
        "airspeed_range_mps": [v_min, v_max],
        "roll_end_deg": fdm["attitude/phi-rad"] * RAD_TO_DEG,
        "heading_change_deg": wrap_pi(fdm["attitude/psi-rad"] - psi0) * RAD_TO_DEG,
    }


def validate_trim_report() -> dict[str, Any]:
    """Trim at 150 m / 45 m/s and 400 m / 40 m/s and fly 60 s open loop from each (controls frozen)."""
    return {
        "points": [
            hold_check(alt_msl_m=150.0, airspeed_mps=45.0),
            hold_check(alt_msl_m=400.0, airspeed_mps=40.0),
        ]
    }
