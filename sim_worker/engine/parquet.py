"""A flown run as one Parquet file: the columns (`t_s` first) with the spec, events and end in its metadata.

The file is self-contained: `read_run_parquet` gives back the `RunResult` it was written from, so a run can
be assessed against a baseline flown in another process.
"""

import json
import os
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from sim_worker.engine.result import RunResult
from sim_worker.specs.results import EndReason, Event
from sim_worker.specs.run import RunSpec

META_KEY = b"uavsim.run"


def write_run_parquet(result: RunResult, path: Path) -> None:
    """Write a RunResult's columns (t_s first) atomically, with spec/events/end reason as metadata."""
    cols = result.columns
    names = ["t_s", *[c for c in cols if c != "t_s"]] if "t_s" in cols else list(cols)
    meta = {
        "spec": result.spec.model_dump(mode="json"),
        "events": [e.model_dump(mode="json") for e in result.events],
        "end_reason": result.end_reason.value,
        "end_time_s": result.end_time_s,
        "wall_time_s": result.wall_time_s,
        "extra": result.extra,
    }
    table = pa.table({n: np.asarray(cols[n]) for n in names})
    table = table.replace_schema_metadata({META_KEY: json.dumps(meta).encode()})
    tmp = path.with_suffix(".parquet.tmp")
    # dictionary encoding only pays for codes/flags; on float signals it costs 4x the write time for nothing
    coded = [n for n in names if not np.issubdtype(np.asarray(cols[n]).dtype, np.floating)]
    pq.write_table(table, tmp, compression="zstd", use_dictionary=coded)
    os.replace(tmp, path)


def read_run_parquet(path: Path) -> RunResult:
    """Read a run written by `write_run_parquet` back into a RunResult."""
    table = pq.read_table(path)
    meta = json.loads((table.schema.metadata or {}).get(META_KEY, b"{}"))
    columns = {n: table.column(n).to_numpy() for n in table.column_names}
    return RunResult(
        spec=RunSpec.model_validate(meta["spec"]),
        columns=columns,
        events=[Event.model_validate(e) for e in meta.get("events", [])],
        end_reason=EndReason(meta["end_reason"]),
        end_time_s=float(meta.get("end_time_s", 0.0)),
        wall_time_s=float(meta.get("wall_time_s", 0.0)),
        extra=dict(meta.get("extra", {})),
    )
