"""Celery tasks: thin, named, validate the payload and call a service function."""

from typing import Any

from pydantic import BaseModel, ValidationError

from backend.taskqueue.celery_app import EVALUATE_TASK_NAME, TASK_NAME, TRAIN_TASK_NAME, celery_app
from backend.taskqueue.diagnosers import execute_evaluation, execute_training
from backend.taskqueue.service import execute_run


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
    return execute_run(run_id=args.run_id, task_id=str(self.request.id), worker_name=str(self.request.hostname))


class DiagnoserJobPayload(BaseModel):
    """Payload of `uavsim.train_diagnoser` and `uavsim.evaluate_diagnoser`."""

    diagnoser_id: int


@celery_app.task(name=TRAIN_TASK_NAME, bind=True, acks_late=True, reject_on_worker_lost=True)
def train_diagnoser_task(self: Any, **payload: Any) -> str:
    """Train a diagnoser from its campaigns' runs and store it."""
    try:
        args = DiagnoserJobPayload.model_validate(payload)
    except ValidationError as exc:
        return f"rejected: {exc.errors()[0]['msg']}"
    return execute_training(diagnoser_id=args.diagnoser_id, task_id=str(self.request.id))


@celery_app.task(name=EVALUATE_TASK_NAME, bind=True, acks_late=True, reject_on_worker_lost=True)
def evaluate_diagnoser_task(self: Any, **payload: Any) -> str:
    """Evaluate a diagnoser on a campaign's runs and store the figures."""
    try:
        args = DiagnoserJobPayload.model_validate(payload)
    except ValidationError as exc:
        return f"rejected: {exc.errors()[0]['msg']}"
    return execute_evaluation(diagnoser_id=args.diagnoser_id, task_id=str(self.request.id))
