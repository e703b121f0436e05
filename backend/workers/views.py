"""Workers: registered SITL/HIL workers, their heartbeat and current run."""

from fastapi import APIRouter

from backend.api.deps import CurrentUser, SessionDep
from backend.workers import service
from backend.workers.schemas import WorkerOut

router = APIRouter(prefix="/workers", tags=["workers"])


@router.get("", response_model=list[WorkerOut])
def list_workers(session: SessionDep, _: CurrentUser) -> list[WorkerOut]:
    """Registered workers: kind (sitl | hil + bench), queue, heartbeat, current run, alive."""
    out = []
    for w in service.list_workers(session=session):
        item = WorkerOut.model_validate(w)
        item.alive = service.is_alive(w)
        out.append(item)
    return out
