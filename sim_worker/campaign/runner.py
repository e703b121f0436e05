"""Run an expanded campaign locally on all cores and write `summary.json` plus one Parquet file per run.

Each run flies in a worker process (`ProcessPoolExecutor`, forkserver/spawn context): `run_flight`, then its
columns go to `runs/<id>.parquet` (t_s first; the run spec, events and end reason in the file's metadata
under `uavsim.run`, so a run can be re-read as a `RunResult`). Baselines are queued first. A fault run is
assessed against its baseline in the worker if the baseline's file is already there, else by a short
follow-up task once the baseline has finished; memory stays bounded to a couple of runs per worker.
A run that raises gets outcome `error` with the message; the campaign goes on.
"""

import json
import multiprocessing as mp
import os
import sys
import time
import traceback
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, Executor, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sim_worker.campaign.expand import PlannedRun, expand_campaign
from sim_worker.specs.campaign import CampaignSpec
from sim_worker.specs.common import OUTCOME_SEVERITY, PHASE_ORDER, Outcome
from sim_worker.specs.mission import MissionSpec
from sim_worker.specs.results import Event, Metrics, RunSummary
from sim_worker.specs.run import RunSpec

META_KEY = b"uavsim.run"
RUNS_DIR = "runs"
MAX_ATTEMPTS = 2  # a run whose worker process died is retried once in a fresh pool


# --------------------------------------------------------------------------------------- parquet


def write_run_parquet(result: Any, path: Path) -> None:
    """Write a RunResult's columns (t_s first) atomically, with spec/events/end reason as metadata."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    cols = result.columns
    names = ["t_s", *[c for c in cols if c != "t_s"]] if "t_s" in cols else list(cols)
    meta = {
        "spec": result.spec.model_dump(mode="json"),
        "events": [e.model_dump(mode="json") for e in result.events],
        "end_reason": result.end_reason,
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


def read_run_parquet(path: Path) -> Any:
    """Read a run written by `write_run_parquet` back into a RunResult."""
    import pyarrow.parquet as pq

    from sim_worker.engine.result import RunResult

    table = pq.read_table(path)
    meta = json.loads((table.schema.metadata or {}).get(META_KEY, b"{}"))
    columns = {n: table.column(n).to_numpy() for n in table.column_names}
    return RunResult(
        spec=RunSpec.model_validate(meta["spec"]),
        columns=columns,
        events=[Event.model_validate(e) for e in meta.get("events", [])],
        end_reason=str(meta.get("end_reason", "")),
        end_time_s=float(meta.get("end_time_s", 0.0)),
        wall_time_s=float(meta.get("wall_time_s", 0.0)),
        extra=dict(meta.get("extra", {})),
    )


# --------------------------------------------------------------------------------------- worker side


def _error_text(exc: BaseException) -> str:
    from sim_worker.analysis.integrity import RunRefused

    text = exc.reason if isinstance(exc, RunRefused) else f"{type(exc).__name__}: {exc}"
    return text if len(text) <= 2000 else text[:1997] + "..."


def _assessment_error(exc: BaseException) -> str:
    from sim_worker.analysis.integrity import RunRefused

    return _error_text(exc) if isinstance(exc, RunRefused) else "assessment failed: " + _error_text(exc)


def _assess(run: Any, baseline: Any, mission: MissionSpec) -> tuple[str, dict[str, Any]]:
    from sim_worker.analysis.assess import assess_run

    outcome, metrics = assess_run(run=run, baseline=baseline, mission=mission)
    return Outcome(outcome).value, metrics.model_dump(mode="json")


def fly_task(planned_json: str, out_dir: str) -> dict[str, Any]:
    """Worker: fly one planned run, write its Parquet, assess it if its baseline is ready."""
    planned = PlannedRun.model_validate_json(planned_json)
    runs = Path(out_dir) / RUNS_DIR
    path = runs / f"{planned.id}.parquet"
    t0 = time.perf_counter()
    res: dict[str, Any] = {"id": planned.id, "outcome": None, "metrics": None, "events": [], "error": None}
    try:
        from sim_worker.engine.run import run_flight

        result = run_flight(planned.run)
        write_run_parquet(result, path)
        res["timeseries"] = f"{RUNS_DIR}/{path.name}"
        res["events"] = [e.model_dump(mode="json") for e in result.events]
        res["end_reason"] = result.end_reason
    except Exception as exc:
        res["error"] = _error_text(exc)
        res["traceback"] = traceback.format_exc(limit=8)
        res["wall_time_s"] = time.perf_counter() - t0
        return res
    try:
        if planned.is_baseline or planned.baseline_id is None:
            res["outcome"], res["metrics"] = _assess(result, None, planned.run.mission)
        else:
            bpath = runs / f"{planned.baseline_id}.parquet"
            if bpath.exists():
                baseline = read_run_parquet(bpath)
                res["outcome"], res["metrics"] = _assess(result, baseline, planned.run.mission)
    except Exception as exc:
        res["error"] = _assessment_error(exc)
        res["traceback"] = traceback.format_exc(limit=8)
    res["wall_time_s"] = time.perf_counter() - t0
    return res


def assess_task(run_path: str, baseline_path: str | None) -> dict[str, Any]:
    """Worker: assess an already flown run against its baseline (None: baseline missing or failed)."""
    res: dict[str, Any] = {"outcome": None, "metrics": None, "error": None}
    try:
        run = read_run_parquet(Path(run_path))
        baseline = read_run_parquet(Path(baseline_path)) if baseline_path else None
        res["outcome"], res["metrics"] = _assess(run, baseline, run.spec.mission)
    except Exception as exc:
        res["error"] = _assessment_error(exc)
    return res


# --------------------------------------------------------------------------------------- report


@dataclass
class CampaignReport:
    """What a campaign produced: one summary per run, the fault x phase matrix and the counts."""

    spec: CampaignSpec
    runs: list[RunSummary]
    out_dir: Path | None = None
    wall_time_s: float = 0.0
    workers: int = 1
    matrix: dict[str, dict[str, str]] = field(default_factory=dict)
    matrix_counts: dict[str, dict[str, dict[str, int]]] = field(default_factory=dict)
    counts: dict[str, int] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not self.matrix:
            self.matrix, self.matrix_counts, self.counts = build_matrix(self.runs)

    @property
    def n_errors(self) -> int:
        """Runs whose outcome is `error`."""
        return sum(1 for r in self.runs if r.outcome == Outcome.error)

    def worst(self) -> Outcome | None:
        """The worst outcome of all runs (baselines included), None for an empty campaign."""
        if not self.runs:
            return None
        return max((r.outcome for r in self.runs), key=lambda o: OUTCOME_SEVERITY[o])

    def runs_at_or_worse(self, threshold: Outcome) -> list[RunSummary]:
        """Runs whose outcome is at least as severe as `threshold`."""
        level = OUTCOME_SEVERITY[threshold]
        return [r for r in self.runs if OUTCOME_SEVERITY[r.outcome] >= level]

    def exit_code(self, fail_on: Outcome | None = None) -> int:
        """0 ok; 1 a run errored; 3 `fail_on` given and a run's outcome is at or above it."""
        if self.n_errors:
            return 1
        if fail_on is not None and self.runs_at_or_worse(fail_on):
            return 3
        return 0

    def to_json(self) -> dict[str, Any]:
        """The content of summary.json."""
        return {
            "campaign": self.spec.model_dump(mode="json"),
            "runs": [r.model_dump(mode="json") for r in self.runs],
            "matrix": self.matrix,
            "matrix_counts": self.matrix_counts,
            "counts": self.counts,
            "n_runs": len(self.runs),
            "wall_time_s": self.wall_time_s,
            "workers": self.workers,
        }


