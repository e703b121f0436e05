"""Runs: queries, state changes, storing flown results, reports. Database work only (no commit)."""

import uuid
from dataclasses import dataclass
from datetime import datetime
from typing import Any

import numpy as np
import zstandard
from sqlalchemy import ColumnElement, case, delete, func, select, update
from sqlalchemy.orm import Session

from backend.core.db import utcnow
from backend.core.errors import Conflict, NotFound
from backend.core.lru import Lru
from backend.runs.models import METRIC_COLUMNS, Run, RunEvent, RunSeries, RunStatus, RunTlog
from backend.runs.schemas import (
    CampaignDiagnosis,
    ChannelStats,
    ReportEvent,
    RunDiagnosis,
    RunReport,
    RunSort,
    SortOrder,
)
from backend.timeseries import service as ts
from sim_worker.diagnosis import evaluate, rules
from sim_worker.engine.result import RunResult
from sim_worker.specs.common import PHASE_ORDER, Outcome
from sim_worker.specs.results import (
    PLATFORM_EVENT_KINDS,
    EndReason,
    Event,
    EventKind,
    Metrics,
    RunAnalysis,
    RunSummary,
)
from sim_worker.specs.run import RunSpec


def get_run(*, session: Session, run_id: int) -> Run:
    """The run `run_id`, else 404."""
    run = session.get(Run, run_id)
    if run is None:
        raise NotFound("run", run_id)
    return run


def _sort_key(sort: RunSort) -> ColumnElement[Any]:
    """The SQL expression a run list sorts on: outcome by severity, phase in flight order, else the column."""
    if sort is RunSort.outcome:
        return case({o.value: i for i, o in enumerate(Outcome)}, value=Run.outcome)
    if sort is RunSort.phase:
        return case({p.value: i for i, p in enumerate(PHASE_ORDER)}, value=Run.phase)
    col: ColumnElement[Any] = getattr(Run, sort.value)
    return col


def _like_escaped(text: str) -> str:
    """`text` as a LIKE pattern matching itself (its `%`, `_` and `\\` taken literally), anywhere in a value."""
    return "%" + text.replace("\\", "\\\\").replace("%", "\\%").replace("_", "\\_") + "%"


def list_runs(
    *,
    session: Session,
    campaign_id: int | None = None,
    fault_id: str | None = None,
    fault_q: str | None = None,
    phase: str | None = None,
    outcome: str | None = None,
    status: str | None = None,
    sort: RunSort = RunSort.id,
    order: SortOrder = SortOrder.asc,
    offset: int = 0,
    limit: int = 100,
) -> tuple[list[Run], int]:
    """Runs matching the filters, sorted (runs without a value last, ties by id), one page, and the total count."""
    stmt = select(Run)
    if campaign_id is not None:
        stmt = stmt.where(Run.campaign_id == campaign_id)
    if fault_id is not None:
        stmt = stmt.where(Run.fault_id.is_(None) if fault_id in ("none", "baseline") else Run.fault_id == fault_id)
    if fault_q:
        stmt = stmt.where(func.lower(Run.fault_id).like(_like_escaped(fault_q.lower()), escape="\\"))
    if phase is not None:
        stmt = stmt.where(Run.phase == phase)
    if outcome is not None:
        stmt = stmt.where(Run.outcome == outcome)
    if status is not None:
        stmt = stmt.where(Run.status == status)
    total = session.scalar(select(func.count()).select_from(stmt.subquery())) or 0
    key = _sort_key(sort)
    # NULLs last in both directions on SQLite and PostgreSQL alike (they disagree on the default)
    ordered = key.desc() if order is SortOrder.desc else key.asc()
    tie = Run.id.desc() if order is SortOrder.desc else Run.id.asc()
    # by id alone there is no NULL to put last: the plain order lets the (campaign_id, id) index give the page
    by = (tie,) if sort is RunSort.id else (key.is_(None), ordered, tie)
    # the page's ids first, then their rows: sorting the campaign's narrow ids instead of its whole rows keeps a
    # deep page of a 10,000-run campaign as quick as the first (docs/deploy.md "Scale")
    page = stmt.with_only_columns(Run.id).order_by(*by).offset(offset).limit(limit).subquery()
    rows = session.scalars(select(Run).join(page, Run.id == page.c.id).order_by(*by))
    return list(rows), int(total)


