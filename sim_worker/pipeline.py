"""The one run pipeline: fly -> assess -> analyse -> store, the same for every way a run is flown.

The local campaign runner (`sim_worker.campaign.runner`), the bench runner (`sim_worker.hil.bench`) and the
service's worker (`backend.taskqueue.service`) all call `run_pipeline`. They differ only in what they pass:

- `fly`: how the run flies (the built-in flight computer, a bench's link with MAVLink out, live frames);
- `baseline`: where the fault-free baseline comes from (a Parquet file, a run kept in memory, the
  database); it may say `BaselineNotReady`, and the run is judged later by `judge_stored`;
- `store`: where the record and the time series go (Parquet, Parquet + tlog, the database);
- `diagnoser`: which diagnoser the analysis judges with (the shipped one, or the service's default).

What comes out is a typed `RunRecord`. Queueing the runs that wait on a finished one is the caller's
scheduler: the local pool's `RunScheduler`, the service's `backend.flows.after_run`; a bench flies its
runs in order, baselines first.

Every failure becomes the record's `error` with outcome `error`, whichever step it came from; a flight
whose external flight computer went silent keeps its data up to the loss and is not assessed.
"""

import time
import traceback
from collections.abc import Callable

from pydantic import BaseModel, ConfigDict, Field

from sim_worker.analysis.assess import assess_run, fault_onset_s
from sim_worker.analysis.damage import damage_effect
from sim_worker.analysis.integrity import RunRefused
from sim_worker.diagnosis.evaluate import signature
from sim_worker.diagnosis.judge import diagnose
from sim_worker.diagnosis.model import Diagnoser
from sim_worker.diagnosis.observables import from_run
from sim_worker.diagnosis.shipped import default_diagnoser
from sim_worker.engine.result import RunResult
from sim_worker.engine.run import run_flight
from sim_worker.specs.common import Outcome
from sim_worker.specs.results import EndReason, Event, EventKind, Metrics, RunAnalysis
from sim_worker.specs.run import RunSpec

MAX_ERROR_CHARS = 2000
TRACEBACK_FRAMES = 8

Fly = Callable[[RunSpec], RunResult]


class BaselineNotReady(Exception):
    """Raised by a baseline source whose baseline has not been flown yet: the assessment waits."""


BaselineSource = Callable[[], RunResult | None]  # None: no baseline, the run is judged against its mission
# Where the analysis's diagnoser comes from, asked once the run is flown (the service's default may change
# meanwhile, and a diagnoser that cannot be loaded is the analysis's error, not the run's).
DiagnoserSource = Callable[[], Diagnoser]


class RunRecord(BaseModel):
    """What one run produced, besides its time series: the typed result of the pipeline."""

    model_config = ConfigDict(extra="forbid")
    id: str
    spec: RunSpec = Field(description="the run as flown (a bench flies at its own execution rates)")
    outcome: Outcome | None = Field(default=None, description="None: not judged (yet)")
    metrics: Metrics | None = None
    analysis: RunAnalysis | None = None
    events: list[Event] = Field(default_factory=list)
    end_reason: EndReason | None = None
    end_time_s: float = 0.0
    error: str | None = None
    traceback: str | None = None
    wall_time_s: float = 0.0
    extra: dict[str, float] = Field(default_factory=dict)
    timeseries: str | None = Field(default=None, description="where `store` put the time series")
    awaiting_baseline: bool = Field(default=False, description="flown and stored; judged once its baseline is")

    @property
    def flown(self) -> bool:
        """The flight ended (with or without an error afterwards) and recorded its time series."""
        return self.end_reason is not None

    @property
    def judged(self) -> bool:
        """The record has its final outcome."""
        return self.outcome is not None

    def fail(self, message: str, exc: BaseException | None = None) -> None:
        """Mark the run failed with `message` (and the traceback of `exc`)."""
        self.outcome = Outcome.error
        self.error = message if len(message) <= MAX_ERROR_CHARS else message[: MAX_ERROR_CHARS - 3] + "..."
        if exc is not None:
            self.traceback = "".join(traceback.format_exception(exc, limit=TRACEBACK_FRAMES))


def error_text(exc: BaseException) -> str:
    """One line naming an exception."""
    return f"{type(exc).__name__}: {exc}"


# ------------------------------------------------------------------------------------------------ steps


def fly_builtin(spec: RunSpec) -> RunResult:
    """Fly with the built-in flight computer, no live frames (the default `fly`)."""
    return run_flight(spec)


