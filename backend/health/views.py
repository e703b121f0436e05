"""Probes at the root (not under /api/v1): what an orchestrator or a load balancer asks."""

from fastapi import APIRouter
from fastapi.responses import JSONResponse

from backend import flows
from backend.health.schemas import Health, Readiness

router = APIRouter(tags=["health"])


@router.get("/healthz", response_model=Health)
def healthz() -> Health:
    """Liveness probe: the process answers (whatever the database and the broker do)."""
    return Health(status="ok")


@router.get(
    "/readyz",
    response_model=Readiness,
    responses={503: {"model": Readiness, "description": "the database or the broker cannot be reached"}},
)
def readyz() -> Readiness | JSONResponse:
    """Readiness probe: the database and the broker, each checked; 503 when either is down."""
    ready = flows.readiness()
    if ready.status != "ready":
        return JSONResponse(ready.model_dump(mode="json"), status_code=503)
    return ready
