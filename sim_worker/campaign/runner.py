"""Run an expanded campaign locally on all cores and write `summary.json` plus one Parquet file per run.

Each run goes through the one run pipeline (`sim_worker.pipeline.run_pipeline`) in a worker process
(`ProcessPoolExecutor`, forkserver/spawn context); its columns go to `runs/<id>.parquet`
(`sim_worker.engine.parquet`). `RunScheduler` queues the baselines first. A fault run is judged against
its baseline in the worker if the baseline's file is already there, else by a short follow-up task once
the baseline is done; memory stays bounded to a couple of runs per worker. A run that fails gets outcome
`error` with the message; the campaign goes on. A worker process that dies is replaced: its run is
retried once in a fresh pool.
"""

import multiprocessing as mp
import os
import sys
import time
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, Executor, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from contextlib import nullcontext
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

from sim_worker.campaign.critical_runs import run_critical
from sim_worker.campaign.expand import PlannedRun, expand_campaign
from sim_worker.campaign.output import prepare, relative, run_file, write_critical, write_summary
from sim_worker.campaign.report import CampaignReport, summary_of
from sim_worker.engine.parquet import read_run_parquet, write_run_parquet
from sim_worker.engine.result import RunResult
from sim_worker.pipeline import BaselineNotReady, BaselineSource, RunRecord, error_text, judge_stored, run_pipeline
from sim_worker.specs.campaign import CampaignSpec
from sim_worker.specs.critical import CriticalReport
from sim_worker.specs.results import RunSummary

MAX_ATTEMPTS = 2  # a run whose worker process died is retried once in a fresh pool

# --------------------------------------------------------------------------------------- worker side


def _parquet_baseline(out: Path, planned: PlannedRun, wait_for_it: bool) -> BaselineSource | None:
    """The baseline as its Parquet file: not ready while the file is not there (when it is in the plan)."""
    if planned.is_baseline or planned.baseline_id is None or not wait_for_it:
        return None
    path = run_file(out, planned.baseline_id)

    def load() -> RunResult:
        if not path.exists():
            raise BaselineNotReady(planned.baseline_id)
        return read_run_parquet(path)

    return load


def _parquet_store(out: Path, path: Path) -> Callable[[RunRecord, RunResult | None], None]:
    def store(record: RunRecord, result: RunResult | None) -> None:
        if result is not None:
            write_run_parquet(result, path)
            record.timeseries = relative(out, path)

    return store


def fly_task(planned: PlannedRun, out_dir: str, baseline_in_plan: bool) -> RunRecord:
    """Worker: one planned run through the pipeline, stored as its Parquet file."""
    out = Path(out_dir)
    return run_pipeline(
        planned.run,
        baseline=_parquet_baseline(out, planned, baseline_in_plan),
        store=_parquet_store(out, run_file(out, planned.id)),
    )


def judge_task(record: RunRecord, run_path: str, baseline_path: str | None) -> RunRecord:
    """Worker: judge a stored run whose baseline is now done (`baseline_path` None: the baseline failed)."""
    try:
        run = read_run_parquet(Path(run_path))
    except Exception as exc:
        failed = record.model_copy(deep=True)
        failed.fail("assessment failed: " + error_text(exc), exc)
        return failed
    return judge_stored(record, run, (lambda: read_run_parquet(Path(baseline_path))) if baseline_path else None)


# --------------------------------------------------------------------------------------- parent side


def _worker_init() -> None:
    """Worker start-up: JSBSim writes chatter to fd 1; send it to stderr so the CLI's stdout stays clean."""
    try:
        sys.stdout.flush()
        os.dup2(2, 1)
    except OSError:
        pass


_SINGLE_THREAD_ENV = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
_PRELOAD = ("sim_worker.campaign.runner",)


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


class _Progress:
    """A rich progress bar on stderr, or nothing."""

    def __init__(self, enabled: bool, total: int, name: str) -> None:
        self._p: Progress | None = None
        self._task: Any = None
        if not enabled:
            return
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


@dataclass(frozen=True)
class _Task:
    """One unit of work for the pool: fly a run, or judge a flown run against its now finished baseline."""

    kind: Literal["fly", "judge"]
    run_id: str


