"""Diagnosers: list, train from campaigns, upload, evaluate, choose the default, download, delete."""

import re
from typing import Annotated

from fastapi import APIRouter, Path, Query, Request
from fastapi.responses import Response

from backend import flows
from backend.api.deps import MAX_ID, AuditDep, CurrentUser, OffsetQuery, OperatorUser, SessionDep
from backend.diagnosers import service
from backend.diagnosers.schemas import DiagnoserList, DiagnoserOut, EvaluateBody, TrainBody

router = APIRouter(prefix="/diagnosers", tags=["diagnosers"])

# 0 is the built-in diagnoser (no row); trained ones count from 1
DiagnoserId = Annotated[int, Path(ge=0, le=MAX_ID, description="0: the built-in diagnoser")]
SKOPS: dict[int | str, dict[str, object]] = {
    200: {"content": {"application/octet-stream": {}}, "description": "the diagnoser's skops file"}
}
NAME_PATTERN = r"^[^\x00-\x1f\x7f]+$"


def _out(session: SessionDep, diagnoser_id: int) -> DiagnoserOut:
    if diagnoser_id == service.BUILTIN_ID:
        return service.builtin_out(is_default=service.default_row_id(session=session) is None)
    return service.diagnoser_out(service.get_diagnoser(session=session, diagnoser_id=diagnoser_id))


@router.get("", response_model=DiagnoserList)
def list_diagnosers(
    session: SessionDep,
    _: CurrentUser,
    offset: OffsetQuery = 0,
    limit: Annotated[int, Query(ge=1, le=200)] = 50,
) -> DiagnoserList:
    """The built-in diagnoser first, then the trained ones, newest first."""
    builtin = [] if offset > 0 else [service.builtin_out(is_default=service.default_row_id(session=session) is None)]
    rows, total = service.list_diagnosers(session=session, offset=max(0, offset - 1), limit=limit - len(builtin))
    items = builtin + [service.diagnoser_out(r) for r in rows]
    return DiagnoserList(items=items, total=total + 1, offset=offset, limit=limit)


@router.post("", response_model=DiagnoserOut, status_code=202)
def train_diagnoser(session: SessionDep, user: OperatorUser, body: TrainBody, audit: AuditDep) -> DiagnoserOut:
    """Train a diagnoser from finished campaigns (a worker's job: poll `progress` and `status`)."""
    row = flows.train_diagnoser(session=session, name=body.name, campaign_ids=body.campaign_ids, user=user)
    audit("diagnoser.create", target_type="diagnoser", target_id=row.id, name=row.name, campaigns=body.campaign_ids)
    return service.diagnoser_out(row)


@router.post(
    "/upload",
    response_model=DiagnoserOut,
    status_code=201,
    openapi_extra={
        "requestBody": {
            "required": True,
            "content": {"application/octet-stream": {"schema": {"type": "string", "format": "binary"}}},
        }
    },
)
async def upload_diagnoser(
    request: Request,
    session: SessionDep,
    user: OperatorUser,
    audit: AuditDep,
    name: Annotated[str, Query(min_length=1, max_length=200, pattern=NAME_PATTERN)],
) -> DiagnoserOut:
    """Add a diagnoser file trained elsewhere (`uavsim diagnose train`); a file that is not one is 422 `file`."""
    data = await request.body()
    row = service.add_file(session=session, name=name, data=data, user=user)
    audit("diagnoser.upload", target_type="diagnoser", target_id=row.id, name=row.name, sha256=row.sha256)
    return service.diagnoser_out(row)


@router.get("/{diagnoser_id}", response_model=DiagnoserOut)
def get_diagnoser(session: SessionDep, _: CurrentUser, diagnoser_id: DiagnoserId) -> DiagnoserOut:
    """A diagnoser with its training account and evaluations."""
    return _out(session, diagnoser_id)


@router.get("/{diagnoser_id}/file", response_class=Response, responses=SKOPS)
def download_diagnoser(session: SessionDep, _: CurrentUser, diagnoser_id: DiagnoserId) -> Response:
    """The skops file (`uavsim diagnose run --model FILE` reads it)."""
    if diagnoser_id == service.BUILTIN_ID:
        data, name = service.builtin_file(), "default"
    else:
        row = service.get_diagnoser(session=session, diagnoser_id=diagnoser_id)
        data, name = service.file_of(row=row), row.name
    safe = re.sub(r"[^A-Za-z0-9_.-]+", "_", name)[:100] or "diagnoser"
    return Response(
        data,
        media_type="application/octet-stream",
        headers={"Content-Disposition": f'attachment; filename="{safe}.skops"'},
    )


@router.post("/{diagnoser_id}/evaluate", response_model=DiagnoserOut, status_code=202)
def evaluate_diagnoser(
    session: SessionDep, _: OperatorUser, diagnoser_id: DiagnoserId, body: EvaluateBody, audit: AuditDep
) -> DiagnoserOut:
    """Score the diagnoser on a finished campaign (a worker's job: poll `evaluation`)."""
    row = service.get_diagnoser(session=session, diagnoser_id=diagnoser_id)
    flows.evaluate_diagnoser(session=session, row=row, campaign_id=body.campaign_id)
    audit("diagnoser.evaluate", target_type="diagnoser", target_id=row.id, campaign_id=body.campaign_id)
    return service.diagnoser_out(row)


@router.post("/{diagnoser_id}/default", response_model=DiagnoserOut)
def make_default(session: SessionDep, _: OperatorUser, diagnoser_id: DiagnoserId, audit: AuditDep) -> DiagnoserOut:
    """Analyse new runs with this diagnoser (0: back to the built-in one)."""
    builtin = diagnoser_id == service.BUILTIN_ID
    row = None if builtin else service.get_diagnoser(session=session, diagnoser_id=diagnoser_id)
    service.set_default(session=session, row=row)
    audit("diagnoser.default", target_type="diagnoser", target_id=diagnoser_id)
    return _out(session, diagnoser_id)


@router.delete("/{diagnoser_id}", status_code=204)
def delete_diagnoser(session: SessionDep, _: OperatorUser, diagnoser_id: DiagnoserId, audit: AuditDep) -> None:
    """Delete a trained diagnoser that is not the default (the built-in one stays: 409)."""
    row = service.get_diagnoser(session=session, diagnoser_id=diagnoser_id)
    service.delete_diagnoser(session=session, row=row)
    audit("diagnoser.delete", target_type="diagnoser", target_id=diagnoser_id, name=row.name)
