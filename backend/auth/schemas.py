"""Request/response bodies of auth and users."""

from datetime import datetime
from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field

from backend.auth.models import Role


class TokenOut(BaseModel):
    """OAuth2 token response."""

    access_token: str
    token_type: str = "bearer"


class UserCreate(BaseModel):
    """A new user."""

    model_config = ConfigDict(extra="forbid")
    username: Annotated[str, Field(min_length=1, max_length=100, pattern=r"^[A-Za-z0-9_.@-]+$")]
    password: Annotated[str, Field(min_length=8, max_length=200)]
    role: Role = Role.viewer
    full_name: Annotated[str, Field(max_length=200)] = ""


class UserUpdate(BaseModel):
    """Changes to a user."""

    model_config = ConfigDict(extra="forbid")
    password: Annotated[str, Field(min_length=8, max_length=200)] | None = None
    role: Role | None = None
    full_name: Annotated[str, Field(max_length=200)] | None = None
    is_active: bool | None = None


class UserOut(BaseModel):
    """A user as shown by the API."""

    model_config = ConfigDict(from_attributes=True)
    id: int
    username: str
    full_name: str
    role: Role
    is_active: bool
    created_at: datetime


class ApiTokenCreate(BaseModel):
    """A new API token."""

    model_config = ConfigDict(extra="forbid")
    name: Annotated[str, Field(min_length=1, max_length=100)]
    expires_days: Annotated[int, Field(ge=1, le=3650)] | None = None


class ApiTokenOut(BaseModel):
    """An API token (its secret only in the creation response)."""

    model_config = ConfigDict(from_attributes=True)
    id: int
    name: str
    prefix: str
    created_at: datetime
    last_used_at: datetime | None
    expires_at: datetime | None
    revoked: bool
    token: str | None = None


# the GET routes a download token may open (the browser fetches them by a plain link, without a header)
DOWNLOAD_PATH = (
    r"^/api/v1/(runs/[1-9][0-9]{0,9}/(report|export)|campaigns/[1-9][0-9]{0,9}/(report|dataset|export)"
    r"|flights/[1-9][0-9]{0,9}/compare/report)$"
)


class DownloadTokenCreate(BaseModel):
    """What a download token is for: one path (its query is free)."""

    model_config = ConfigDict(extra="forbid")
    path: Annotated[str, Field(max_length=200, pattern=DOWNLOAD_PATH, description="e.g. /api/v1/runs/7/report")]


class DownloadTokenOut(BaseModel):
    """A short-lived token for `path`: pass it as `?dl=` on a plain link."""

    path: str
    token: str
    expires_in_s: int
