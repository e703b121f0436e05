"""Exports of runs and campaigns as data sets: CSV, Parquet, HDF5, MATLAB .mat, streamed in chunks."""

import io
import json
import tempfile
from collections.abc import Callable, Iterator
from enum import StrEnum
from pathlib import Path
from typing import Any

import h5py
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from scipy.io import savemat
from sqlalchemy import select
from sqlalchemy.orm import Session

from backend.runs.models import Run, RunStatus
from backend.runs.service import load_result, summary_row
from sim_worker.campaign.output import relative, run_file, write_summary
from sim_worker.engine.columns import MODE_NAMES, PHASE_NAMES
from sim_worker.engine.parquet import write_run_parquet

CHUNK = 1 << 20
LABEL_NAMES: dict[str, tuple[str, ...]] = {"phase": PHASE_NAMES, "mode": MODE_NAMES}


class ExportFormat(StrEnum):
    """Export file formats."""

    csv = "csv"
    parquet = "parquet"
    hdf5 = "hdf5"
    mat = "mat"


MEDIA = {
    ExportFormat.csv: "text/csv",
    ExportFormat.parquet: "application/vnd.apache.parquet",
    ExportFormat.hdf5: "application/x-hdf5",
    ExportFormat.mat: "application/x-matlab-data",
}
# the 200 response of an export route in the OpenAPI document: a file in one of the formats
EXPORT_RESPONSES: dict[int | str, dict[str, object]] = {
    200: {"content": {media: {} for media in MEDIA.values()}, "description": "the time series as a file"}
}
SUFFIX = {
    ExportFormat.csv: "csv",
    ExportFormat.parquet: "parquet",
    ExportFormat.hdf5: "h5",
    ExportFormat.mat: "mat",
}

# (run meta, columns) loaded lazily, one run at a time, so a campaign export never holds every run in memory
RunLoader = Callable[[], Iterator[tuple[dict[str, Any], dict[str, np.ndarray]]]]


def _csv_rows(meta: dict[str, Any], cols: dict[str, np.ndarray], *, header: bool, with_run: bool) -> Iterator[bytes]:
    names = list(cols)
    if header:
        yield (",".join((["run_id"] if with_run else []) + names) + "\n").encode()
    if not names:
        return
    # the integer-coded labels are written as their names: a CSV carries no key to decode them with
    named = {n: np.asarray(LABEL_NAMES[n]) for n in names if n in LABEL_NAMES}
    fmt = ["%s" if n in named else "%.10g" for n in names]
    prefix = f"{meta['run_id']}," if with_run else ""
    step = 5000
    n_rows = len(cols[names[0]])
    for i in range(0, n_rows, step):
        mat = np.empty((min(step, n_rows - i), len(names)), dtype=object if named else np.float64)
        for j, n in enumerate(names):
            chunk = np.asarray(cols[n][i : i + step])
            mat[:, j] = named[n][chunk.astype(np.int64)] if n in named else chunk.astype(np.float64)
        buf = io.StringIO()
        np.savetxt(buf, mat, delimiter=",", fmt=fmt)
        text = buf.getvalue()
        if prefix:
            text = "".join(prefix + line + "\n" for line in text.splitlines())
        yield text.encode()


def _arrow_table(meta: dict[str, Any], cols: dict[str, np.ndarray], with_run: bool) -> Any:

    n = len(next(iter(cols.values()))) if cols else 0
    arrays = {"run_id": pa.array(np.full(n, meta["run_id"], dtype=np.int64))} if with_run else {}
    arrays.update({k: pa.array(np.asarray(v)) for k, v in cols.items()})
    return pa.table(arrays)


def _stream_file(write: Callable[[Any], None]) -> Iterator[bytes]:
    with tempfile.TemporaryFile() as fh:
        write(fh)
        fh.seek(0)
        while chunk := fh.read(CHUNK):
            yield chunk


def stream_export(fmt: ExportFormat, runs: RunLoader, *, campaign: dict[str, Any] | None = None) -> Iterator[bytes]:
    """Yield the export file in chunks. A campaign export holds every run (a `run_id` column or group)."""
    many = campaign is not None
    if fmt is ExportFormat.csv:
        first = True
        for meta, cols in runs():
            yield from _csv_rows(meta, cols, header=first, with_run=many)
            first = False
        return
    if fmt is ExportFormat.parquet:

        def write_parquet(fh: Any) -> None:
            writer: pq.ParquetWriter | None = None
            schema: pa.Schema | None = None
            for meta, cols in runs():
                table = _arrow_table(meta, cols, many)
                if writer is None:
                    schema = table.schema.with_metadata({"uavsim": json.dumps(campaign if many else meta, default=str)})
                    writer = pq.ParquetWriter(fh, schema, compression="zstd")
                assert schema is not None
                table = table.select([f.name for f in schema if f.name in table.column_names])
                if table.schema.names != schema.names:
                    continue  # a run with a different channel set cannot share one Parquet table
                writer.write_table(table.cast(schema))
            if writer is not None:
                writer.close()

        yield from _stream_file(write_parquet)
        return
    if fmt is ExportFormat.hdf5:

        def write_h5(fh: Any) -> None:
            with h5py.File(fh, "w") as f:
                if many:
                    f.attrs["campaign"] = json.dumps(campaign, default=str)
                for meta, cols in runs():
                    g = f.create_group(f"run_{meta['run_id']}") if many else f
                    g.attrs["meta"] = json.dumps(meta, default=str)
                    for k, v in cols.items():
                        g.create_dataset(k, data=np.asarray(v), compression="gzip", compression_opts=1)

        yield from _stream_file(write_h5)
        return

    def write_mat(fh: Any) -> None:
        data: dict[str, Any] = {}
        for meta, cols in runs():
            entry: dict[str, Any] = {k: np.asarray(v) for k, v in cols.items()}
            entry["meta_json"] = json.dumps(meta, default=str)
            if many:
                data[f"run_{meta['run_id']}"] = entry
            else:
                data = entry
        if many:
            data["campaign_json"] = json.dumps(campaign, default=str)
        savemat(fh, data, do_compression=True, long_field_names=True)

    yield from _stream_file(write_mat)


# -------------------------------------------------------------------------------- campaign output folder
def write_campaign_folder(
    *,
    session: Session,
    campaign_id: int,
    spec: dict[str, Any],
    out: Path,
    progress: Callable[[str, float], None] | None = None,
) -> Path:
    """A campaign's completed runs as the CLI's output folder (`summary.json` + `runs/<key>.parquet`), the
    input of the core's diagnoser training and evaluation (docs/diagnosis.md §7). Runs that did not complete
    have no series and are left out, as the CLI leaves out runs that errored."""
    runs = list(
        session.scalars(
            select(Run).where(Run.campaign_id == campaign_id, Run.status == RunStatus.completed.value).order_by(Run.id)
        )
    )
    keys = {r.id: r.key for r in runs}
    (out / "runs").mkdir(parents=True, exist_ok=True)
    rows: list[dict[str, Any]] = []
    for i, run in enumerate(runs):
        result = load_result(session=session, run_id=run.id)
        if result is not None and result.columns:
            path = run_file(out, run.key)
            write_run_parquet(result, path)
            rows.append(summary_row(run=run, keys=keys, events=result.events, timeseries=relative(out, path)))
            session.expire(run)  # drop what was loaded: one run's series in memory at a time
        if progress is not None:
            progress(run.key, (i + 1) / len(runs))
    write_summary(out, {"campaign": spec, "runs": rows, "platform_campaign_id": campaign_id})
    return out
