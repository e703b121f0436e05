"""The online detector as the run engine feeds it (docs/diagnosis.md §3.1): recorder rows in, the detection out
as soon as the rows holding it arrive — the same detection the offline analysis finds afterwards.

The engine calls `push` with its newly recorded rows now and then (`CHUNK_S` of flight, or a wall-clock second
in a paced run, whichever comes first): larger chunks cost less per row, and the detection's time is the time
of its sample whatever the chunk.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from sim_worker.diagnosis.detect import Detector, OnlineDetection
from sim_worker.diagnosis.model import Diagnoser
from sim_worker.diagnosis.observables import Site, observable_columns
from sim_worker.specs.results import Event, EventKind
from sim_worker.specs.run import RunSpec

CHUNK_S = 10.0  # of flight between two pushes at fast pacing
WALL_CHUNK_S = 1.0  # ... and of wall time in a paced run (the live view sees a detection within about a second)


class OnlineMonitor:
    """Wraps a `Detector` for one run: the engine's columns in, a `detection` event out (once)."""

    def __init__(self, *, spec: RunSpec, diagnoser: Diagnoser, servo_positions_measured: bool = True) -> None:
        self.positions = servo_positions_measured
        self.detector = Detector(
            site=Site.from_mission(spec.mission),
            dt_s=1.0 / spec.execution.record_rate_hz,
            calibration=diagnoser.calibration,
            positions_measured=servo_positions_measured,
            fdm_rate_hz=spec.execution.fdm_rate_hz,
        )
        self.diagnoser = diagnoser.name
        self.chunk_rows = max(1, round(CHUNK_S * spec.execution.record_rate_hz))  # the engine's RowMonitor
        self.wall_chunk_s = WALL_CHUNK_S

    def push(self, columns: Mapping[str, np.ndarray]) -> Event | None:
        """New recorder rows (engine column names); the analysis's detection event when it is found."""
        chunk = observable_columns(columns, servo_positions_measured=self.positions)
        found: OnlineDetection | None = self.detector.push(chunk)
        if found is None:
            return None
        first = next(iter(found.triggers), "")
        return Event(
            t_s=round(found.t_s, 6),
            kind=EventKind.diagnosis,
            name="fault_detected",
            reason=f"{first} left its fault-free range" if first else "a residual left its fault-free range",
            data={
                "triggers": {k: round(v, 3) for k, v in list(found.triggers.items())[:6]},
                "diagnoser": self.diagnoser,
            },
        )
