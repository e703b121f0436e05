"""The FastAPI application: API under /api/v1, OpenAPI at /openapi.json, the UI at /."""

import logging
import threading
import time
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Any

from fastapi import FastAPI
from fastapi.responses import HTMLResponse
from fastapi.staticfiles import StaticFiles
from sqlalchemy.exc import DBAPIError

from backend import flows
from backend.api.main import api_router
from backend.auth import service as auth_service
from backend.auth.throttle import forget_stale
from backend.core.config import get_settings
from backend.core.db import session_scope
from backend.core.errors import install_error_handlers
from backend.core.headers import SecurityHeaders, install_cors
from backend.core.limits import LimitBody
from backend.health.views import router as health_router
from backend.live.hub import reset_hub
from backend.live.schemas import viewer_message_schemas
from backend.taskqueue import dispatch
from backend.viewer.service import start_viewer, stop_viewer

log = logging.getLogger("uavsim.app")


ROOT = Path(__file__).resolve().parents[1]
UI_DIST = ROOT / "frontend" / "dist"

NO_UI = """<!doctype html><html><head><meta charset="utf-8"><title>uavsim</title></head>
<body style="font-family:sans-serif;max-width:40em;margin:3em auto">
<h1>UAV fault-injection platform</h1>
<p>The web UI is not built (no <code>frontend/dist</code>). The API is running:
see the <a href="/docs">interactive API documentation</a> or <a href="/openapi.json">OpenAPI schema</a>.</p>
</body></html>"""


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


@asynccontextmanager
async def lifespan(app: FastAPI) -> AsyncIterator[None]:
    """Create the first admin, start the sweep (reaper and reconciliation)."""
    settings = get_settings()
    reset_hub()
    if settings.ADMIN_PASSWORD:
        try:
            with session_scope() as s:
                auth_service.ensure_admin(session=s, password=settings.ADMIN_PASSWORD)
        except Exception:
            log.exception("could not create the admin user (database not migrated?)")
    stop = threading.Event()
    thread = None
    if settings.REAPER_INTERVAL_S > 0:
        thread = threading.Thread(target=_sweep_loop, args=(stop, settings.REAPER_INTERVAL_S), daemon=True)
        thread.start()
    viewer = False
    if settings.VISER_PORT > 0:
        try:
            start_viewer(port=settings.VISER_PORT)
            viewer = True
        except OSError as exc:  # the port is taken: the platform runs on, the UI says the 3D view is off
            log.warning("3D viewer not started on port %s: %s", settings.VISER_PORT, exc)
    yield
    stop.set()
    if thread is not None:
        thread.join(timeout=5)
    if viewer:
        stop_viewer()


def _publish_websocket_messages(app: FastAPI) -> None:
    """Add the live WebSocket's message schemas to the OpenAPI document (FastAPI documents no WebSocket)."""
    generate = app.openapi

    def openapi() -> dict[str, Any]:
        if app.openapi_schema is None:
            doc = generate()
            schemas = doc.setdefault("components", {}).setdefault("schemas", {})
            for name, schema in viewer_message_schemas().items():
                schemas.setdefault(name, schema)
            app.openapi_schema = doc
        return app.openapi_schema

    app.openapi = openapi  # type: ignore[method-assign]


def create_app() -> FastAPI:
    """Build the application."""
    settings = get_settings()
    app = FastAPI(
        title="uavsim platform",
        version="0.1.0",
        openapi_url="/openapi.json",
        lifespan=lifespan,
        description="UAV fault-injection campaigns: define, queue, watch live, report, export.",
    )
    install_error_handlers(app)
    app.add_middleware(LimitBody)
    install_cors(app, settings)
    app.add_middleware(SecurityHeaders, hsts_max_age_s=settings.HSTS_MAX_AGE_S)
    app.include_router(api_router)
    _publish_websocket_messages(app)

    app.include_router(health_router)
    if (UI_DIST / "index.html").exists():
        app.mount("/", StaticFiles(directory=UI_DIST, html=True), name="ui")
    else:

        @app.get("/", response_class=HTMLResponse, include_in_schema=False)
        def no_ui() -> str:
            return NO_UI

    return app


app = create_app()
