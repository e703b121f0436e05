"""Record and read the audit log."""

import csv
import io
import json
from collections.abc import Iterator
from datetime import datetime
from typing import Any

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from backend.audit.models import AuditEvent
from backend.auth.models import User

EXPORT_COLUMNS = ("id", "at", "actor_id", "actor", "actor_role", "action", "target_type", "target_id", "client")


def record(
    *,
    session: Session,
    action: str,
    actor: User | None,
    target_type: str = "",
    target_id: int | None = None,
    client: str | None = None,
    detail: dict[str, Any] | None = None,
    actor_name: str | None = None,
) -> AuditEvent:
    """Add one audit event to the session (committed with the action it records)."""
    ev = AuditEvent(
        action=action,
        actor_id=actor.id if actor is not None else None,
        actor=(actor.username if actor is not None else (actor_name or ""))[:100],
        actor_role=actor.role if actor is not None else "",
        target_type=target_type,
        target_id=target_id,
        client=(client or "")[:100],
        detail=detail or {},
    )
    session.add(ev)
    return ev


def _filtered(
    *,
    action: str | None,
    actor: str | None,
    target_type: str | None,
    target_id: int | None,
    since: datetime | None,
    until: datetime | None,
) -> Any:
    stmt = select(AuditEvent)
    if action:
        stmt = stmt.where(AuditEvent.action == action if "." in action else AuditEvent.action.like(f"{action}.%"))
    if actor:
        stmt = stmt.where(AuditEvent.actor == actor)
    if target_type:
        stmt = stmt.where(AuditEvent.target_type == target_type)
    if target_id is not None:
        stmt = stmt.where(AuditEvent.target_id == target_id)
    if since is not None:
        stmt = stmt.where(AuditEvent.at >= since)
    if until is not None:
        stmt = stmt.where(AuditEvent.at < until)
    return stmt


def list_events(
    *,
    session: Session,
    action: str | None = None,
    actor: str | None = None,
    target_type: str | None = None,
    target_id: int | None = None,
    since: datetime | None = None,
    until: datetime | None = None,
    offset: int = 0,
    limit: int = 100,
) -> tuple[list[AuditEvent], int]:
    """Audit events matching the filters (action: exact, or a prefix such as `campaign`), newest first."""
    stmt = _filtered(action=action, actor=actor, target_type=target_type, target_id=target_id, since=since, until=until)
    total = session.scalar(select(func.count()).select_from(stmt.subquery())) or 0
    rows = session.scalars(stmt.order_by(AuditEvent.id.desc()).offset(offset).limit(limit))
    return list(rows), int(total)


def export_rows(*, session_factory: Any, fmt: str, batch: int = 1000, **filters: Any) -> Iterator[bytes]:
    """The matching events, oldest first, as CSV or JSON lines, read and written in batches."""
    last_id = 0
    first = True
    while True:
        with session_factory() as s:
            stmt = _filtered(**filters).where(AuditEvent.id > last_id).order_by(AuditEvent.id).limit(batch)
            rows = list(s.scalars(stmt))
        if fmt == "csv" and first:
            yield (",".join([*EXPORT_COLUMNS, "detail"]) + "\r\n").encode()
        first = False
        if not rows:
            return
        buf = io.StringIO()
        if fmt == "csv":
            w = csv.writer(buf)
            for r in rows:
                w.writerow([*(_cell(getattr(r, c)) for c in EXPORT_COLUMNS), json.dumps(r.detail, sort_keys=True)])
        else:
            for r in rows:
                rec = {c: _cell(getattr(r, c)) for c in EXPORT_COLUMNS}
                rec["detail"] = r.detail
                buf.write(json.dumps(rec, sort_keys=True) + "\n")
        yield buf.getvalue().encode()
        last_id = rows[-1].id


def _cell(v: Any) -> Any:
    return v.isoformat() if isinstance(v, datetime) else v