def runs_of(*, session: Session, campaign_id: int, statuses: list[RunStatus] | None = None) -> list[Run]:
    """The runs of a campaign (in a status among `statuses`), in id order."""
    stmt = select(Run).where(Run.campaign_id == campaign_id)
    if statuses is not None:
        stmt = stmt.where(Run.status.in_([s.value for s in statuses]))
    return list(session.scalars(stmt.order_by(Run.id)))


def first_runs(*, session: Session, campaign_id: int) -> list[Run]:
    """The pending runs of a campaign that wait on no baseline (baselines, and fault runs without one)."""
    return list(
        session.scalars(
            select(Run).where(
                Run.campaign_id == campaign_id,
                Run.status == RunStatus.pending.value,
                Run.baseline_run_id.is_(None),
            )
        )
    )


def dependents_of(*, session: Session, baseline_id: int) -> list[Run]:
    """The pending fault runs waiting on the baseline `baseline_id`."""
    return list(
        session.scalars(select(Run).where(Run.baseline_run_id == baseline_id, Run.status == RunStatus.pending.value))
    )


def events_of(*, session: Session, run_id: int) -> list[RunEvent]:
    """The events of a run in time order."""
    return list(session.scalars(select(RunEvent).where(RunEvent.run_id == run_id).order_by(RunEvent.t_s, RunEvent.seq)))


def channel_names(*, session: Session, run_id: int) -> list[str]:
    """Names of a run's stored channels."""
    return list(session.scalars(select(RunSeries.channel).where(RunSeries.run_id == run_id).order_by(RunSeries.id)))


def next_event_seqs(*, session: Session, run_id: int, n: int = 1) -> int:
    """Take `n` sequence numbers for new events of a run; returns the first (the run's row serialises writers)."""
    end = session.execute(
        update(Run).where(Run.id == run_id).values(event_seq=Run.event_seq + n).returning(Run.event_seq)
    ).scalar_one()
    return int(end) - n


def add_event(
    *,
    session: Session,
    run_id: int,
    t_s: float,
    kind: EventKind,
    name: str,
    reason: str = "",
    data: dict[str, Any] | None = None,
) -> None:
    """Record one event of a run (also used for the platform's retry/cancel/error bookkeeping)."""
    seq = next_event_seqs(session=session, run_id=run_id)
    session.add(RunEvent(run_id=run_id, seq=seq, t_s=t_s, kind=kind.value, name=name, reason=reason, data=data or {}))


def store_result(*, session: Session, run: Run, result: RunResult) -> None:
    """Store a flown run's series and flight events (replacing any from an earlier attempt)."""
    columns = result.columns
    run.n_samples = int(np.asarray(columns["t_s"]).shape[0]) if "t_s" in columns else 0
    # a baseline is what its fault runs are judged against, read back from here (backend.taskqueue.service,
    # as the CLI reads its lossless Parquet): kept bit for bit so the judgements match (docs/timeseries.md)
    ts.store_columns(session=session, run_id=run.id, columns=columns, lossless=run.is_baseline)
    platform = [k.value for k in PLATFORM_EVENT_KINDS]
    session.execute(delete(RunEvent).where(RunEvent.run_id == run.id, RunEvent.kind.notin_(platform)))
    first = next_event_seqs(session=session, run_id=run.id, n=len(result.events))
    session.add_all(
        RunEvent(
            run_id=run.id,
            seq=first + i,
            t_s=ev.t_s,
            kind=ev.kind.value,
            name=ev.name,
            reason=ev.reason,
            data=ev.model_dump(mode="json")["data"],
        )
        for i, ev in enumerate(result.events)
    )
    run.end_reason = result.end_reason.value
    run.extra = dict(result.extra) or None


