"""Diagnosers: the rows, their jobs' state, the default, and the core `Diagnoser` the workers judge with.

Database work only (no commit, no queue): `backend.flows` checks the campaigns and queues the jobs,
`backend.taskqueue.diagnosers` runs them. The shipped diagnoser is id 0, built from the package's file, never
a row: it cannot be deleted or changed, and it is the default whenever no row is (docs/diagnosis.md §7).
"""

import hashlib
import math
import threading
from datetime import UTC, datetime
from functools import lru_cache
from typing import Any

from sqlalchemy import func, select, update
from sqlalchemy.orm import Session

from backend.auth.models import User
from backend.core.db import utcnow
from backend.core.errors import BadRequest, Conflict, NotFound
from backend.diagnosers.models import DiagnoserRow, DiagnoserStatus, EvaluationStatus
from backend.diagnosers.schemas import DiagnoserOut, EvaluationState
from sim_worker.diagnosis.features import FEATURE_NAMES
from sim_worker.diagnosis.model import FORMAT, Diagnoser, DiagnoserFileError
from sim_worker.diagnosis.shipped import DEFAULT_PATH, default_diagnoser

BUILTIN_ID = 0
ACTIVE = (DiagnoserStatus.pending.value, DiagnoserStatus.training.value)
EVAL_ACTIVE = (EvaluationStatus.pending.value, EvaluationStatus.running.value)


# ------------------------------------------------------------------------------------------------ reading
def get_diagnoser(*, session: Session, diagnoser_id: int) -> DiagnoserRow:
    """A trained diagnoser's row, else 404 (id 0, the built-in, has none: 409)."""
    if diagnoser_id == BUILTIN_ID:
        raise Conflict("the built-in diagnoser is read-only", field="diagnoser_id")
    row = session.get(DiagnoserRow, diagnoser_id)
    if row is None:
        raise NotFound("diagnoser", diagnoser_id, field="diagnoser_id")
    return row


def list_diagnosers(*, session: Session, offset: int, limit: int) -> tuple[list[DiagnoserRow], int]:
    """Rows newest first, and how many there are."""
    total = int(session.scalar(select(func.count()).select_from(DiagnoserRow)) or 0)
    rows = session.scalars(select(DiagnoserRow).order_by(DiagnoserRow.id.desc()).offset(offset).limit(limit)).all()
    return list(rows), total


def default_row_id(*, session: Session) -> int | None:
    """The id of the default row, None when the built-in is the default."""
    return session.scalar(select(DiagnoserRow.id).where(DiagnoserRow.is_default.is_(True)).limit(1))


@lru_cache(maxsize=1)
def builtin_file() -> bytes:
    """The shipped diagnoser's file."""
    return DEFAULT_PATH.read_bytes()


def builtin_out(*, is_default: bool) -> DiagnoserOut:
    """The shipped diagnoser as a read-only entry."""
    d = default_diagnoser()
    data = builtin_file()
    made = datetime.fromtimestamp(DEFAULT_PATH.stat().st_mtime, tz=UTC)
    return DiagnoserOut(
        id=BUILTIN_ID,
        name=d.name,
        builtin=True,
        status=DiagnoserStatus.ready,
        progress=1.0,
        stage="",
        error=None,
        sha256=hashlib.sha256(data).hexdigest(),
        size_bytes=len(data),
        version=FORMAT,
        features=list(FEATURE_NAMES),
        campaign_ids=[],
        training=dict(d.meta),
        evaluations={},
        evaluation=None,
        is_default=is_default,
        created_by_id=None,
        created_at=made,
        finished_at=made,
    )


def diagnoser_out(row: DiagnoserRow) -> DiagnoserOut:
    """A row as the API shows it (without the file)."""
    metrics = row.metrics or {}
    evaluation = None
    if row.eval_status is not None and row.eval_campaign_id is not None:
        evaluation = EvaluationState(
            status=EvaluationStatus(row.eval_status),
            campaign_id=row.eval_campaign_id,
            progress=row.eval_progress,
            error=row.eval_error,
        )
    return DiagnoserOut(
        id=row.id,
        name=row.name,
        builtin=False,
        status=DiagnoserStatus(row.status),
        progress=row.progress,
        stage=row.stage,
        error=row.error,
        sha256=row.sha256,
        size_bytes=row.size_bytes,
        version=row.version,
        features=list(row.features or []),
        campaign_ids=list(row.campaign_ids or []),
        training=dict(metrics.get("training") or {}),
        evaluations=dict(metrics.get("evaluations") or {}),
        evaluation=evaluation,
        is_default=row.is_default,
        created_by_id=row.created_by_id,
        created_at=row.created_at,
        finished_at=row.finished_at,
    )


def file_of(*, row: DiagnoserRow) -> bytes:
    """The skops file of a ready diagnoser, else 409."""
    if row.status != DiagnoserStatus.ready.value or row.data is None:
        raise Conflict(f"diagnoser {row.id} has no file (it is {row.status})")
    return row.data