def build_matrix(
    runs: list[RunSummary],
) -> tuple[dict[str, dict[str, str]], dict[str, dict[str, dict[str, int]]], dict[str, int]]:
    """fault id x phase -> worst outcome (and per-cell counts); counts of outcomes over all runs."""
    cells: dict[str, dict[str, list[Outcome]]] = {}
    for r in runs:
        if r.fault is None:
            continue
        fid = str(r.fault.get("id"))
        cells.setdefault(fid, {}).setdefault(r.phase or "", []).append(r.outcome)
    order = {p.value: i for i, p in enumerate(PHASE_ORDER)}
    matrix: dict[str, dict[str, str]] = {}
    matrix_counts: dict[str, dict[str, dict[str, int]]] = {}
    for fid, by_phase in cells.items():
        phases = sorted(by_phase, key=lambda p: order.get(p, len(order)))
        matrix[fid] = {}
        matrix_counts[fid] = {}
        for p in phases:
            outs = by_phase[p]
            matrix[fid][p] = max(outs, key=lambda o: OUTCOME_SEVERITY[o]).value
            matrix_counts[fid][p] = {o.value: outs.count(o) for o in Outcome if outs.count(o)}
    counts = {o.value: sum(1 for r in runs if r.outcome == o) for o in Outcome}
    return matrix, matrix_counts, counts


def matrix_phases(matrix: dict[str, dict[str, str]]) -> list[str]:
    """The matrix's columns, in flight order."""
    order = {p.value: i for i, p in enumerate(PHASE_ORDER)}
    found = {p for row in matrix.values() for p in row}
    return sorted(found, key=lambda p: order.get(p, len(order)))