def _flight_event(e: RunEvent) -> Event:
    return Event(t_s=e.t_s, kind=EventKind(e.kind), name=e.name, reason=e.reason, data=e.data)


def flight_events_of(*, session: Session, run_ids: list[int]) -> dict[int, list[Event]]:
    """The flight events of each run (not the platform's retry/cancel/error bookkeeping), in one query."""
    platform = [k.value for k in PLATFORM_EVENT_KINDS]
    out: dict[int, list[Event]] = {rid: [] for rid in run_ids}
    if run_ids:
        rows = session.scalars(
            select(RunEvent)
            .where(RunEvent.run_id.in_(run_ids), RunEvent.kind.notin_(platform))
            .order_by(RunEvent.run_id, RunEvent.seq)
        )
        for e in rows:
            out[e.run_id].append(_flight_event(e))
    return out


def summary_row(
    *, run: Run, keys: dict[int, str], events: list[Event], timeseries: str | None = None
) -> dict[str, Any]:
    """A stored run as a row of the CLI's `summary.json` (`RunSummary`), the input of the core's reports;
    `keys` maps run ids to their keys (for the baseline's)."""
    analysis = _stored_analysis(run)
    summary = RunSummary(
        id=run.key,
        fault=run.fault,
        phase=run.phase,
        seed=run.seed,
        repetition=run.repetition,
        baseline_id=keys.get(run.baseline_run_id) if run.baseline_run_id is not None else None,
        outcome=Outcome(run.outcome) if run.outcome else Outcome.error,
        metrics=Metrics.model_validate(run.metrics or {}),
        events=events,
        error=run.error,
        wall_time_s=run.wall_time_s or 0.0,
        timeseries=timeseries,
        diagnosis=analysis.diagnosis if analysis is not None else None,
        signature=analysis.signature if analysis is not None else None,
        damage=analysis.damage if analysis is not None else None,
    )
    return summary.model_dump(mode="json")


def load_result(*, session: Session, run_id: int) -> RunResult | None:
    """A completed run rebuilt from the database as the RunResult it was stored from, else None."""
    run = session.get(Run, run_id)
    if run is None or run.status != RunStatus.completed.value or run.end_reason is None:
        return None
    cols = ts.load_columns(session=session, run_id=run_id)
    events = flight_events_of(session=session, run_ids=[run_id])[run_id]
    t = cols.get("t_s")
    return RunResult(
        spec=RunSpec.model_validate(run.spec),
        columns=cols,
        events=events,
        end_reason=EndReason(run.end_reason),
        end_time_s=float(t[-1]) if t is not None and t.size else 0.0,
        wall_time_s=run.wall_time_s or 0.0,
    )


def store_tlog(*, session: Session, run: Run, data: bytes) -> None:
    """Keep a HIL run's `.tlog` (replacing one from an earlier attempt)."""
    session.execute(delete(RunTlog).where(RunTlog.run_id == run.id))
    session.add(
        RunTlog(run_id=run.id, size=len(data), codec="zstd", data=zstandard.ZstdCompressor(level=3).compress(data))
    )


def tlog_size(*, session: Session, run_id: int) -> int | None:
    """Bytes of the run's `.tlog`, None when it has none."""
    return session.scalar(select(RunTlog.size).where(RunTlog.run_id == run_id))


def load_tlog(*, session: Session, run_id: int) -> bytes | None:
    """The run's `.tlog` bytes, None when it has none."""
    row = session.scalar(select(RunTlog).where(RunTlog.run_id == run_id))
    if row is None:
        return None
    return zstandard.ZstdDecompressor().decompress(row.data, max_output_size=max(row.size, 1))


def set_assessment(*, run: Run, outcome: Outcome, metrics: Metrics | None) -> None:
    """Record outcome and metrics, copying the headline metrics into indexed columns."""
    values = metrics.model_dump(mode="json") if metrics is not None else {}
    run.outcome = outcome.value
    run.metrics = values or None
    for name in METRIC_COLUMNS:
        setattr(run, name, values.get(name))


def set_analysis(*, run: Run, analysis: RunAnalysis | None) -> None:
    """Record the damage analysis of a judged run (None: not analysed)."""
    run.analysis = analysis.model_dump(mode="json") if analysis is not None else None