def check_file(*, data: bytes, source: str) -> Diagnoser:
    """The diagnoser a file holds, else 422 naming `file` with the core's reason."""
    try:
        return Diagnoser.from_bytes(data, source=source)
    except DiagnoserFileError as exc:
        raise BadRequest("file", str(exc)) from exc


# ------------------------------------------------------------------------------------------------ changes
def create_diagnoser(*, session: Session, name: str, campaign_ids: list[int], user: User | None) -> DiagnoserRow:
    """A new row waiting for its training."""
    row = DiagnoserRow(
        name=name,
        campaign_ids=list(campaign_ids),
        status=DiagnoserStatus.pending.value,
        progress=0.0,
        stage="queued",
        features=[],
        metrics={},
        is_default=False,
        eval_progress=0.0,
        created_by_id=user.id if user is not None else None,
    )
    session.add(row)
    session.flush()
    return row


def set_default(*, session: Session, row: DiagnoserRow | None) -> None:
    """Make `row` the default that new runs are analysed with (None: the built-in)."""
    if row is not None and row.status != DiagnoserStatus.ready.value:
        raise Conflict(f"diagnoser {row.id} is {row.status}, not ready")
    # clear every other row first: two concurrent requests end with one default, the later one
    session.execute(update(DiagnoserRow).where(DiagnoserRow.is_default.is_(True)).values(is_default=False))
    if row is not None:
        session.flush()
        row.is_default = True
    session.flush()
    session.expire_all()


def delete_diagnoser(*, session: Session, row: DiagnoserRow) -> None:
    """Delete a diagnoser that is not the default (its jobs, if any, find it gone and stop)."""
    if row.is_default:
        raise Conflict(f"diagnoser {row.id} is the default: make another one the default first", field="is_default")
    session.delete(row)


def start_evaluation(*, session: Session, row: DiagnoserRow, campaign_id: int, task_id: str) -> None:
    """Mark a ready diagnoser's evaluation on `campaign_id` queued (one at a time per diagnoser)."""
    if row.status != DiagnoserStatus.ready.value:
        raise Conflict(f"diagnoser {row.id} is {row.status}, not ready")
    if row.eval_status in EVAL_ACTIVE:
        raise Conflict(f"diagnoser {row.id} is already being evaluated", field="evaluation")
    row.eval_status = EvaluationStatus.pending.value
    row.eval_campaign_id = campaign_id
    row.eval_progress = 0.0
    row.eval_error = None
    row.eval_task_id = task_id


# ------------------------------------------------------------------------------------------------ jobs
def claim_training(*, session: Session, diagnoser_id: int, task_id: str) -> str:
    """A worker takes the training of `diagnoser_id`: `go`, or why not (missing, stale, done)."""
    row = session.get(DiagnoserRow, diagnoser_id)
    if row is None:
        return "missing"
    if row.task_id != task_id:
        return "stale"
    if row.status not in ACTIVE:
        return "done"
    # a redelivered task (its worker died) starts over: the same campaigns give the same diagnoser
    row.status, row.progress, row.stage, row.error = DiagnoserStatus.training.value, 0.0, "starting", None
    return "go"


def training_job(*, session: Session, diagnoser_id: int) -> tuple[str, list[int]]:
    """The name and campaign ids of a training."""
    row = session.get(DiagnoserRow, diagnoser_id)
    if row is None:
        raise NotFound("diagnoser", diagnoser_id, field="diagnoser_id")
    return row.name, list(row.campaign_ids or [])


def set_progress(*, session: Session, diagnoser_id: int, task_id: str, progress: float, stage: str) -> bool:
    """Record a training's progress; False when the job is no longer this task's (deleted, superseded)."""
    row = session.get(DiagnoserRow, diagnoser_id)
    if row is None or row.task_id != task_id:
        return False
    row.progress = min(1.0, max(row.progress, progress))  # never backwards
    row.stage = stage[:500]
    return True


def finish_training(*, session: Session, diagnoser_id: int, task_id: str, data: bytes, training: dict[str, Any]) -> str:
    """Store a trained diagnoser's file (checked loadable first) and what it was made from."""
    row = session.get(DiagnoserRow, diagnoser_id)
    if row is None:
        return "missing"
    if row.task_id != task_id:
        return "stale"
    check_file(data=data, source=f"diagnoser {diagnoser_id}")
    row.data = data
    row.size_bytes = len(data)
    row.sha256 = hashlib.sha256(data).hexdigest()
    row.version = FORMAT
    row.features = list(FEATURE_NAMES)
    row.metrics = {**(row.metrics or {}), "training": jsonable(training)}
    row.status, row.progress, row.stage = DiagnoserStatus.ready.value, 1.0, "ready"
    row.finished_at = utcnow()
    return row.status


