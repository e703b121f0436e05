"""The platform's once-per-platform duties: the first admin, the sweep (reaper and reconciliation) and the 3D
viewer. They run in exactly one process: the API's own process when it serves alone, or the `uavsim serve`
supervisor when it runs several API worker processes (`--api-workers N`, docs/deploy.md "API processes"),
which serve requests only (`API_PRIMARY` off)."""

import logging
import threading
import time
from dataclasses import dataclass

from sqlalchemy.exc import DBAPIError

from backend import flows
from backend.auth import service as auth_service
from backend.auth.throttle import forget_stale
from backend.core.config import get_settings
from backend.core.db import session_scope
from backend.taskqueue import dispatch
from backend.viewer.service import start_viewer, stop_viewer

log = logging.getLogger("uavsim.duties")


def _sweep_loop(stop: threading.Event, interval: float) -> None:
    """Every `interval`: reap lost workers' runs, re-send lost messages (flows.reap, flows.reconcile)."""
    settle_s = get_settings().WORKER_STALE_AFTER_S
    db_since: float | None = None  # since when every sweep reached the database
    while not stop.wait(interval):
        try:
            with session_scope() as s:
                forget_stale(session=s)  # sign-in failure counts older than the window
        except DBAPIError as exc:
            db_since = None
            log.warning("sweep: database unreachable: %s", exc)
            continue
        db_since = db_since if db_since is not None else time.monotonic()
        # while the database was away no heartbeat, lease or claim could be written: judge them only once it
        # has been back longer than a worker may stay silent (docs/deploy.md "Outages")
        if time.monotonic() - db_since < settle_s:
            continue
        try:
            with session_scope() as s:
                flows.reap(session=s)
            with session_scope() as s:
                flows.reconcile(session=s)
        except dispatch.BROKER_ERRORS as exc:  # the broker (or the database again): the next sweep retries
            log.warning("sweep: %s", exc)
        except Exception:
            log.exception("sweep failed")


@dataclass
class Duties:
    """Handle on the running duties: `viewer` says whether the 3D viewer started; `stop()` ends them."""

    stop_event: threading.Event
    thread: threading.Thread | None
    viewer: bool

    def stop(self) -> None:
        """Stop the sweep and the viewer."""
        self.stop_event.set()
        if self.thread is not None:
            self.thread.join(timeout=5)
        if self.viewer:
            stop_viewer()


def start_duties(*, viewer_from_redis: bool = False) -> Duties:
    """Create the first admin, start the sweep and the 3D viewer. `viewer_from_redis`: the viewer takes the
    run to show from Redis, where API worker processes put it (backend/viewer/handle.py)."""
    settings = get_settings()
    if settings.ADMIN_PASSWORD:
        try:
            with session_scope() as s:
                auth_service.ensure_admin(session=s, password=settings.ADMIN_PASSWORD)
        except Exception:
            log.exception("could not create the admin user (database not migrated?)")
    stop = threading.Event()
    thread = None
    if settings.REAPER_INTERVAL_S > 0:
        thread = threading.Thread(
            target=_sweep_loop, args=(stop, settings.REAPER_INTERVAL_S), name="sweep", daemon=True
        )
        thread.start()
    viewer = False
    if settings.VISER_PORT > 0:
        try:
            start_viewer(port=settings.VISER_PORT, selection_url=settings.REDIS_URL if viewer_from_redis else "")
            viewer = True
        except OSError as exc:  # the port is taken: the platform runs on, the UI says the 3D view is off
            log.warning("3D viewer not started on port %s: %s", settings.VISER_PORT, exc)
    return Duties(stop_event=stop, thread=thread, viewer=viewer)
