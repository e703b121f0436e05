"""Runs: queries, storing results, reports."""

from typing import Any

import numpy as np
from sqlalchemy import func, select
from sqlalchemy.orm import Session

from backend.core.errors import NotFound
from backend.runs.models import METRIC_COLUMNS, Run, RunEvent, RunSeries, RunTlog
from backend.timeseries import service as ts


def get_run(*, session: Session, run_id: int) -> Run:
    """The run `run_id`, else 404."""
    run = session.get(Run, run_id)
    if run is None:
        raise NotFound("run", run_id)
    return run


def list_runs(
    *,
    session: Session,
    campaign_id: int | None = None,
    fault_id: str | None = None,
    phase: str | None = None,
    outcome: str | None = None,
    status: str | None = None,
    offset: int = 0,
    limit: int = 100,
) -> tuple[list[Run], int]:
    """Runs matching the filters, one page, and the total count."""
    stmt = select(Run)
    if campaign_id is not None:
        stmt = stmt.where(Run.campaign_id == campaign_id)
    if fault_id is not None:
        stmt = stmt.where(Run.fault_id.is_(None) if fault_id in ("none", "baseline") else Run.fault_id == fault_id)
    if phase is not None:
        stmt = stmt.where(Run.phase == phase)
    if outcome is not None:
        stmt = stmt.where(Run.outcome == outcome)
    if status is not None:
        stmt = stmt.where(Run.status == status)
    total = session.scalar(select(func.count()).select_from(stmt.subquery())) or 0
    rows = session.scalars(stmt.order_by(Run.id).offset(offset).limit(limit))
    return list(rows), int(total)


def events_of(*, session: Session, run_id: int) -> list[RunEvent]:
    """The events of a run in time order."""
    return list(session.scalars(select(RunEvent).where(RunEvent.run_id == run_id).order_by(RunEvent.t_s, RunEvent.seq)))


def channel_names(*, session: Session, run_id: int) -> list[str]:
    """Names of a run's stored channels."""
    return list(session.scalars(select(RunSeries.channel).where(RunSeries.run_id == run_id).order_by(RunSeries.id)))


def add_event(
    *,
    session: Session,
    run_id: int,
    t_s: float,
    kind: str,
    name: str,
    reason: str = "",
    data: dict[str, Any] | None = None,
) -> None:
    """Record one event of a run (also used for retry/cancel bookkeeping)."""
    seq = session.scalar(select(func.count()).where(RunEvent.run_id == run_id)) or 0
    session.add(RunEvent(run_id=run_id, seq=int(seq), t_s=t_s, kind=kind, name=name, reason=reason, data=data or {}))


def store_result(
    *,
    session: Session,
    run: Run,
    columns: dict[str, np.ndarray],
    events: list[dict[str, Any]],
) -> None:
    """Store a flown run's series and events (replacing any from an earlier attempt)."""
    run.n_samples = int(np.asarray(columns["t_s"]).shape[0]) if "t_s" in columns else 0
    ts.store_columns(session=session, run_id=run.id, columns=columns)
    session.query(RunEvent).filter(RunEvent.run_id == run.id, RunEvent.kind.notin_(["retry", "cancel"])).delete()
    for i, ev in enumerate(events):
        session.add(
            RunEvent(
                run_id=run.id,
                seq=1000 + i,
                t_s=float(ev.get("t_s", 0.0)),
                kind=str(ev.get("kind", "")),
                name=str(ev.get("name", "")),
                reason=str(ev.get("reason", "")),
                data=dict(ev.get("data") or {}),
            )
        )


def store_tlog(*, session: Session, run: Run, data: bytes) -> None:
    """Keep a HIL run's `.tlog` (replacing one from an earlier attempt)."""
    import zstandard

    session.query(RunTlog).filter(RunTlog.run_id == run.id).delete()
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
    import zstandard

    return zstandard.ZstdDecompressor().decompress(row.data, max_output_size=max(row.size, 1))


def set_assessment(*, session: Session, run: Run, outcome: str, metrics: dict[str, Any]) -> None:
    """Record outcome and metrics, copying the headline metrics into indexed columns."""
    run.outcome = outcome
    run.metrics = metrics
    for name in METRIC_COLUMNS:
        value = metrics.get(name)
        setattr(run, name, value)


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


def run_report(*, session: Session, run: Run) -> dict[str, Any]:
    """A run's report: identity, fault, outcome, metrics, events, the baseline's figures beside them."""
    baseline = session.get(Run, run.baseline_run_id) if run.baseline_run_id else None
    stats = [
        {"channel": s.channel, "n": s.n, "min": s.vmin, "max": s.vmax}
        for s in ts.list_channels(session=session, run_id=run.id)
    ]
    return {
        **run_meta(run),
        "status": run.status,
        "error": run.error,
        "end_reason": run.end_reason,
        "wall_time_s": run.wall_time_s,
        "baseline": None
        if baseline is None
        else {"run_id": baseline.id, "outcome": baseline.outcome, "metrics": baseline.metrics},
        "events": [
            {"t_s": e.t_s, "kind": e.kind, "name": e.name, "reason": e.reason}
            for e in events_of(session=session, run_id=run.id)
        ],
        "channels": stats,
    }
