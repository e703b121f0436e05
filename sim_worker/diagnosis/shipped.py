"""The diagnoser that ships with the package (`make diagnoser` rebuilds it, docs/diagnosis.md §3.3)."""

from functools import lru_cache
from pathlib import Path

from sim_worker.diagnosis.model import Diagnoser, DiagnoserFileError

DEFAULT_PATH = Path(__file__).resolve().parent / "data" / "default.skops"


@lru_cache(maxsize=1)
def default_diagnoser() -> Diagnoser:
    """The shipped diagnoser, loaded once per process."""
    if not DEFAULT_PATH.is_file():
        raise DiagnoserFileError(f"{DEFAULT_PATH}: the shipped diagnoser is missing (make diagnoser builds it)")
    return Diagnoser.load(DEFAULT_PATH)


def load_diagnoser(path: str | Path) -> Diagnoser:
    """A diagnoser from a file (checked: a skops archive of a diagnoser, nothing else)."""
    return Diagnoser.load(path)
