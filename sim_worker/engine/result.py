"""What a flown run returns: recorded columns, events, why it ended."""

from dataclasses import dataclass, field

import numpy as np

from sim_worker.specs.results import EndReason, Event
from sim_worker.specs.run import RunSpec


@dataclass
class RunResult:
    """Recorded time series (SI column names, `t_s` first) and events of one run."""

    spec: RunSpec  # as flown (a bench flies a run at its own execution rates)
    columns: dict[str, np.ndarray]
    end_reason: EndReason
    events: list[Event] = field(default_factory=list)
    end_time_s: float = 0.0
    wall_time_s: float = 0.0
    extra: dict[str, float] = field(default_factory=dict)  # e.g. pacing jitter figures

    @property
    def n_samples(self) -> int:
        """Number of recorded rows."""
        return int(self.columns["t_s"].shape[0])
