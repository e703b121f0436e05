"""Flight-log import speed in samples/s, as a ratio against reading the same file raw with its library.

The raw baseline is what the library alone costs: pymavlink's `mavlogfile`/`DFReader_binary` reading every
message, pyulog's `ULog` parsing the file, pyarrow reading the CSV; measured in the same run on the same file.
Printed, not asserted (docs/flights.md §8).
"""

from collections.abc import Callable
from pathlib import Path

import pytest
from support.timing import wall_times_s

from sim_worker.engine.run import run_flight
from sim_worker.flights import export
from sim_worker.flights.record import import_flight
from sim_worker.specs.mission import MissionSpec
from sim_worker.specs.run import RunSpec


def _raw_tlog(p: Path) -> None:
    from pymavlink import mavutil

    m = mavutil.mavlogfile(str(p))
    while m.recv_msg() is not None:
        pass


def _raw_dataflash(p: Path) -> None:
    from pymavlink import DFReader

    df = DFReader.DFReader_binary(str(p))
    while df.recv_msg() is not None:
        pass


def _raw_ulog(p: Path) -> None:
    from pyulog import ULog

    ULog(str(p))


def _raw_csv(p: Path) -> None:
    import pyarrow.csv as pcsv

    pcsv.read_csv(p)


def _best(fn: Callable[[], object], repeat: int = 3) -> float:
    return min(wall_times_s(fn, repeat=repeat))


@pytest.mark.bench
def test_import_speed_against_the_raw_library_read(tmp_path: Path) -> None:
    run = run_flight(RunSpec(id="bench", mission=MissionSpec(max_duration_s=120.0)))
    n = run.n_samples
    files = {
        "tlog": (tmp_path / "f.tlog", None, _raw_tlog),
        "dataflash": (tmp_path / "f.bin", None, _raw_dataflash),
        "ulog": (tmp_path / "f.ulg", None, _raw_ulog),
        "csv": (tmp_path / "f.csv", tmp_path / "m.json", _raw_csv),
    }
    export.write_tlog(run.columns, files["tlog"][0])
    export.write_dataflash(run.columns, files["dataflash"][0])
    export.write_ulog(run.columns, files["ulog"][0])
    export.write_csv(run.columns, files["csv"][0], tmp_path / "m.json")
    print(f"\nflight import, {n} rows (120 s at 50 Hz) per file")
    print(f"{'format':<10}{'size MB':>9}{'import samples/s':>18}{'raw read samples/s':>20}{'ratio':>8}")
    for fmt, (path, mapping, raw) in files.items():
        t_imp = _best(lambda path=path, mapping=mapping: import_flight(path, mapping_path=mapping))
        t_raw = _best(lambda path=path, raw=raw: raw(path))
        f = import_flight(path, mapping_path=mapping)
        assert f.n_samples == n
        size = path.stat().st_size / 1e6
        print(f"{fmt:<10}{size:>9.2f}{n / t_imp:>18,.0f}{n / t_raw:>20,.0f}{t_raw / t_imp:>8.2f}")
