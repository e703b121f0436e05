"""A flight on disk like a run's output: `<dir>/flight.parquet` (columns, `t_s` first, meta+events in its
metadata) and `<dir>/flight.json` (the same meta, for people and tools that do not read Parquet).

`load_record` reads either a flight (its dir or Parquet) or a run's Parquet (`uavsim run --out`), so the
validation tools take both.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from sim_worker.engine.parquet import META_KEY as RUN_KEY
from sim_worker.engine.parquet import read_run_parquet
from sim_worker.flights.record import Flight, FlightImportError, FlightMeta
from sim_worker.specs.results import Event

META_KEY = b"uavsim.flight"
FLIGHT_FILE = "flight.parquet"
META_FILE = "flight.json"


def write_flight(flight: Flight, out_dir: Path) -> Path:
    """Write a flight into `out_dir` atomically; the Parquet path."""
    out_dir.mkdir(parents=True, exist_ok=True)
    names = ["t_s", *[c for c in flight.columns if c != "t_s"]]
    meta = {"meta": flight.meta.model_dump(mode="json"), "events": [e.model_dump(mode="json") for e in flight.events]}
    table = pa.table({n: np.asarray(flight.columns[n], dtype=np.float64) for n in names})
    table = table.replace_schema_metadata({META_KEY: json.dumps(meta).encode()})
    path = out_dir / FLIGHT_FILE
    tmp = path.with_suffix(".parquet.tmp")
    pq.write_table(table, tmp, compression="zstd", use_dictionary=False)
    os.replace(tmp, path)
    tmp_meta = out_dir / (META_FILE + ".tmp")
    tmp_meta.write_text(json.dumps(meta, indent=2), encoding="utf-8")
    os.replace(tmp_meta, out_dir / META_FILE)
    return path


def read_flight(path: Path) -> Flight:
    """A flight written by `write_flight` (its dir or its Parquet file)."""
    p = Path(path)
    if p.is_dir():
        p = p / FLIGHT_FILE
    if not p.is_file():
        raise FlightImportError(f"{path}: no flight record ({FLIGHT_FILE})")
    table = pq.read_table(p)
    raw = (table.schema.metadata or {}).get(META_KEY)
    if raw is None:
        raise FlightImportError(f"{p}: not a flight record (no {META_KEY.decode()} metadata)")
    meta = json.loads(raw)
    return Flight(
        meta=FlightMeta.model_validate(meta["meta"]),
        columns={n: table.column(n).to_numpy() for n in table.column_names},
        events=[Event.model_validate(e) for e in meta.get("events", [])],
    )


@dataclass
class Record:
    """Columns and events of a run or a flight, as the validation tools read them."""

    name: str
    kind: str  # "run" | "flight"
    columns: dict[str, np.ndarray]
    events: list[Event] = field(default_factory=list)
    rate_hz: float = 50.0


def load_record(path: Path) -> Record:
    """A run's Parquet file, or a flight's dir/Parquet, as a Record."""
    p = Path(path)
    meta: dict[bytes, bytes] = {}
    if p.is_file():
        try:
            meta = pq.read_schema(p).metadata or {}
        except (pa.ArrowInvalid, OSError) as exc:
            raise FlightImportError(f"{path}: neither a run nor a flight record (not Parquet)") from exc
    if p.is_dir() or META_KEY in meta:
        f = read_flight(p)
        return Record(name=f.meta.name, kind="flight", columns=f.columns, events=f.events, rate_hz=f.meta.rate_hz)
    if not p.is_file():
        raise FlightImportError(f"{path}: no such file or directory")
    try:
        if RUN_KEY not in meta:
            raise FlightImportError(f"{path}: neither a run nor a flight record")
        r = read_run_parquet(p)
    except (pa.ArrowInvalid, OSError) as exc:
        raise FlightImportError(f"{path}: not a Parquet record ({exc})") from exc
    return Record(
        name=r.spec.id, kind="run", columns=r.columns, events=list(r.events), rate_hz=r.spec.execution.record_rate_hz
    )
