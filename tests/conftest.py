"""Shared fixtures: flown runs reused across tests (a full mission costs about a second)."""

import pytest
from support.flights import fly

from sim_worker.engine.result import RunResult


@pytest.fixture(scope="session")
def baseline_run() -> RunResult:
    """The fault-free reference mission, seed 0."""
    return fly()


@pytest.fixture(scope="session")
def spoofed_run() -> RunResult:
    """GPS spoofing at its reference injection, 10 s into level flight."""
    return fly("gps.spoofing")