def mark_queued(*, session: Session, run: Run) -> str | None:
    """Give a pending (or lost running) run a fresh task id and mark it queued; its task id, else None."""
    task_id = uuid.uuid4().hex
    res = session.execute(
        update(Run)
        .where(Run.id == run.id, Run.status.in_([RunStatus.pending.value, RunStatus.running.value]))
        .values(status=RunStatus.queued.value, task_id=task_id, queued_at=utcnow(), attempt=Run.attempt + 1)
    )
    return task_id if getattr(res, "rowcount", 1) else None


def mark_running(*, run: Run, worker_name: str) -> None:
    """A worker took the run (its lease starts now)."""
    run.status = RunStatus.running.value
    run.worker_name = worker_name
    run.started_at = run.alive_at = utcnow()
    run.error = None


def lease_is_fresh(*, run: Run, now: datetime, stale_after_s: float) -> bool:
    """The process flying a running run refreshed its lease within `stale_after_s`."""
    return run.alive_at is not None and (now - run.alive_at).total_seconds() < stale_after_s


def refresh_lease(*, session: Session, run_id: int, task_id: str) -> bool:
    """The process flying run `run_id` for `task_id` is still at it; False when the run is no longer its own."""
    res = session.execute(
        update(Run)
        .where(Run.id == run_id, Run.task_id == task_id, Run.status == RunStatus.running.value)
        .values(alive_at=utcnow())
    )
    return bool(getattr(res, "rowcount", 1))


def unclaimed_runs(*, session: Session, queued_before: datetime) -> list[Run]:
    """Runs queued before `queued_before` that no worker has claimed yet, in id order."""
    return list(
        session.scalars(
            select(Run).where(Run.status == RunStatus.queued.value, Run.queued_at < queued_before).order_by(Run.id)
        )
    )


RESENT = "resent"  # the name of the retry event of a run whose message was sent again


def resend_counts(*, session: Session, run_ids: list[int]) -> dict[int, int]:
    """How many times each run's message was sent again (its `resent` retry events)."""
    if not run_ids:
        return {}
    rows = session.execute(
        select(RunEvent.run_id, func.count())
        .where(RunEvent.run_id.in_(run_ids), RunEvent.kind == EventKind.retry.value, RunEvent.name == RESENT)
        .group_by(RunEvent.run_id)
    )
    return {int(run_id): int(n) for run_id, n in rows}


def mark_resent(*, session: Session, run: Run, reason: str) -> str | None:
    """Give a still-unclaimed queued run a fresh task id (the old message, if it ever turns up, is stale) and
    record why; the new task id, else None (claimed or changed meanwhile). Not a new attempt: it never flew."""
    task_id = uuid.uuid4().hex
    res = session.execute(
        update(Run)
        .where(Run.id == run.id, Run.status == RunStatus.queued.value, Run.task_id == run.task_id)
        .values(task_id=task_id, queued_at=utcnow())
    )
    if not getattr(res, "rowcount", 1):
        return None
    add_event(session=session, run_id=run.id, t_s=0.0, kind=EventKind.retry, name=RESENT, reason=reason)
    return task_id


def mark_cancelled(*, session: Session, run: Run, reason: str, now: datetime) -> None:
    """Cancel a run that has not finished, with a `cancel` event naming the state it was in."""
    was = run.status
    run.status = RunStatus.cancelled.value
    run.finished_at = now
    run.error = f"cancelled: {reason}"
    add_event(session=session, run_id=run.id, t_s=0.0, kind=EventKind.cancel, name=was, reason=reason)


def mark_failed(*, session: Session, run: Run, reason: str) -> None:
    """Mark a run failed with `reason` (outcome `error`, an `error` event)."""
    run.status = RunStatus.failed.value
    run.error = reason
    run.outcome = Outcome.error.value
    run.finished_at = utcnow()
    add_event(session=session, run_id=run.id, t_s=0.0, kind=EventKind.error, name="failed", reason=reason)


