"""Audit bodies."""

from datetime import datetime
from typing import Any

from pydantic import BaseModel, ConfigDict


class AuditEventOut(BaseModel):
    """An audited action."""

    model_config = ConfigDict(from_attributes=True)
    id: int
    at: datetime
    actor_id: int | None
    actor: str
    actor_role: str
    action: str
    target_type: str
    target_id: int | None
    client: str
    detail: dict[str, Any]


class AuditPage(BaseModel):
    """A page of audit events, newest first."""

    items: list[AuditEventOut]
    total: int
    offset: int
    limit: int