class RunScheduler:
    """Flies a plan on a process pool and keeps the state between tasks: which baselines are done, which
    fault runs wait for theirs, how often each run was attempted, the final summaries."""

    def __init__(
        self,
        plan: list[PlannedRun],
        out: Path,
        n_workers: int,
        on_done: Callable[[RunSummary], None],
        stored_baselines: frozenset[str] = frozenset(),
        pool: Executor | None = None,
    ):
        self.by_id = {p.id: p for p in plan}
        self.stored_baselines = stored_baselines  # flown earlier into `out` (a search's later rounds)
        # a caller's pool, kept open across plans (warm workers); a retry after it broke gets a fresh one
        self._shared_pool = pool
        self.pool_broke = False
        self.out = out
        self.n_workers = n_workers
        self.on_done = on_done
        self.done: dict[str, RunSummary] = {}
        self.waiting: dict[str, RunRecord] = {}  # fault runs flown before their baseline was done
        self.baseline_ok: dict[str, bool] = {}  # baseline id -> its time series is stored
        self.attempts: dict[str, int] = {}
        self._pool: Executor | None = None
        self._futures: dict[Future[RunRecord], _Task] = {}

    def run(self) -> dict[str, RunSummary]:
        """Fly every run (baselines first), retrying in a fresh pool if a worker process dies."""
        plan = sorted(self.by_id.values(), key=lambda p: not p.is_baseline)  # stable: plan order otherwise
        tasks = [_Task("fly", p.id) for p in plan]
        while tasks:
            tasks = self._round(tasks)
        return self.done

    # -- one pool
    def _round(self, tasks: list[_Task]) -> list[_Task]:
        """Run tasks in one pool; returns the tasks to retry in a fresh pool if a worker process died."""
        retry: list[_Task] = []
        shared, self._shared_pool = self._shared_pool, None
        with nullcontext(shared) if shared is not None else _make_pool(self.n_workers) as pool:
            self._pool = pool
            for task in tasks:
                self._submit(task)
            try:
                while self._futures and not retry:
                    ready, _ = wait(list(self._futures), timeout=1.0, return_when=FIRST_COMPLETED)
                    for fut in ready:
                        task = self._futures.pop(fut)
                        try:
                            record = fut.result()
                        except BrokenProcessPool:
                            retry.append(task)
                            continue
                        except Exception as exc:  # pickling problems and the like
                            record = self._failed(task, error_text(exc))
                        self._on_record(task, record)
            except KeyboardInterrupt:
                pool.shutdown(wait=False, cancel_futures=True)
                raise
            if retry:
                for fut, task in list(self._futures.items()):
                    fut.cancel()
                    retry.append(task)
                self._futures.clear()
        self._pool = None
        if retry and shared is not None:
            self.pool_broke = True
        return self._after_broken_pool(retry) if retry else []

    def _submit(self, task: _Task) -> None:
        assert self._pool is not None
        planned = self.by_id[task.run_id]
        fut: Future[RunRecord]
        if task.kind == "fly":
            self.attempts[task.run_id] = self.attempts.get(task.run_id, 0) + 1
            bid = planned.baseline_id
            in_plan = bid is not None and (bid in self.by_id or bid in self.stored_baselines)
            fut = self._pool.submit(fly_task, planned, str(self.out), in_plan)
        else:
            bid = planned.baseline_id
            assert bid is not None
            bpath = str(run_file(self.out, bid)) if self.baseline_ok.get(bid) else None
            run_path = str(run_file(self.out, task.run_id))
            fut = self._pool.submit(judge_task, self.waiting[task.run_id], run_path, bpath)
        self._futures[fut] = task

    def _failed(self, task: _Task, message: str) -> RunRecord:
        if task.kind == "judge":
            record = self.waiting[task.run_id].model_copy(deep=True)
            record.fail("assessment failed: " + message)
            return record
        record = RunRecord(id=task.run_id, spec=self.by_id[task.run_id].run)
        record.fail(message)
        return record

    # -- results
    def _on_record(self, task: _Task, record: RunRecord) -> None:
        planned = self.by_id[task.run_id]
        if task.kind == "judge":
            self.waiting.pop(task.run_id, None)
            self._finish(planned, record)
        elif planned.is_baseline:
            self._baseline_done(planned, ok=record.timeseries is not None)
            self._finish(planned, record)
        elif record.awaiting_baseline:
            self.waiting[task.run_id] = record
            if planned.baseline_id in self.baseline_ok:  # the baseline ended while this run flew
                self._submit(_Task("judge", task.run_id))
        else:
            self._finish(planned, record)

    def _baseline_done(self, baseline: PlannedRun, *, ok: bool) -> None:
        self.baseline_ok[baseline.id] = ok
        for wid in [w for w in self.waiting if self.by_id[w].baseline_id == baseline.id]:
            self._submit(_Task("judge", wid))

    def _finish(self, planned: PlannedRun, record: RunRecord) -> None:
        summary = summary_of(planned, record)
        self.done[planned.id] = summary
        self.on_done(summary)

    def _after_broken_pool(self, retry: list[_Task]) -> list[_Task]:
        again: list[_Task] = []
        judge_now: list[PlannedRun] = []
        for task in retry:
            if task.kind == "fly" and self.attempts.get(task.run_id, 0) >= MAX_ATTEMPTS:
                planned = self.by_id[task.run_id]
                self._finish(planned, self._failed(task, "worker process died while flying this run"))
                if planned.is_baseline:
                    self.baseline_ok[planned.id] = False
                    judge_now.append(planned)
            else:
                again.append(task)
        for baseline in judge_now:
            waiting = [_Task("judge", w) for w in self.waiting if self.by_id[w].baseline_id == baseline.id]
            again += [t for t in waiting if t not in again]
        print(f"warning: a worker process died; retrying {len(again)} task(s) in a fresh pool", file=sys.stderr)
        return again


