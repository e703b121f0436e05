"""Model credibility checks the bench reports (docs/domain.md §2): the longitudinal step response.

A commanded-altitude step in level flight, flown by the built-in flight computer on the real model; the
response is the true altitude. The reference bench reported 23.15 % overshoot, 55.382 s settling, zero
steady-state error over a 250 s run.
"""

from typing import Any

from sim_worker.engine.flight_computer_link import BuiltinLink, airframe_trim
from sim_worker.engine.run import run_flight
from sim_worker.fcc.computer import FlightComputer
from sim_worker.specs.mission import MissionSpec
from sim_worker.specs.run import ExecutionSpec, RunSpec


def step_response_run(
    *,
    step_m: float = 50.0,
    settle_s: float = 60.0,
    run_s: float = 250.0,
    cruise_alt_agl_m: float = 400.0,
    seed: int = 0,
    execution: ExecutionSpec | None = None,
) -> dict[str, Any]:
    """Fly level at cruise, step the altitude command by `step_m` after `settle_s` in level, record `run_s`."""
    mission = MissionSpec(
        name="step-response",
        target_north_m=60000.0,  # far away: the level phase lasts the whole check
        cruise_alt_agl_m=cruise_alt_agl_m,
        max_duration_s=600.0,
    )
    spec = RunSpec(id="step-response", mission=mission, seed=seed, execution=execution or ExecutionSpec())
    trim = airframe_trim(
        aircraft=spec.aircraft,
        alt_msl_m=mission.ground_elev_m + cruise_alt_agl_m,
        airspeed_mps=mission.cruise_speed_mps,
    )
    fc = FlightComputer(mission=mission, rate_hz=spec.execution.fc_rate_hz, trim=trim)
    link = _StepLink(computer=fc, step_m=step_m, settle_s=settle_s, run_s=run_s)
    result = run_flight(spec, link=link, should_stop=link.done)
    if link.t_step_s is None:
        raise RuntimeError("the aircraft never reached level flight; no step was commanded")
    c = result.columns
    # `should_stop` is polled on the wall clock, so the run may go on past the window under load: cut the
    # record at the window's end so that the figures depend on the seed alone, not on the machine's load.
    t_end_s = link.t_step_s + run_s
    if float(c["t_s"][-1]) < t_end_s:
        raise RuntimeError(f"the run ended at {float(c['t_s'][-1]):.1f} s, before the window's end {t_end_s:.1f} s")
    keep = c["t_s"] <= t_end_s
    return {
        "t_s": c["t_s"][keep],
        "y": c["alt_agl_m"][keep],
        "y0": cruise_alt_agl_m,
        "y_final_cmd": cruise_alt_agl_m + step_m,
        "t_step_s": link.t_step_s,
        "result": result,  # the whole run (its observables feed the same analysis on a log, docs/flights.md)
    }


class _StepLink(BuiltinLink):
    """The built-in flight computer with an altitude step injected into its level-flight command."""

    def __init__(self, *, computer: FlightComputer, step_m: float, settle_s: float, run_s: float) -> None:
        super().__init__(computer=computer)
        self.step_m, self.settle_s, self.run_s = step_m, settle_s, run_s
        self.t_step_s: float | None = None
        self._t_s = 0.0

    def step(self, sensor: Any, gps: Any, cmd: Any) -> bool:
        """Arm the step once level flight has settled."""
        self._t_s = sensor.time_s
        fc = self.fc
        if self.t_step_s is None and fc.phase.value == "level":
            level_since = next(e.t_s for e in reversed(fc.events) if e.kind == "phase" and e.name == "level")
            if sensor.time_s - level_since >= self.settle_s:
                self.t_step_s = round(sensor.time_s, 6)
                fc.alt_step = (sensor.time_s, fc.mission.cruise_alt_agl_m + self.step_m)
        return super().step(sensor, gps, cmd)

    def done(self) -> bool:
        """Stop once the response has been recorded for `run_s`."""
        return self.t_step_s is not None and self._t_s >= self.t_step_s + self.run_s
