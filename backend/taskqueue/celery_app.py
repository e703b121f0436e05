"""The Celery application: Redis broker in production, a SQLite (kombu SQLAlchemy) broker embedded.

Job state lives in the database, not in a result backend. Tasks are acknowledged late, one at a time per
process, and a task whose worker process dies is rejected back onto the queue (`task_reject_on_worker_lost`).
"""

import contextlib
import logging
import os
import socket
import threading
from typing import Any

from celery import Celery
from celery.signals import worker_process_init, worker_ready, worker_shutdown
from kombu.transport import sqlalchemy as kombu_sqla

from backend.core.config import get_settings
from backend.core.db import reset_caches, session_scope
from backend.taskqueue.bench import close_bench, current
from backend.workers import service as worker_service

log = logging.getLogger("uavsim.worker")
TASK_NAME = "uavsim.run_flight"
TRAIN_TASK_NAME = "uavsim.train_diagnoser"
EVALUATE_TASK_NAME = "uavsim.evaluate_diagnoser"


def make_celery() -> Celery:
    """Build the Celery app from the settings."""
    settings = get_settings()
    app = Celery("uavsim", broker=settings.broker_url, include=["backend.taskqueue.tasks"])
    transport: dict[str, Any] = {}
    if settings.broker_url.startswith(("redis://", "rediss://")):
        # a task unacknowledged this long is redelivered: longer than a run may take
        transport["visibility_timeout"] = settings.RUN_TIME_LIMIT_S + 600
    elif settings.broker_url.startswith("sqla+"):
        # kombu's SQLAlchemy transport hands every transport option to create_engine, so its polling interval
        # (a class attribute of the virtual transport, 1 s by default) is set on the class
        kombu_sqla.Transport.polling_interval = settings.BROKER_POLL_INTERVAL_S
    app.conf.update(
        task_acks_late=True,
        task_reject_on_worker_lost=True,
        worker_prefetch_multiplier=1,
        task_time_limit=settings.RUN_TIME_LIMIT_S,
        task_soft_time_limit=max(1, settings.RUN_TIME_LIMIT_S - 30),
        task_ignore_result=True,
        result_backend=None,
        task_default_queue="sitl",
        task_serializer="json",
        accept_content=["json"],
        broker_transport_options=transport,
        broker_connection_retry_on_startup=True,
        worker_hijack_root_logger=False,
        worker_send_task_events=False,
        worker_enable_remote_control=settings.broker_url.startswith(("redis://", "rediss://")),
    )
    return app


celery_app = make_celery()

_stop = threading.Event()
_state: dict[str, str] = {}


def _register_row(row: dict[str, Any]) -> bool:
    """Create or refresh this worker's row; False (logged) while the database cannot take it, e.g. not yet
    migrated by a `uavsim serve` starting beside this worker."""
    try:
        with session_scope() as s:
            worker_service.register(session=s, **row)
        return True
    except Exception as exc:
        log.warning("worker %s not registered yet (%s); retrying with the heartbeat", row["name"], exc)
        return False


def _heartbeat_loop(row: dict[str, Any], interval: float, registered: bool) -> None:
    name = row["name"]
    while not _stop.wait(interval):
        if not registered:
            registered = _register_row(row)
            if registered:
                log.info("worker %s registered", name)
            continue
        try:
            host = current()
            with session_scope() as s:
                found = worker_service.heartbeat(
                    session=s, name=name, link_state=host.link_state() if host is not None else None
                )
            registered = found  # a row deleted meanwhile is made again at the next beat
        except Exception as exc:
            log.warning("heartbeat failed: %s", exc)


@worker_process_init.connect
def _fresh_connections(**_: Any) -> None:
    """A forked pool process must not reuse its parent's database connections."""
    reset_caches()


@worker_ready.connect
def _register(sender: Any = None, **_: Any) -> None:
    """Register the worker and start its heartbeat thread."""
    settings = get_settings()
    name = str(getattr(sender, "hostname", None) or f"worker@{socket.gethostname()}-{os.getpid()}")
    _state["name"] = name
    concurrency = int(getattr(getattr(sender, "controller", None), "concurrency", 1) or 1)
    host = current()  # a bench worker opens its bench (listener, MAVLink out) here, in its only process
    row: dict[str, Any] = {
        "name": name,
        "kind": "hil" if host is not None else settings.WORKER_KIND,
        "bench": host.name if host is not None else settings.WORKER_BENCH or None,
        "hostname": socket.gethostname(),
        "pid": os.getpid(),
        "concurrency": concurrency,
        "link": host.info() if host is not None else None,
    }
    registered = _register_row(row)
    threading.Thread(
        target=_heartbeat_loop, args=(row, settings.HEARTBEAT_INTERVAL_S, registered), daemon=True, name="heartbeat"
    ).start()
    if registered:
        log.info("worker %s registered", name)


@worker_shutdown.connect
def _unregister(**_: Any) -> None:
    """Mark the worker offline on a clean shutdown."""
    _stop.set()
    with contextlib.suppress(Exception):
        close_bench()
    name = _state.get("name")
    if name:
        try:
            with session_scope() as s:
                worker_service.mark_offline(session=s, name=name)
        except Exception:
            pass
