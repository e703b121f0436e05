"""What a format reader hands over (`RawLog`) and the one error every importer raises (`FlightImportError`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from sim_worker.specs.results import Event


class FlightImportError(ValueError):
    """A flight log that cannot be imported: the message names what is missing or wrong."""


@dataclass
class RawLog:
    """What a reader hands over: per observable its own timestamps (s, log clock) and values (SI)."""

    series: dict[str, tuple[np.ndarray, np.ndarray]]
    raw_names: dict[str, str]
    events: list[Event] = field(default_factory=list)  # times on the log clock (s)
    vehicle: dict[str, Any] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    start_time_utc: str | None = None
    clock_rate_channel: str = "imu_roll_rad"  # the channel whose rate sets the record's rate