# --------------------------------------------------------------------------------------- parent side


def _worker_init() -> None:
    """Worker start-up: JSBSim writes chatter to fd 1; send it to stderr so the CLI's stdout stays clean."""
    try:
        sys.stdout.flush()
        os.dup2(2, 1)
    except OSError:
        pass


_SINGLE_THREAD_ENV = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


_PRELOAD = ("sim_worker.campaign.runner", "sim_worker.engine.run", "sim_worker.analysis.assess")


def _mp_context() -> Any:
    """forkserver where there is one (workers fork from a server that has imported the engine once)."""
    if "forkserver" in mp.get_all_start_methods():
        ctx = mp.get_context("forkserver")
        ctx.set_forkserver_preload(list(_PRELOAD))
        return ctx
    return mp.get_context("spawn")


def _make_pool(n_workers: int) -> Executor:
    """The executor the runs fly on (a process pool; tests may swap in a thread pool)."""
    for name in _SINGLE_THREAD_ENV:  # one process per core: no BLAS thread pools on top
        os.environ.setdefault(name, "1")
    return ProcessPoolExecutor(max_workers=n_workers, mp_context=_mp_context(), initializer=_worker_init)


def _summary(planned: PlannedRun, res: dict[str, Any]) -> RunSummary:
    error = res.get("error")
    outcome = Outcome.error if error or res.get("outcome") is None else Outcome(res["outcome"])
    metrics = Metrics.model_validate(res["metrics"]) if res.get("metrics") else Metrics()
    return RunSummary(
        id=planned.id,
        fault=planned.fault,
        phase=planned.phase,
        seed=planned.run.seed,
        repetition=planned.repetition,
        baseline_id=planned.baseline_id,
        outcome=outcome,
        metrics=metrics,
        events=[Event.model_validate(e) for e in res.get("events", [])],
        error=error,
        wall_time_s=float(res.get("wall_time_s", 0.0)),
        timeseries=res.get("timeseries"),
    )


class _Progress:
    """A rich progress bar on stderr, or nothing."""

    def __init__(self, enabled: bool, total: int, name: str) -> None:
        self._p: Any = None
        self._task: Any = None
        if not enabled:
            return
        from rich.console import Console
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )

        self._p = Progress(
            TextColumn("[bold]{task.description}"),
            BarColumn(),
            MofNCompleteColumn(),
            TimeElapsedColumn(),
            TimeRemainingColumn(),
            TextColumn("{task.fields[status]}"),
            console=Console(stderr=True),
            transient=False,
        )
        self._p.start()
        self._task = self._p.add_task(name, total=total, status="")

    def advance(self, status: str) -> None:
        if self._p is not None:
            self._p.update(self._task, advance=1, status=status)

    def stop(self) -> None:
        if self._p is not None:
            self._p.stop()


def run_campaign(
    *,
    spec: CampaignSpec,
    out_dir: str | Path,
    workers: int | None = None,
    progress: bool = True,
    planned: list[PlannedRun] | None = None,
    on_run: Callable[[RunSummary], None] | None = None,
) -> CampaignReport:
    """Fly every planned run of `spec` on `workers` processes (default: all cores) and write the results.

    Writes `out_dir/campaign.json` (the spec as run), `out_dir/runs/<id>.parquet` and `out_dir/summary.json`.
    `planned` (default: `expand_campaign(spec)`) lets a caller run a subset; `on_run` is called in the
    parent as each run's summary is final.
    """
    t_start = time.perf_counter()
    out = Path(out_dir)
    (out / RUNS_DIR).mkdir(parents=True, exist_ok=True)
    plan = planned if planned is not None else expand_campaign(spec)
    # a re-run into the same folder must not assess against (or report) files of an earlier campaign
    (out / "summary.json").unlink(missing_ok=True)
    for p in plan:
        (out / RUNS_DIR / f"{p.id}.parquet").unlink(missing_ok=True)
    (out / "campaign.json").write_text(json.dumps(spec.model_dump(mode="json"), indent=2) + "\n")
    n_workers = max(1, min(workers or os.cpu_count() or 1, max(1, len(plan))))
    by_id = {p.id: p for p in plan}
    order = {p.id: i for i, p in enumerate(plan)}
    # baselines first, so that fault runs find them ready
    queue = [p for p in plan if p.is_baseline] + [p for p in plan if not p.is_baseline]

    done: dict[str, RunSummary] = {}
    flown: dict[str, dict[str, Any]] = {}  # fault runs flown but waiting for their baseline
    baseline_state: dict[str, str] = {}  # baseline id -> "ok" | "failed"
    attempts: dict[str, int] = {}
    bar = _Progress(progress, len(plan), spec.name)

    def finish(pid: str, res: dict[str, Any]) -> None:
        summary = _summary(by_id[pid], res)
        done[pid] = summary
        bar.advance(f"{pid}: {summary.outcome.value}")
        if on_run is not None:
            on_run(summary)

    pending_tasks: list[tuple[str, str, Any]] = [("fly", p.id, None) for p in queue]
    try:
        while pending_tasks:
            pending_tasks = _run_pool(
                pending_tasks, n_workers, out, by_id, done, flown, baseline_state, attempts, finish
            )
    finally:
        bar.stop()

    runs = [done[p.id] for p in sorted(plan, key=lambda p: order[p.id])]
    report = CampaignReport(
        spec=spec, runs=runs, out_dir=out, wall_time_s=time.perf_counter() - t_start, workers=n_workers
    )
    tmp = out / "summary.json.tmp"
    tmp.write_text(json.dumps(report.to_json(), indent=2) + "\n")
    os.replace(tmp, out / "summary.json")
    return report


