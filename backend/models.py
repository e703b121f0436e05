"""Every table, imported in one place for Alembic and `create_all`."""

from backend.audit.models import AuditEvent
from backend.auth.models import ApiToken, LoginFailure, User
from backend.campaigns.models import Campaign
from backend.core.db import Base
from backend.diagnosers.models import DiagnoserRow
from backend.flights.models import Flight, FlightSeries
from backend.runs.models import Run, RunEvent, RunSeries, RunTlog
from backend.workers.models import Worker

__all__ = [
    "ApiToken",
    "AuditEvent",
    "Base",
    "Campaign",
    "DiagnoserRow",
    "Flight",
    "FlightSeries",
    "LoginFailure",
    "Run",
    "RunEvent",
    "RunSeries",
    "RunTlog",
    "User",
    "Worker",
]
