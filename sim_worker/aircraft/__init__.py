"""JSBSim aircraft definitions shipped with the platform.

Each aircraft lives in ``<AIRCRAFT_ROOT>/<name>/<name>.xml`` with its engines under ``<name>/Engines`` and its
systems (servos, battery) under ``<name>/Systems``.
"""

from pathlib import Path

AIRCRAFT_ROOT: Path = Path(__file__).resolve().parent


def list_aircraft() -> list[str]:
    """Names of every aircraft folder holding ``<name>/<name>.xml``, sorted."""
    return sorted(p.name for p in AIRCRAFT_ROOT.iterdir() if p.is_dir() and (p / f"{p.name}.xml").is_file())
