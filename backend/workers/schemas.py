"""Worker bodies."""

from datetime import datetime

from pydantic import BaseModel, ConfigDict

from backend.workers.models import WorkerStatus


class WorkerOut(BaseModel):
    """A registered worker."""

    model_config = ConfigDict(from_attributes=True)
    id: int
    name: str
    kind: str
    bench: str | None
    queue: str
    hostname: str
    pid: int
    concurrency: int
    status: WorkerStatus
    current_run_id: int | None
    started_at: datetime
    last_heartbeat: datetime
    alive: bool = False
    protocol: str | None = None
    endpoint: str | None = None
    link_state: str | None = None
    mavlink_out: str | None = None
