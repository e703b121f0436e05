"""The run analyses on a flight: damage-analysis judgement (Observables) and step response (docs/flights.md §6).

A flight has only observables, so it feeds `diagnosis.judge.diagnose` exactly like a run's `from_run`
does. What a foreign log cannot have is said, not invented: `phase` (uavsim's mission phase) and `mode`
(uavsim's computer mode) are filled with `level`/`nominal` when the log lacks them, with a warning;
any other required observable missing is an error naming it.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from sim_worker.analysis.step_response import StepMetrics, step_metrics
from sim_worker.diagnosis.observables import (
    OBSERVABLE_NAMES,
    OBSERVABLES,
    OBSERVED_EVENT_KINDS,
    POSITION_CHANNELS,
    Observables,
    Site,
)
from sim_worker.flights.record import Flight, FlightImportError
from sim_worker.specs.common import MODE_CODE, PHASE_CODE, FlightMode, Phase
from sim_worker.specs.mission import MissionSpec


@dataclass(frozen=True)
class FlightObservables:
    """The observables of a flight and what had to be assumed to build them."""

    observables: Observables
    assumed: tuple[str, ...]


def site_of(flight: Flight, mission: MissionSpec | None = None) -> Site:
    """The site: the mission's if given, else the first GPS fix as the launch point (target: the default's)."""
    if mission is not None:
        return Site.from_mission(mission)
    c = flight.columns
    lat, lon = c.get("gps_lat_deg"), c.get("gps_lon_deg")
    base = MissionSpec()
    if lat is None or lon is None:
        return Site.from_mission(base)
    fix = np.flatnonzero((lat != 0.0) | (lon != 0.0))
    if fix.size == 0:
        return Site.from_mission(base)
    i = int(fix[0])
    elev = float(c["gps_alt_m"][i]) if "gps_alt_m" in c else base.ground_elev_m
    return Site.from_mission(
        base.model_copy(
            update={"launch_lat_deg": float(lat[i]), "launch_lon_deg": float(lon[i]), "ground_elev_m": elev}
        )
    )


def flight_observables(
    flight: Flight, *, site: Site | None = None, mission: MissionSpec | None = None
) -> FlightObservables:
    """The Observables of an imported flight (positions measured where the log has them)."""
    cols: dict[str, np.ndarray] = {
        k: np.asarray(v, dtype=np.float64) for k, v in flight.columns.items() if k in OBSERVABLE_NAMES
    }
    n = cols["t_s"].size
    assumed: list[str] = []
    if "phase" not in cols:
        cols["phase"] = np.full(n, float(PHASE_CODE[Phase.level]))
        assumed.append("phase=level (the log has no uavsim phase)")
    if "mode" not in cols:
        cols["mode"] = np.full(n, float(MODE_CODE[FlightMode.nominal]))
        assumed.append("mode=nominal (the log has no uavsim mode)")
    missing = [o.name for o in OBSERVABLES if o.required and o.name not in cols]
    if missing:
        raise FlightImportError(f"flight {flight.meta.name} cannot be judged: it lacks {', '.join(missing)}")
    measured = any(p in cols for p in POSITION_CHANNELS)
    obs = Observables(
        columns=cols,
        site=site or site_of(flight, mission),
        events=tuple(e for e in flight.events if e.kind in OBSERVED_EVENT_KINDS),
        servo_positions_measured=measured,
        source=flight.meta.name,
    )
    return FlightObservables(observables=obs, assumed=tuple(assumed))


def find_step(t_s: np.ndarray, command: np.ndarray, *, min_step: float) -> tuple[float, float, float]:
    """The largest jump of a command channel: (t_step_s, before, after); raises if none is >= min_step."""
    d = np.abs(np.diff(command))
    if d.size == 0 or float(d.max()) < min_step:
        raise FlightImportError(f"no step of at least {min_step:g} in the command channel")
    i = int(np.argmax(d))
    return float(t_s[i + 1]), float(command[i]), float(command[i + 1])


def step_response_of(
    columns: Mapping[str, np.ndarray],
    *,
    command: str = "fc_alt_cmd_agl_m",
    response: str = "nav_alt_agl_m",
    min_step: float = 1.0,
) -> StepMetrics:
    """Step-response figures (analysis.step_response) of a record's largest step in `command`."""
    for name in (command, response):
        if name not in columns:
            raise FlightImportError(f"record lacks {name} (needed for the step response)")
    t = np.asarray(columns["t_s"], dtype=np.float64)
    t_step, y0, y1 = find_step(t, np.asarray(columns[command], dtype=np.float64), min_step=min_step)
    return step_metrics(
        t_s=t, y=np.asarray(columns[response], dtype=np.float64), y0=y0, y_final_cmd=y1, t_step_s=t_step
    )