def run_meta(run: Run) -> dict[str, Any]:
    """Identity of a run as written into exports."""
    return {
        "run_id": run.id,
        "campaign_id": run.campaign_id,
        "key": run.key,
        "fault": run.fault,
        "phase": run.phase,
        "seed": run.seed,
        "repetition": run.repetition,
        "outcome": run.outcome,
        "metrics": run.metrics,
    }


def run_report(*, session: Session, run: Run) -> RunReport:
    """A run's report: identity, fault, outcome, metrics, events, the baseline's figures beside them."""
    baseline = session.get(Run, run.baseline_run_id) if run.baseline_run_id else None
    report: dict[str, Any] = {
        **run_meta(run),
        "status": run.status,
        "error": run.error,
        "end_reason": run.end_reason,
        "wall_time_s": run.wall_time_s,
        "baseline": None
        if baseline is None
        else {"run_id": baseline.id, "outcome": baseline.outcome, "metrics": baseline.metrics},
        "events": [
            ReportEvent(t_s=e.t_s, kind=EventKind(e.kind), name=e.name, reason=e.reason)
            for e in events_of(session=session, run_id=run.id)
        ],
        "channels": [
            ChannelStats(channel=s.channel, n=s.n, min=s.vmin, max=s.vmax)
            for s in ts.list_channels(session=session, run_id=run.id)
        ],
    }
    return RunReport.model_validate(report)


# ------------------------------------------------------------------------------------------------ diagnosis


def _onsets(*, session: Session, run_ids: list[int]) -> dict[int, float]:
    """When each run's injected fault became active (its first `fault_onset` event)."""
    rows = session.execute(
        select(RunEvent.run_id, func.min(RunEvent.t_s))
        .where(RunEvent.run_id.in_(run_ids), RunEvent.kind == EventKind.fault_onset.value)
        .group_by(RunEvent.run_id)
    ).all()
    return {int(r): float(t) for r, t in rows}


def _stored_analysis(run: Run) -> RunAnalysis | None:
    """The run's stored analysis, None when it has none (not judged, or stored before runs kept it)."""
    return RunAnalysis.model_validate(run.analysis) if run.analysis is not None else None


def run_diagnosis(*, session: Session, run: Run) -> RunDiagnosis:
    """A run's stored damage analysis; 409 while the run has none (not finished, failed, cancelled)."""
    analysis = _stored_analysis(run)
    if analysis is None:
        why = "stored before runs kept their analysis" if run.status == RunStatus.completed.value else run.status
        raise Conflict(f"run {run.id} has no damage analysis ({why}): only completed runs are analysed")
    return RunDiagnosis(
        run_id=run.id,
        is_baseline=run.is_baseline,
        fault_id=run.fault_id,
        onset_s=_onsets(session=session, run_ids=[run.id]).get(run.id),
        diagnosis=analysis.diagnosis,
        signature=analysis.signature,
        error=analysis.error,
    )


def _impact(*, session: Session, run: Run, onset_s: float) -> tuple[float, float, float] | None:
    """The truth of where the run came down, from its stored series (for scoring the impact prediction)."""
    cols = ts.load_columns(session=session, run_id=run.id, channels=["north_m", "east_m"])
    if "north_m" not in cols or "east_m" not in cols:
        return None
    return evaluate.impact_truth(
        t_s=cols[ts.TIME],
        north_m=cols["north_m"],
        east_m=cols["east_m"],
        onset_s=onset_s,
        impacted=run.end_reason == EndReason.impact.value,
    )


@dataclass(frozen=True)
class _Scored:
    """A run as the campaign's diagnosis scores count it: its scoring case and diagnoser, or not analysed."""

    case: dict[str, Any] | None
    diagnoser: str | None


# A run's scoring case is fixed once it finished (its stored judgement, onset, series): kept per API process under
# the run's status, finish time and attempt, so that a 10,000-run campaign's scores are rebuilt from the runs that
# changed, not from every run's JSON and series (docs/deploy.md "Scale").
_SCORED: Lru[_Scored] = Lru(budget=200_000, weigh=lambda _: 1)
_SCORE_BATCH = 500


