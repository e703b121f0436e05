"""Celery tasks: thin, named, validate the payload and call a service function."""

import logging
from typing import Any

from celery.exceptions import Reject
from pydantic import BaseModel, ValidationError

from backend.taskqueue.celery_app import TASK_NAME, celery_app
from backend.taskqueue.service import DatabaseUnavailable, execute_run

log = logging.getLogger("uavsim.worker")


class RunFlightPayload(BaseModel):
    """Payload of `uavsim.run_flight`."""

    run_id: int


@celery_app.task(name=TASK_NAME, bind=True, acks_late=True, reject_on_worker_lost=True)
def run_flight_task(self: Any, **payload: Any) -> str:
    """Fly one run of a campaign and store its results."""
    try:
        args = RunFlightPayload.model_validate(payload)
    except ValidationError as exc:
        return f"rejected: {exc.errors()[0]['msg']}"
    try:
        return execute_run(run_id=args.run_id, task_id=str(self.request.id), worker_name=str(self.request.hostname))
    except DatabaseUnavailable as exc:
        # an acknowledged message would strand the run: give it back to the broker (docs/deploy.md "Outages")
        log.warning("run %s: %s; message handed back to the broker", args.run_id, exc)
        raise Reject(str(exc), requeue=True) from exc