def _search(
    spec: CampaignSpec,
    out: Path,
    n_workers: int,
    runs: list[RunSummary],
    pool: Executor | None,
    on_run: Callable[[RunSummary], None] | None,
    progress: bool,
) -> tuple[CriticalReport, list[RunSummary]]:
    """The campaign's critical-amplitude searches, each round on `pool` (kept warm) against the stored baselines."""
    stored = frozenset(r.id for r in runs if r.fault is None and r.timeseries is not None)
    shared: list[Executor | None] = [pool]

    def fly_plan(probes: list[PlannedRun]) -> dict[str, RunSummary]:
        report_run = on_run or (lambda _s: None)
        rounds = RunScheduler(probes, out, n_workers, report_run, stored_baselines=stored, pool=shared[0])
        done = rounds.run()
        if rounds.pool_broke:
            shared[0] = None  # the later rounds make their own pools
        return done

    baselines = sum(1 for r in runs if r.fault is None)
    return run_critical(spec=spec, out=out, fly_plan=fly_plan, baseline_runs=baselines, progress=progress)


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

    Writes `out_dir/campaign.json` (the spec as run), `out_dir/runs/<id>.parquet` and `out_dir/summary.json`;
    lines with a `critical` search are searched after the plan (sharing its baselines) and their result goes
    to `out_dir/critical.json` and `critical` in summary.json (sim_worker.campaign.critical_runs).
    `planned` (default: `expand_campaign(spec)`) lets a caller run a subset; `on_run` is called in the
    parent as each run's summary is final.
    """
    t_start = time.perf_counter()
    out = Path(out_dir)
    plan = planned if planned is not None else expand_campaign(spec)
    prepare(out, spec, plan)
    searching = bool(spec.searched_lines())
    n_workers = max(1, workers or os.cpu_count() or 1)
    if not searching:  # a search flies more runs than the plan (its baselines) holds
        n_workers = min(n_workers, max(1, len(plan)))
    bar = _Progress(progress, len(plan), spec.name)

    def on_done(summary: RunSummary) -> None:
        bar.advance(f"{summary.id}: {summary.outcome.value}")
        if on_run is not None:
            on_run(summary)

    with _make_pool(n_workers) as pool:
        scheduler = RunScheduler(plan, out, n_workers, on_done, pool=pool)
        try:
            done = scheduler.run()
        finally:
            bar.stop()
        runs = [done[p.id] for p in plan]
        critical = None
        if searching:
            critical, probe_runs = _search(
                spec, out, n_workers, runs, None if scheduler.pool_broke else pool, on_run, progress
            )
            runs += probe_runs
            write_critical(out, critical.model_dump(mode="json"))
    report = CampaignReport(
        spec=spec,
        runs=runs,
        out_dir=out,
        wall_time_s=time.perf_counter() - t_start,
        workers=n_workers,
        critical=critical.model_dump(mode="json") if critical is not None else None,
    )
    write_summary(out, report.to_json())
    return report