def forget_scoring_cases() -> None:
    """Drop the kept scoring cases (tests)."""
    _SCORED.clear()


def _score(*, session: Session, runs: list[Run]) -> dict[int, _Scored]:
    """The scoring cases of `runs` (stored judgement, onset, flight span or impact point)."""
    onsets = _onsets(session=session, run_ids=[r.id for r in runs])
    spans = {
        int(r): float(hi - lo)
        for r, lo, hi in session.execute(
            select(RunSeries.run_id, RunSeries.vmin, RunSeries.vmax).where(
                RunSeries.run_id.in_([r.id for r in runs if r.is_baseline]), RunSeries.channel == ts.TIME
            )
        ).all()
        if lo is not None and hi is not None
    }
    out: dict[int, _Scored] = {}
    for run in runs:
        analysis = _stored_analysis(run)
        judged = analysis.diagnosis if analysis is not None else None
        if run.status != RunStatus.completed.value or judged is None:
            out[run.id] = _Scored(case=None, diagnoser=None)
            continue
        if run.fault is None:
            scoring = evaluate.baseline_case(run_id=str(run.id), judged=judged, flight_s=spans.get(run.id, 0.0))
            out[run.id] = _Scored(case=scoring, diagnoser=judged.diagnoser)
            continue
        onset = onsets.get(run.id)
        gps = rules.component_of(str(run.fault["id"])) == "gps"
        impact = _impact(session=session, run=run, onset_s=onset) if gps and judged.prediction and onset else None
        scoring = evaluate.fault_case(
            run_id=str(run.id),
            fault=run.fault,
            onset_s=onset,
            judged=judged,
            signature_channels=analysis.signature if analysis is not None else None,
            impact=impact,
        )
        out[run.id] = _Scored(case=scoring, diagnoser=judged.diagnoser)
    return out


def campaign_diagnosis(*, session: Session, campaign_id: int, campaign_name: str) -> CampaignDiagnosis:
    """A campaign's diagnosis scores from its runs' STORED judgements, by the code of `uavsim diagnose evaluate`."""
    db = str(session.get_bind().engine.url)  # tests (and a re-pointed process) reuse run ids on another database
    stamps = session.execute(
        select(Run.id, Run.status, Run.finished_at, Run.attempt).where(Run.campaign_id == campaign_id).order_by(Run.id)
    ).all()
    scored: dict[int, _Scored] = {}
    missing: list[int] = []
    for rid, *state in stamps:
        kept = _SCORED.get(key=(db, rid), state=tuple(state))
        if kept is None:
            missing.append(rid)
        else:
            scored[rid] = kept
    state_of = {rid: tuple(state) for rid, *state in stamps}
    for k in range(0, len(missing), _SCORE_BATCH):
        ids = missing[k : k + _SCORE_BATCH]
        runs = list(session.scalars(select(Run).where(Run.id.in_(ids))))
        for rid, s in _score(session=session, runs=runs).items():
            scored[rid] = s
            _SCORED.put(key=(db, rid), state=state_of[rid], value=s)
    ordered = [scored[rid] for rid, *_ in stamps if rid in scored]
    cases = [s.case for s in ordered if s.case is not None]
    names = {s.diagnoser for s in ordered if s.diagnoser is not None}
    not_analysed = sum(1 for s in ordered if s.case is None)
    scores = evaluate.aggregate(cases, campaign=campaign_name, diagnoser=",".join(sorted(names)))
    return CampaignDiagnosis.model_validate({**scores, "campaign_id": campaign_id, "not_analysed": not_analysed})


def completed_counts(*, session: Session, campaign_id: int) -> tuple[int, int]:
    """How many of a campaign's runs completed: (baselines, fault runs)."""
    rows = session.execute(
        select(Run.is_baseline, func.count())
        .where(Run.campaign_id == campaign_id, Run.status == RunStatus.completed.value)
        .group_by(Run.is_baseline)
    ).all()
    counts = {bool(b): int(n) for b, n in rows}
    return counts.get(True, 0), counts.get(False, 0)
