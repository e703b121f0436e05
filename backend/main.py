"""The FastAPI application: API under /api/v1, OpenAPI at /openapi.json, the UI at /."""

import logging
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Any

from fastapi import FastAPI
from fastapi.responses import HTMLResponse
from fastapi.staticfiles import StaticFiles

from backend.api.main import api_router
from backend.core.config import get_settings
from backend.core.errors import install_error_handlers
from backend.core.headers import SecurityHeaders, install_cors
from backend.core.limits import LimitBody
from backend.core.openapi_errors import document_errors
from backend.duties import start_duties
from backend.health.views import router as health_router
from backend.live.hub import reset_hub
from backend.live.schemas import viewer_message_schemas

log = logging.getLogger("uavsim.app")


ROOT = Path(__file__).resolve().parents[1]
UI_DIST = ROOT / "frontend" / "dist"

NO_UI = """<!doctype html><html><head><meta charset="utf-8"><title>uavsim</title></head>
<body style="font-family:sans-serif;max-width:40em;margin:3em auto">
<h1>UAV fault-injection platform</h1>
<p>The web UI is not built (no <code>frontend/dist</code>). The API is running:
see the <a href="/docs">interactive API documentation</a> or <a href="/openapi.json">OpenAPI schema</a>.</p>
</body></html>"""


@asynccontextmanager
async def lifespan(app: FastAPI) -> AsyncIterator[None]:
    """The once-per-platform duties (backend/duties.py), unless worker processes of `uavsim serve` run them."""
    settings = get_settings()
    reset_hub()
    duties = start_duties() if settings.API_PRIMARY else None
    yield
    if duties is not None:
        duties.stop()


def _publish_websocket_messages(app: FastAPI) -> None:
    """Finish the OpenAPI document: every operation's error answers (core/openapi_errors.py) and the live
    WebSocket's message schemas (FastAPI documents no WebSocket)."""
    generate = app.openapi

    def openapi() -> dict[str, Any]:
        if app.openapi_schema is None:
            doc = document_errors(generate())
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
