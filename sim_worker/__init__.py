"""Simulation core of the UAV fault-injection bench.

A library that knows nothing of HTTP or databases: aircraft model, sensors, faults, the built-in flight
computer, the run engine, campaigns and damage analysis. The backend and the CLI both use it.
"""

__version__ = "0.1.0"

from sim_worker import compiled as _compiled

_compiled.install()  # before any tick module is imported: compiled or source (sim_worker/compiled.py)