def fail_training(*, session: Session, diagnoser_id: int, task_id: str, error: str) -> str:
    """Record why a training failed."""
    row = session.get(DiagnoserRow, diagnoser_id)
    if row is None or row.task_id != task_id:
        return "missing" if row is None else "stale"
    row.status, row.error, row.stage = DiagnoserStatus.failed.value, error[:4000], "failed"
    row.finished_at = utcnow()
    return row.status


def claim_evaluation(*, session: Session, diagnoser_id: int, task_id: str) -> tuple[str, int | None, bytes | None]:
    """A worker takes an evaluation: (`go`, campaign id, the diagnoser's file), or why not."""
    row = session.get(DiagnoserRow, diagnoser_id)
    if row is None:
        return "missing", None, None
    if row.eval_task_id != task_id:
        return "stale", None, None
    if row.eval_status not in EVAL_ACTIVE or row.data is None:
        return "done", None, None
    row.eval_status, row.eval_progress = EvaluationStatus.running.value, 0.0
    return "go", row.eval_campaign_id, row.data


def set_eval_progress(*, session: Session, diagnoser_id: int, task_id: str, progress: float) -> bool:
    """Record an evaluation's progress; False when it is no longer this task's."""
    row = session.get(DiagnoserRow, diagnoser_id)
    if row is None or row.eval_task_id != task_id:
        return False
    row.eval_progress = min(1.0, max(row.eval_progress, progress))
    return True


def finish_evaluation(
    *, session: Session, diagnoser_id: int, task_id: str, campaign_id: int, metrics: dict[str, Any]
) -> str:
    """Keep an evaluation's figures under the campaign's id (a later one on the same campaign replaces it)."""
    row = session.get(DiagnoserRow, diagnoser_id)
    if row is None or row.eval_task_id != task_id:
        return "missing" if row is None else "stale"
    current = dict(row.metrics or {})
    evaluations = dict(current.get("evaluations") or {})
    evaluations[str(campaign_id)] = jsonable(metrics)
    row.metrics = {**current, "evaluations": evaluations}  # a new dict: JSON columns track assignment
    row.eval_status, row.eval_progress = EvaluationStatus.done.value, 1.0
    return EvaluationStatus.done.value


def fail_evaluation(*, session: Session, diagnoser_id: int, task_id: str, error: str) -> str:
    """Record why an evaluation failed."""
    row = session.get(DiagnoserRow, diagnoser_id)
    if row is None or row.eval_task_id != task_id:
        return "missing" if row is None else "stale"
    row.eval_status, row.eval_error = EvaluationStatus.failed.value, error[:4000]
    return EvaluationStatus.failed.value


# ------------------------------------------------------------------------------------------------ workers
_loaded: dict[str, Diagnoser] = {}
_loaded_lock = threading.Lock()


def current_diagnoser(*, session: Session) -> Diagnoser:
    """The diagnoser new runs are judged with: the default row's (loaded once per file, by sha256), else the
    shipped one. A stored file that no longer loads raises `DiagnoserFileError` (the run's analysis error)."""
    found = session.execute(
        select(DiagnoserRow.id, DiagnoserRow.sha256).where(DiagnoserRow.is_default.is_(True)).limit(1)
    ).first()
    if found is None or found.sha256 is None:
        return default_diagnoser()
    with _loaded_lock:
        cached = _loaded.get(found.sha256)
    if cached is not None:
        return cached
    data = session.scalar(select(DiagnoserRow.data).where(DiagnoserRow.id == found.id))
    if data is None:
        raise DiagnoserFileError(f"diagnoser {found.id}: the default has no file")
    loaded = Diagnoser.from_bytes(data, source=f"diagnoser {found.id}")
    with _loaded_lock:
        _loaded.clear()  # one default at a time: keep only its model in memory
        _loaded[found.sha256] = loaded
    return loaded


def jsonable(value: Any) -> Any:
    """`value` as JSON every database stores: numpy scalars as numbers, non-finite floats as null."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [jsonable(v) for v in value]
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return value
    if isinstance(value, int):
        return int(value)
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if hasattr(value, "item"):  # a numpy scalar
        return jsonable(value.item())
    return str(value)


def add_file(*, session: Session, name: str, data: bytes, user: User | None) -> DiagnoserRow:
    """A ready diagnoser from a file made elsewhere, checked first (422 `file` when it is not one)."""
    diagnoser = check_file(data=data, source="file")
    row = create_diagnoser(session=session, name=name, campaign_ids=[], user=user)
    row.data, row.size_bytes, row.sha256 = data, len(data), hashlib.sha256(data).hexdigest()
    row.version, row.features = FORMAT, list(FEATURE_NAMES)
    row.metrics = {"training": jsonable(diagnoser.meta)}
    row.status, row.progress, row.stage = DiagnoserStatus.ready.value, 1.0, "uploaded"
    row.finished_at = utcnow()
    return row
