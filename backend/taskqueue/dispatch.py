"""Sending run and diagnoser tasks to the queue, and what is waiting there. Sending is replaceable in tests
(`set_dispatcher`).

The broker is not the source of truth (the database is, docs/deploy.md "Outages"): a message that could not
be sent, or that the broker lost, is found by `flows.reconcile` from the run's state and the task ids that
`waiting_task_ids` finds in the broker.
"""

import contextlib
import json
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from functools import lru_cache

import redis
import sqlalchemy
from celery import Celery
from kombu.exceptions import OperationalError as KombuOperationalError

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


# What a broker that cannot be reached raises: kombu's wrapper, Redis's client, sockets, the SQLite broker.
BROKER_ERRORS: tuple[type[Exception], ...] = (
    KombuOperationalError,
    redis.exceptions.ConnectionError,
    redis.exceptions.TimeoutError,
    OSError,
    sqlalchemy.exc.OperationalError,
)

# kombu's Redis transport keeps a queue's messages of priority p > 0 in list `<queue>\x06\x16<p>`
_REDIS_PRIORITY_SEP = "\x06\x16"
_REDIS_PRIORITIES = (3, 6, 9)
_TIMEOUT_S = 5.0
_INSPECT_TIMEOUT_S = 1.0  # how long the live workers have to answer a broadcast


def _task_id(payload: str | bytes) -> str | None:
    try:
        msg = json.loads(payload)
    except ValueError:
        return None
    headers = msg.get("headers") if isinstance(msg, dict) else None
    task_id = headers.get("id") if isinstance(headers, dict) else None
    return str(task_id) if task_id else None


def _redis_waiting(url: str, queues: Iterable[str]) -> set[str]:
    client = redis.Redis.from_url(url, socket_timeout=_TIMEOUT_S, socket_connect_timeout=_TIMEOUT_S)
    try:
        keys = [k for q in queues for k in (q, *(f"{q}{_REDIS_PRIORITY_SEP}{p}" for p in _REDIS_PRIORITIES))]
        pipe = client.pipeline(transaction=False)
        for key in keys:
            pipe.lrange(key, 0, -1)
        found = pipe.execute()
    finally:
        client.close()
    return {t for payloads in found for p in payloads if (t := _task_id(p))}


def _sqla_waiting(url: str, queues: Iterable[str]) -> set[str]:
    engine = sqlalchemy.create_engine(url.removeprefix("sqla+"), connect_args={"timeout": _TIMEOUT_S})
    names = list(queues)
    try:
        with engine.connect() as conn:
            if not sqlalchemy.inspect(conn).has_table("kombu_message"):
                return set()  # nothing was ever sent
            rows = conn.execute(
                sqlalchemy.text(
                    "SELECT m.payload FROM kombu_message m JOIN kombu_queue q ON m.queue_id = q.id"
                    " WHERE m.visible AND q.name IN :names"
                ).bindparams(sqlalchemy.bindparam("names", expanding=True)),
                {"names": names},
            )
            return {t for (payload,) in rows if (t := _task_id(payload))}
    finally:
        engine.dispose()


def waiting_task_ids(queues: Iterable[str]) -> set[str]:
    """The task ids of the messages waiting in `queues` (not yet delivered to a worker); raises one of
    `BROKER_ERRORS` when the broker cannot be reached."""
    url = get_settings().broker_url
    if url.startswith(("redis://", "rediss://")):
        return _redis_waiting(url, queues)
    if url.startswith("sqla+"):
        return _sqla_waiting(url, queues)
    raise KombuOperationalError(f"cannot list the messages of broker {url.split('://', 1)[0]}")


def held_task_ids(task_ids: Iterable[str]) -> set[str] | None:
    """Which of `task_ids` a live worker holds (reserved but not started yet, or executing), asked over the
    broker's remote control; None where there is none to ask (the embedded broker has no broadcast)."""
    ids = [t for t in task_ids if t]
    app = _current_sender()
    if not ids or not app.conf.worker_enable_remote_control:
        return None if ids else set()
    replies = app.control.inspect(timeout=_INSPECT_TIMEOUT_S).query_task(*ids) or {}
    return {str(task_id) for held in replies.values() if isinstance(held, dict) for task_id in held}


def broker_reachable() -> None:
    """Raise one of `BROKER_ERRORS` unless the broker answers."""
    url = get_settings().broker_url
    if url.startswith(("redis://", "rediss://")):
        client = redis.Redis.from_url(url, socket_timeout=_TIMEOUT_S, socket_connect_timeout=_TIMEOUT_S)
        try:
            client.ping()
        finally:
            client.close()
        return
    waiting_task_ids([])


def dispatch(msg: RunMessage | JobMessage) -> None:
    """Send one task."""
    _dispatch(msg)


def revoke(task_ids: list[str]) -> None:
    """Revoke queued/running tasks (best effort)."""
    _revoke(task_ids)
