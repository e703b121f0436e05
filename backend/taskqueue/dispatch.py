"""Sending run and diagnoser tasks to the queue. Replaceable in tests (`set_dispatcher`)."""

import contextlib
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import lru_cache

from celery import Celery

from backend.core.config import get_settings
from backend.taskqueue.celery_app import TASK_NAME, celery_app, make_celery


@dataclass(frozen=True)
class RunMessage:
    """What goes on the queue for one run attempt."""

    run_id: int
    task_id: str
    queue: str


@dataclass(frozen=True)
class JobMessage:
    """What goes on the queue for a job that is not a run (a diagnoser's training or evaluation)."""

    task: str
    task_id: str
    queue: str
    kwargs: dict[str, int] = field(default_factory=dict)


Dispatcher = Callable[[RunMessage | JobMessage], None]
Revoker = Callable[[list[str]], None]


@lru_cache(maxsize=4)
def _sender(broker_url: str) -> Celery:
    """A Celery app for sending to `broker_url` (the settings may change broker within one process)."""
    return celery_app if celery_app.conf.broker_url == broker_url else make_celery()


def _current_sender() -> Celery:
    return _sender(get_settings().broker_url)


def _celery_dispatch(msg: RunMessage | JobMessage) -> None:
    if isinstance(msg, JobMessage):
        _current_sender().send_task(msg.task, kwargs=msg.kwargs, task_id=msg.task_id, queue=msg.queue)
        return
    _current_sender().send_task(TASK_NAME, kwargs={"run_id": msg.run_id}, task_id=msg.task_id, queue=msg.queue)


def _celery_revoke(task_ids: list[str]) -> None:
    if not task_ids:
        return
    # broadcast needs a fanout-capable broker (Redis); the DB status makes revocation effective anyway
    with contextlib.suppress(Exception):
        _current_sender().control.revoke(task_ids)


_dispatch: Dispatcher = _celery_dispatch
_revoke: Revoker = _celery_revoke


def set_dispatcher(dispatch: Dispatcher | None, revoke: Revoker | None = None) -> None:
    """Replace (or with None restore) how tasks are sent and revoked."""
    global _dispatch, _revoke
    _dispatch = dispatch or _celery_dispatch
    _revoke = revoke or (_celery_revoke if dispatch is None else (lambda ids: None))


def dispatch(msg: RunMessage | JobMessage) -> None:
    """Send one task."""
    _dispatch(msg)


def revoke(task_ids: list[str]) -> None:
    """Revoke queued/running tasks (best effort)."""
    _revoke(task_ids)
