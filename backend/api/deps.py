"""Dependencies shared by the routers: DB session, current user, role checks, worker auth."""

from collections.abc import AsyncIterator, Callable
from typing import Annotated, Any

import anyio
from fastapi import Depends, HTTPException, Path, Query, Request, status
from fastapi.security import OAuth2PasswordBearer
from sqlalchemy.orm import Session
from starlette.requests import HTTPConnection

from backend.audit import service as audit_service
from backend.auth import service as auth_service
from backend.auth.models import Role, User
from backend.core import security
from backend.core.db import ends_locally, new_session

oauth2_scheme = OAuth2PasswordBearer(tokenUrl="/api/v1/auth/token", auto_error=False)


async def get_session(connection: HTTPConnection) -> AsyncIterator[Session]:
    """A session per request, committed when the handler returns without error; a GET's is read-only
    (core/db.py READ_ONLY). Async, so that making it and ending a read-only one need no thread (each hop to
    the thread pool costs the event loop more than either); what talks to the database runs on a thread."""
    session = new_session(read_only=connection.scope.get("method") in ("GET", "HEAD"))
    try:
        yield session
        await _end(session, session.commit)
    except BaseException:
        await _end(session, session.rollback)
        raise
    finally:
        await _end(session, session.close)


async def _end(session: Session, step: Callable[[], None]) -> None:
    if ends_locally(session):
        step()
        return
    with anyio.CancelScope(shield=True):  # a request cancelled meanwhile (client gone) still ends its session
        await anyio.to_thread.run_sync(step)


# scope="function": commit before the response is sent. With the default ("request") FastAPI commits after the
# client already has its 2xx, so an immediate follow-up request could read the state from before the change
# (and a failing commit would go unreported).
SessionDep = Annotated[Session, Depends(get_session, scope="function")]

# Ids are 32-bit positive integers on every database: a bigger number is a 422 naming the field, not a 500.
MAX_ID = 2**31 - 1
IdPath = Annotated[int, Path(ge=1, le=MAX_ID)]
OffsetQuery = Annotated[int, Query(ge=0, le=MAX_ID)]
TokenDep = Annotated[str | None, Depends(oauth2_scheme)]

_UNAUTHORIZED = HTTPException(
    status_code=status.HTTP_401_UNAUTHORIZED,
    detail="not authenticated: send 'Authorization: Bearer <token>'",
    headers={"WWW-Authenticate": "Bearer"},
)


def user_from_token(*, session: Session, token: str | None) -> User | None:
    """The user a bearer token (JWT or API token) belongs to."""
    return auth_service.user_for_token(session=session, token=token)


def get_current_user(session: SessionDep, token: TokenDep) -> User:
    """The authenticated user, else 401."""
    user = user_from_token(session=session, token=token)
    if user is None:
        raise _UNAUTHORIZED
    return user


CurrentUser = Annotated[User, Depends(get_current_user)]

DownloadToken = Annotated[
    str | None,
    Query(
        max_length=2000,
        description="a download token for this path (POST /auth/download-token), for a plain "
        "link; the Authorization header works as everywhere",
    ),
]


def get_download_user(request: Request, session: SessionDep, token: TokenDep, dl: DownloadToken = None) -> User:
    """The authenticated user of a download route: a bearer token, else a download token for this very path."""
    user = user_from_token(session=session, token=token) if token else None
    if user is None and dl and not token:
        user = auth_service.user_for_jwt(session=session, token=dl, kind="download", scope=request.url.path)
    if user is None:
        raise _UNAUTHORIZED
    return user


DownloadUser = Annotated[User, Depends(get_download_user)]

_RANK = {Role.viewer.value: 0, Role.operator.value: 1, Role.admin.value: 2}


def require_role(role: Role) -> object:
    """A dependency refusing users below `role` with 403."""

    async def _check(user: CurrentUser) -> User:  # no I/O: on the event loop, no thread
        if _RANK.get(user.role, -1) < _RANK[role.value]:
            raise HTTPException(status.HTTP_403_FORBIDDEN, f"role {role.value} required (you are {user.role})")
        return user

    return _check


OperatorUser = Annotated[User, Depends(require_role(Role.operator))]
AdminUser = Annotated[User, Depends(require_role(Role.admin))]


async def require_worker(token: TokenDep) -> None:
    """Accept only the worker token."""
    if not token or not security.is_worker_token(token):
        raise _UNAUTHORIZED


WorkerAuth = Depends(require_worker)


def client_address(request: Request) -> str:
    """The client's address as the server sees it (behind a proxy: what uvicorn's forwarded-allow-ips
    trusts from X-Forwarded-For)."""
    return request.client.host if request.client is not None else ""


class Audit:
    """Records audit events of the current request's user (committed with the request's changes)."""

    def __init__(self, *, session: Session, user: User, client: str) -> None:
        self.session, self.user, self.client = session, user, client

    def __call__(self, action: str, *, target_type: str = "", target_id: int | None = None, **detail: Any) -> None:
        """Record `action` on (target_type, target_id) with `detail`."""
        audit_service.record(
            session=self.session,
            action=action,
            actor=self.user,
            target_type=target_type,
            target_id=target_id,
            client=self.client,
            detail=detail,
        )


async def get_audit(request: Request, session: SessionDep, user: CurrentUser) -> Audit:
    """The audit recorder of this request."""
    return Audit(session=session, user=user, client=client_address(request))


AuditDep = Annotated[Audit, Depends(get_audit)]
