"""Reports and data sets of stored runs: the core's run damage report, campaign report and data-set export
(sim_worker/reports/, sim_worker/datasets/), fed from the database instead of a campaign folder
(docs/reports.md, docs/datasets.md). Rendering is synchronous: the routes call it from FastAPI's threadpool."""

import io
import queue
import shutil
import tempfile
import threading
import time
import zipfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from backend.campaigns.models import Campaign
from backend.core.config import get_settings
from backend.core.db import new_session
from backend.core.errors import APIError, Conflict
from backend.flights.service import Compared
from backend.reports.schemas import DatasetFormat, ReportFormat
from backend.runs import service as run_service
from backend.runs.export import write_campaign_folder
from backend.runs.models import Run, RunStatus
from sim_worker.campaign.statistics import campaign_statistics
from sim_worker.datasets.export import export_dataset
from sim_worker.reports.campaign import campaign_report, write_csv
from sim_worker.reports.run import run_report
from sim_worker.reports.validation import compare_report

CHUNK = 1 << 20
# the runs a campaign report counts: completed ones, and failed ones as `error` (as the CLI's summary does)
_REPORTED = (RunStatus.completed.value, RunStatus.failed.value)
# pyplot's figure registry is global and not thread-safe: one report is drawn at a time (the data is read
# outside the lock); it also keeps concurrent reports from taking every core of the API
_DRAWING = threading.Lock()


def run_report_file(*, session: Session, run: Run, fmt: ReportFormat) -> bytes:
    """The run's damage report (html or pdf) against its baseline; 409 until the run completed."""
    result = run_service.load_result(session=session, run_id=run.id)
    if result is None or not result.columns:
        raise Conflict(f"run {run.id} is {run.status}: a damage report needs a completed run with its series")
    base_run = session.get(Run, run.baseline_run_id) if run.baseline_run_id is not None else None
    baseline = run_service.load_result(session=session, run_id=base_run.id) if base_run is not None else None
    keys = {base_run.id: base_run.key} if base_run is not None else {}
    row = run_service.summary_row(run=run, keys=keys, events=result.events)
    row["id"] = f"{run.id} ({run.key})"  # the platform's id first: what the UI and the API call the run
    with _DRAWING:
        return run_report(row, result, baseline, fmt=fmt.value)


def flight_compare_report_file(*, compared: Compared, fmt: ReportFormat) -> bytes:
    """The validation report (html or pdf) of a flight compared with a run or another flight
    (docs/flights.md §10): inputs, alignment, metrics per channel, overlays."""
    with _DRAWING:
        return compare_report(
            compared.a_cols, compared.b_cols, compared.comparison, a=compared.a, b=compared.b, fmt=fmt.value
        )


def _check_size(*, campaign: Campaign, limit: int, setting: str, what: str) -> None:
    if campaign.n_runs > limit:
        raise APIError(
            413,
            f"campaign {campaign.id} has {campaign.n_runs} runs; {what} covers at most {limit} (UAVSIM_{setting})",
            field="campaign_id",
        )


def campaign_rows(*, session: Session, campaign: Campaign) -> list[dict[str, Any]]:
    """The campaign's finished runs as `summary.json` rows (no series loaded); 409 while none has finished,
    413 above UAVSIM_MAX_REPORT_RUNS."""
    _check_size(campaign=campaign, limit=get_settings().MAX_REPORT_RUNS, setting="MAX_REPORT_RUNS", what="a report")
    every = run_service.runs_of(session=session, campaign_id=campaign.id)
    runs = [r for r in every if r.status in _REPORTED]
    if not any(r.status == RunStatus.completed.value for r in runs):
        raise Conflict(f"campaign {campaign.id} ({campaign.status}) has no completed run yet: nothing to report")
    keys = {r.id: r.key for r in every}
    events = run_service.flight_events_of(session=session, run_ids=[r.id for r in runs])
    return [run_service.summary_row(run=r, keys=keys, events=events[r.id]) for r in runs]


def campaign_report_file(*, session: Session, campaign: Campaign, fmt: ReportFormat) -> bytes:
    """The campaign report (html or pdf), or its tables as a zip of CSV files (csv)."""
    rows = campaign_rows(session=session, campaign=campaign)
    if fmt is ReportFormat.csv:
        buf = io.BytesIO()
        with tempfile.TemporaryDirectory(prefix="uavsim-report-") as tmp, zipfile.ZipFile(buf, "w") as zf:
            for path in write_csv(campaign_statistics(rows), Path(tmp)):
                zf.write(path, arcname=f"campaign_{campaign.id}/{path.name}")
        return buf.getvalue()
    source = f"platform campaign {campaign.id}, {len(rows)} finished of {campaign.n_runs} runs ({campaign.status})"
    with _DRAWING:
        return campaign_report(rows, spec=campaign.spec, name=campaign.name, source=source, fmt=fmt.value)


def check_dataset(*, session: Session, campaign: Campaign) -> None:
    """Refuse a data set before its download starts: 413 above UAVSIM_MAX_DATASET_RUNS, 409 without a
    completed run with series (once the body streams, an error can no longer be an answer)."""
    _check_size(campaign=campaign, limit=get_settings().MAX_DATASET_RUNS, setting="MAX_DATASET_RUNS", what="a data set")
    n = session.scalar(
        select(func.count()).where(
            Run.campaign_id == campaign.id, Run.status == RunStatus.completed.value, Run.n_samples > 0
        )
    )
    if not n:
        raise Conflict(f"campaign {campaign.id} ({campaign.status}) has no completed run with a time series yet")