def _run_pool(
    tasks: list[tuple[str, str, Any]],
    n_workers: int,
    out: Path,
    by_id: dict[str, PlannedRun],
    done: dict[str, RunSummary],
    flown: dict[str, dict[str, Any]],
    baseline_state: dict[str, str],
    attempts: dict[str, int],
    finish: Callable[[str, dict[str, Any]], None],
) -> list[tuple[str, str, Any]]:
    """Run tasks in one pool; returns the tasks to retry in a fresh pool if a worker process died."""
    runs_dir = out / RUNS_DIR
    futures: dict[Future[dict[str, Any]], tuple[str, str, Any]] = {}
    retry: list[tuple[str, str, Any]] = []

    with _make_pool(n_workers) as pool:

        def submit(task: tuple[str, str, Any]) -> None:
            kind, pid, arg = task
            if kind == "fly":
                attempts[pid] = attempts.get(pid, 0) + 1
                fut = pool.submit(fly_task, by_id[pid].model_dump_json(), str(out))
            else:
                fut = pool.submit(assess_task, str(runs_dir / f"{pid}.parquet"), arg)
            futures[fut] = task

        def schedule_assessment(pid: str) -> None:
            bid = by_id[pid].baseline_id
            assert bid is not None
            state = baseline_state[bid]
            bpath = str(runs_dir / f"{bid}.parquet") if state == "ok" else None
            submit(("assess", pid, bpath))

        def on_fly_result(pid: str, res: dict[str, Any]) -> None:
            planned = by_id[pid]
            if planned.is_baseline:
                baseline_state[pid] = "ok" if res.get("timeseries") else "failed"
                finish(pid, res)
                for wid in [w for w, r in flown.items() if by_id[w].baseline_id == pid]:
                    schedule_assessment(wid)
                return
            bid = planned.baseline_id
            if res.get("error") or res.get("outcome") is not None or bid is None or bid not in by_id:
                finish(pid, res)
                return
            flown[pid] = res
            if bid in baseline_state:
                schedule_assessment(pid)

        for task in tasks:
            submit(task)
        broken = False
        try:
            while futures and not broken:
                ready, _ = wait(list(futures), timeout=1.0, return_when=FIRST_COMPLETED)
                for fut in ready:
                    task = futures.pop(fut)
                    kind, pid, _arg = task
                    try:
                        res = fut.result()
                    except BrokenProcessPool:
                        broken = True
                        retry.append(task)
                        continue
                    except Exception as exc:  # pickling problems and the like
                        res = {"id": pid, "error": _error_text(exc)}
                    if kind == "fly":
                        on_fly_result(pid, res)
                    else:
                        merged = {**flown.pop(pid), **{k: v for k, v in res.items() if v is not None}}
                        if res.get("error"):
                            merged["error"] = res["error"]
                        finish(pid, merged)
        except KeyboardInterrupt:
            pool.shutdown(wait=False, cancel_futures=True)
            raise
        if broken:
            for fut, task in list(futures.items()):
                fut.cancel()
                retry.append(task)
            futures.clear()
    if not retry:
        return []
    again: list[tuple[str, str, Any]] = []
    for task in retry:
        kind, pid, _arg = task
        if kind == "fly" and attempts.get(pid, 0) >= MAX_ATTEMPTS:
            finish(pid, {"id": pid, "error": "worker process died while flying this run"})
            if by_id[pid].is_baseline:
                baseline_state[pid] = "failed"
                for wid in [w for w, r in flown.items() if by_id[w].baseline_id == pid]:
                    again.append(("assess", wid, None))
        else:
            again.append(task)
    print(f"warning: a worker process died; retrying {len(again)} task(s) in a fresh pool", file=sys.stderr)
    return again