def link_lost_error(run: RunResult) -> str | None:
    """Why the run is an error because its flight computer went away, or None."""
    if run.end_reason is not EndReason.link_lost:
        return None
    lost = next((e for e in run.events if e.kind is EventKind.link), None)
    detail = f": {lost.reason}" if lost is not None and lost.reason else ""
    return f"flight-computer link lost at t={run.end_time_s:.2f} s{detail}"


def assess(*, run: RunResult, baseline: RunResult | None) -> tuple[Outcome, Metrics]:
    """The outcome class and metrics of a flown run against its baseline (docs/analysis.md)."""
    return assess_run(run=run, baseline=baseline, mission=run.spec.mission)


def analyse(
    *,
    run: RunResult,
    baseline: RunResult | None,
    outcome: Outcome,
    metrics: Metrics,
    diagnoser: DiagnoserSource = default_diagnoser,
) -> RunAnalysis | None:
    """The damage analysis of a flown, assessed run (docs/diagnosis.md): the judgement made from the run's own
    observables alone, and, for scoring only, whether its observables differ from its baseline's at all.

    Beside it, the damage effect (mission and platform against the airframe's limits, from the true state:
    it is the assessment of what happened, not part of the judgement).

    The analysis never fails the run: a judgement that cannot be made is the analysis's `error`."""
    out = RunAnalysis()
    onset = fault_onset_s(run)
    errors: list[str] = []
    try:
        obs = from_run(run)
        out.diagnosis = diagnose(obs, diagnoser())
        if baseline is not None and onset is not None:
            out.signature = signature(obs, from_run(baseline), onset)
    except Exception as exc:  # a bug or a log the analysis cannot read: say so, keep the flight's outcome
        errors.append(error_text(exc))
    detected = None
    if onset is not None and metrics.detection_time_s is not None:
        detected = onset + metrics.detection_time_s  # the flight computer's own detection first ...
    elif out.diagnosis is not None and out.diagnosis.detected:
        detected = out.diagnosis.detection_time_s  # ... else the analysis's
    try:
        out.damage = damage_effect(run=run, baseline=baseline, metrics=metrics, onset_s=onset, detected_at_s=detected)
    except Exception as exc:
        errors.append("damage effect: " + error_text(exc))
    out.error = "; ".join(errors) or None
    return out


def judge(
    record: RunRecord,
    run: RunResult,
    baseline: BaselineSource | None,
    diagnoser: DiagnoserSource = default_diagnoser,
) -> None:
    """Assess and analyse a flown run into `record`, unless it is an error, cancelled, or waits for its baseline."""
    lost = link_lost_error(run)
    if lost is not None:
        record.fail(lost)  # the data up to the loss is kept, the run is not assessed
        return
    if run.end_reason is EndReason.cancelled:
        return
    try:
        base = baseline() if baseline is not None else None
    except BaselineNotReady:
        record.awaiting_baseline = True
        return
    record.awaiting_baseline = False
    try:
        outcome, metrics = assess(run=run, baseline=base)
    except RunRefused as exc:
        record.fail(exc.reason)  # not a flight outcome (non-finite state, a fault that never started)
        return
    except Exception as exc:
        record.fail("assessment failed: " + error_text(exc), exc)
        return
    analysis = analyse(run=run, baseline=base, outcome=outcome, metrics=metrics, diagnoser=diagnoser)
    record.outcome, record.metrics, record.analysis = outcome, metrics, analysis


Store = Callable[[RunRecord, RunResult | None], None]  # may set record.timeseries; result None: not flown


def run_pipeline(
    spec: RunSpec,
    *,
    fly: Fly = fly_builtin,
    baseline: BaselineSource | None = None,
    store: Store | None = None,
    diagnoser: DiagnoserSource = default_diagnoser,
) -> RunRecord:
    """Fly `spec`, judge it against its baseline, store it; never raises for a failing run."""
    t0 = time.perf_counter()
    record = RunRecord(id=spec.id, spec=spec)
    result: RunResult | None = None
    try:
        result = fly(spec)
    except Exception as exc:
        record.fail(error_text(exc), exc)
    if result is not None:
        record.spec = result.spec
        record.events = list(result.events)
        record.end_reason = result.end_reason
        record.end_time_s = result.end_time_s
        record.extra = dict(result.extra)
        judge(record, result, baseline, diagnoser)
    record.wall_time_s = time.perf_counter() - t0
    if store is not None:
        try:
            store(record, result)
        except Exception as exc:
            record.fail("storing failed: " + error_text(exc), exc)
            record.timeseries = None
    return record


def judge_stored(record: RunRecord, run: RunResult, baseline: BaselineSource | None) -> RunRecord:
    """The deferred judgement of a run stored before its baseline was ready (a copy of `record`, judged)."""
    judged = record.model_copy(deep=True)
    judge(judged, run, baseline)
    return judged