class _Pipe(io.RawIOBase):
    """A write-only sink the zip is written into and the response drains (zipfile handles unseekable output)."""

    def __init__(self) -> None:
        self.buf = bytearray()

    def writable(self) -> bool:
        return True

    def write(self, b: Any) -> int:
        self.buf += b
        return len(b)

    def take(self) -> bytes:
        out = bytes(self.buf)
        self.buf.clear()
        return out


def new_scratch() -> Path:
    """A temporary folder for one data-set download."""
    return Path(tempfile.mkdtemp(prefix="uavsim-dataset-"))


def remove_scratch(path: Path) -> None:
    """Remove a download's temporary folder (the response's background task: it runs when the download ends,
    whole or dropped by the client, whatever becomes of the body's generator)."""
    shutil.rmtree(path, ignore_errors=True)


class _Dropped(Exception):
    """The download was dropped: the export stops at its next run."""


class _Export:
    """One data-set export in a thread of its own, reporting a line per run; whichever of the export and the
    download ends last removes the temporary folder (the download's end may come from the garbage collector on
    the event loop's thread, which must not wait for the export)."""

    def __init__(
        self, *, scratch: Path, campaign_id: int, spec: dict[str, Any], fmt: DatasetFormat, window_s: float | None
    ) -> None:
        self.scratch, self.campaign_id, self.spec, self.fmt, self.window_s = scratch, campaign_id, spec, fmt, window_s
        self.root = f"campaign_{campaign_id}_dataset"
        self.lines: queue.Queue[str | BaseException | None] = queue.Queue()  # None: done
        self._lock = threading.Lock()
        self._dropped = self._finished = False
        self.thread = threading.Thread(target=self._run, name=f"dataset-{campaign_id}", daemon=True)

    def _progress(self, what: str, t0: float) -> Any:
        def progress(run_key: str, fraction: float) -> None:
            if self._dropped:
                raise _Dropped()
            self.lines.put(f"{time.perf_counter() - t0:7.1f} s  {what} {fraction:6.1%}  {run_key}\n")

        return progress

    def _run(self) -> None:
        t0 = time.perf_counter()
        try:
            with new_session() as s:  # the body outlives the request's session
                folder = write_campaign_folder(
                    session=s,
                    campaign_id=self.campaign_id,
                    spec=self.spec,
                    out=self.scratch / "campaign",
                    progress=self._progress("read", t0),
                )
            out = self.scratch / self.root
            done = export_dataset(
                folder, out, fmt=self.fmt.value, window_s=self.window_s, progress=self._progress("export", t0)
            )
            shutil.rmtree(folder)  # the intermediate folder: half the disk, no longer needed
            self.lines.put(
                f"{time.perf_counter() - t0:7.1f} s  done: {done.runs} runs, {done.samples} samples, "
                f"{done.windows} windows, {done.bytes / 1e6:.1f} MB, sha256 {done.content_sha256}\n"
            )
            self.lines.put(None)
        except BaseException as exc:  # handed to the body, which ends the log with it
            self.lines.put(exc)
        finally:
            with self._lock:
                self._finished = True
                if self._dropped:
                    shutil.rmtree(self.scratch, ignore_errors=True)

    def drop(self) -> None:
        """The download ended (whole or not): stop the export, and remove the folder unless it still runs."""
        with self._lock:
            self._dropped = True
            if self._finished or not self.thread.is_alive():
                shutil.rmtree(self.scratch, ignore_errors=True)


def stream_dataset(
    *, scratch: Path, campaign_id: int, spec: dict[str, Any], fmt: DatasetFormat, window_s: float | None
) -> Iterator[bytes]:
    """The campaign's labelled data set (`export_dataset` of its runs written as the CLI's folder into
    `scratch`) as a zip, yielded in chunks. Its first entry, `export-log.txt`, grows by a line per run while the
    data set is written: the download starts at once, and a proxy never sees a silent connection."""
    job = _Export(scratch=scratch, campaign_id=campaign_id, spec=spec, fmt=fmt, window_s=window_s)
    pipe = _Pipe()
    failed = False
    try:
        job.thread.start()
        # stored, not deflated: the Parquet/HDF5 files are compressed already
        with zipfile.ZipFile(pipe, "w", compression=zipfile.ZIP_STORED) as zf:
            with zf.open(f"{job.root}/export-log.txt", "w", force_zip64=True) as log:
                log.write(f"uavsim data set of campaign {campaign_id}, {fmt.value}, window_s {window_s}\n".encode())
                yield pipe.take()
                while (item := job.lines.get()) is not None:
                    if isinstance(item, BaseException):
                        failed = True
                        log.write(f"FAILED: {type(item).__name__}: {item}\n".encode())
                        break
                    log.write(item.encode())
                    yield pipe.take()
            yield pipe.take()
            out = scratch / job.root
            for path in [] if failed else sorted(p for p in out.rglob("*") if p.is_file()):
                arcname = f"{job.root}/{path.relative_to(out).as_posix()}"
                with path.open("rb") as src, zf.open(arcname, "w", force_zip64=True) as dst:
                    while chunk := src.read(CHUNK):
                        dst.write(chunk)
                        yield pipe.take()
        yield pipe.take()
    finally:
        job.drop()
