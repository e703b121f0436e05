"""Aircraft model checks: loading, trim, stall, glide, servo dynamics, static stability."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim_worker.aircraft import list_aircraft
from sim_worker.model.fdm import (
    MAX_DEFLECTION_RAD,
    SERVO_LAG_TAU_S,
    SERVO_RATE_LIMIT_RAD_S,
    SERVOS,
    initialize,
    open_exec,
    servo_cmd_prop,
    servo_pos_prop,
)
from sim_worker.model.trim import best_glide, stall_speed_mps, trim_exec, trim_level
from sim_worker.units import DEG_TO_RAD, FT_TO_M

RATE_HZ = 150.0


def test_list_aircraft_has_coyote() -> None:
    assert "coyote" in list_aircraft()


@pytest.mark.parametrize("name", list_aircraft())
def test_every_aircraft_steps_without_nan(name: str) -> None:
    fdm = open_exec(aircraft=name, rate_hz=RATE_HZ)
    initialize(
        fdm,
        lat_deg=47.0,
        lon_deg=8.0,
        alt_msl_m=300.0,
        ground_elev_m=0.0,
        heading_rad=0.5,
        airspeed_mps=30.0,
        pitch_rad=0.05,
        alpha_rad=0.05,
    )
    fdm["fcs/throttle-cmd-norm"] = 0.5
    for _ in range(int(RATE_HZ)):
        assert fdm.run()
    for prop in (
        "position/h-sl-ft",
        "velocities/vt-fps",
        "attitude/phi-rad",
        "attitude/theta-rad",
        "velocities/p-rad_sec",
        "propulsion/engine/thrust-lbs",
        "systems/battery/soc-norm",
    ):
        assert math.isfinite(fdm[prop]), prop


def test_open_exec_is_silent_on_stdout(capfd: pytest.CaptureFixture[str]) -> None:
    open_exec()
    assert capfd.readouterr().out == ""


@pytest.mark.parametrize(("alt_m", "v_mps"), [(150.0, 45.0), (400.0, 40.0)])
def test_level_trim(alt_m: float, v_mps: float) -> None:
    r = trim_level(alt_msl_m=alt_m, airspeed_mps=v_mps)
    assert r.converged, r.message
    assert abs(r.alpha_rad) < 8.0 * DEG_TO_RAD
    assert 0.05 < r.throttle_norm < 0.95
    assert set(r.servos_rad) == set(SERVOS)
    for name, pos in r.servos_rad.items():
        assert abs(pos) < 10.0 * DEG_TO_RAD, name
    assert abs(r.udot_mps2) < 0.05 and abs(r.wdot_mps2) < 0.05 and abs(r.vdot_mps2) < 0.05
    assert abs(r.pdot_radps2) < 0.05 and abs(r.qdot_radps2) < 0.05 and abs(r.rdot_radps2) < 0.05


def test_trim_holds_open_loop() -> None:
    fdm, r = trim_exec(alt_msl_m=150.0, airspeed_mps=45.0)
    assert r.converged
    h0 = fdm["position/h-sl-ft"]
    v0 = fdm["velocities/vt-fps"]
    for _ in range(int(20 * RATE_HZ)):
        fdm.run()
    assert abs(fdm["position/h-sl-ft"] - h0) * FT_TO_M < 5.0
    assert abs(fdm["velocities/vt-fps"] - v0) * FT_TO_M < 1.0


def test_stall_speed() -> None:
    assert 15.0 < stall_speed_mps(alt_msl_m=0.0) < 25.0


def test_best_glide() -> None:
    ld, v = best_glide(alt_msl_m=400.0)
    assert 8.0 < ld < 16.0
    assert 18.0 < v < 45.0


@pytest.mark.parametrize("servo", SERVOS)
def test_servo_step_lag_and_rate_limit(servo: str) -> None:
    fdm, _ = trim_exec(alt_msl_m=400.0, airspeed_mps=40.0)
    dt = 1.0 / RATE_HZ
    start = {s: fdm[servo_pos_prop(s)] for s in SERVOS}
    cmd0 = fdm[servo_cmd_prop(servo)]
    # small step: linear first-order lag, 63 % after one time constant
    step = 0.02
    fdm[servo_cmd_prop(servo)] = cmd0 + step
    n_tau = round(SERVO_LAG_TAU_S / dt)
    for _ in range(n_tau):
        fdm.run()
    frac = (fdm[servo_pos_prop(servo)] - start[servo]) / step
    assert 0.5 < frac < 0.75
    for _ in range(int(0.5 / dt)):
        fdm.run()
    assert fdm[servo_pos_prop(servo)] == pytest.approx(cmd0 + step, abs=1e-4)
    for other in SERVOS:
        if other != servo:
            assert fdm[servo_pos_prop(other)] == pytest.approx(start[other], abs=1e-9), other
    # large step: the slope never exceeds the rate limit
    fdm[servo_cmd_prop(servo)] = -MAX_DEFLECTION_RAD
    prev = fdm[servo_pos_prop(servo)]
    slopes = []
    for _ in range(int(0.3 / dt)):
        fdm.run()
        pos = fdm[servo_pos_prop(servo)]
        slopes.append(abs(pos - prev) / dt)
        prev = pos
    assert max(slopes) <= SERVO_RATE_LIMIT_RAD_S * 1.001
    assert max(slopes) > 0.9 * SERVO_RATE_LIMIT_RAD_S  # the limit is actually reached
    assert fdm[servo_pos_prop(servo)] >= -MAX_DEFLECTION_RAD - 1e-9


def test_static_stability_pitch_disturbance() -> None:
    fdm, _r = trim_exec(alt_msl_m=400.0, airspeed_mps=40.0)
    alpha_trim = fdm["aero/alpha-rad"]
    fdm["fcs/left-ruddervator-cmd-rad"] += -0.1
    fdm["fcs/right-ruddervator-cmd-rad"] += -0.1
    for _ in range(int(0.3 * RATE_HZ)):
        fdm.run()
    fdm["fcs/left-ruddervator-cmd-rad"] += 0.1
    fdm["fcs/right-ruddervator-cmd-rad"] += 0.1
    dev0 = abs(fdm["aero/alpha-rad"] - alpha_trim)
    assert dev0 > 0.5 * DEG_TO_RAD  # the disturbance is real
    devs = []
    for _ in range(int(3.0 * RATE_HZ)):
        fdm.run()
        devs.append(abs(fdm["aero/alpha-rad"] - alpha_trim))
    assert np.mean(devs[-int(RATE_HZ) :]) < 0.2 * dev0
    assert all(math.isfinite(d) for d in devs)
