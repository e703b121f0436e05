"""The audit log for admins: list (filtered, paginated) and export (CSV or JSON lines, streamed)."""

from datetime import datetime
from enum import StrEnum
from typing import Annotated

from fastapi import APIRouter, Query
from fastapi.responses import StreamingResponse

from backend.api.deps import MAX_ID, AdminUser, OffsetQuery, SessionDep
from backend.audit import service
from backend.audit.schemas import AuditEventOut, AuditPage
from backend.core.db import new_session

router = APIRouter(prefix="/audit", tags=["audit"])

ActionQuery = Annotated[
    str | None,
    Query(max_length=50, pattern=r"^[a-z_]+(\.[a-z_]+)?$", description="an action (campaign.start) or a prefix"),
]
ActorQuery = Annotated[str | None, Query(max_length=100, description="user name")]
TargetQuery = Annotated[str | None, Query(max_length=30, pattern=r"^[a-z_]+$", description="campaign, user, ...")]
TargetIdQuery = Annotated[int | None, Query(ge=1, le=MAX_ID)]


class AuditFormat(StrEnum):
    """Export formats of the audit log."""

    csv = "csv"
    jsonl = "jsonl"


@router.get("", response_model=AuditPage)
def list_audit(
    session: SessionDep,
    _: AdminUser,
    action: ActionQuery = None,
    actor: ActorQuery = None,
    target_type: TargetQuery = None,
    target_id: TargetIdQuery = None,
    since: datetime | None = None,
    until: datetime | None = None,
    offset: OffsetQuery = 0,
    limit: Annotated[int, Query(ge=1, le=1000)] = 100,
) -> AuditPage:
    """Audited actions, newest first (admin): who created, started, cancelled, deleted what; user, role and
    token changes; sign-ins and failed sign-ins."""
    rows, total = service.list_events(
        session=session,
        action=action,
        actor=actor,
        target_type=target_type,
        target_id=target_id,
        since=since,
        until=until,
        offset=offset,
        limit=limit,
    )
    return AuditPage(items=[AuditEventOut.model_validate(r) for r in rows], total=total, offset=offset, limit=limit)


@router.get(
    "/export",
    response_class=StreamingResponse,
    responses={200: {"content": {"text/csv": {}, "application/x-ndjson": {}}, "description": "the audit log"}},
)
def export_audit(
    _: AdminUser,
    format: AuditFormat = AuditFormat.csv,
    action: ActionQuery = None,
    actor: ActorQuery = None,
    target_type: TargetQuery = None,
    target_id: TargetIdQuery = None,
    since: datetime | None = None,
    until: datetime | None = None,
) -> StreamingResponse:
    """The audit log, oldest first, as CSV or JSON lines (admin), streamed in batches."""
    rows = service.export_rows(
        session_factory=new_session,
        fmt=format.value,
        action=action,
        actor=actor,
        target_type=target_type,
        target_id=target_id,
        since=since,
        until=until,
    )
    media = "text/csv" if format is AuditFormat.csv else "application/x-ndjson"
    name = f"audit.{'csv' if format is AuditFormat.csv else 'jsonl'}"
    return StreamingResponse(rows, media_type=media, headers={"Content-Disposition": f'attachment; filename="{name}"'})
