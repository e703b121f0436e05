"""The /api/v1 router: every resource router under one prefix."""

from fastapi import APIRouter

from backend.audit.views import router as audit_router
from backend.auth.views import router as auth_router
from backend.auth.views import users_router
from backend.campaigns.views import router as campaigns_router
from backend.catalog.views import router as catalog_router
from backend.core.errors import UNAVAILABLE_RESPONSES
from backend.diagnosers.views import router as diagnosers_router
from backend.flights.views import router as flights_router
from backend.live.views import router as live_router
from backend.map.views import router as map_router
from backend.runs.views import router as runs_router
from backend.viewer.views import router as viewer_router
from backend.workers.views import router as workers_router

api_router = APIRouter(prefix="/api/v1", responses=UNAVAILABLE_RESPONSES)
for r in (
    auth_router,
    users_router,
    catalog_router,
    campaigns_router,
    runs_router,
    flights_router,
    diagnosers_router,
    workers_router,
    live_router,
    map_router,
    viewer_router,
    audit_router,
):
    api_router.include_router(r)
