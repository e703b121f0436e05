"""Dependencies shared by the routers: DB session, current user, role checks, worker auth."""

from collections.abc import Iterator
from typing import Annotated

from fastapi import Depends, HTTPException, Path, Query, status
from fastapi.security import OAuth2PasswordBearer
from sqlalchemy.orm import Session

from backend.auth import service as auth_service
from backend.auth.models import Role, User
from backend.core import security
from backend.core.db import session_scope

oauth2_scheme = OAuth2PasswordBearer(tokenUrl="/api/v1/auth/token", auto_error=False)


def get_session() -> Iterator[Session]:
    """A session per request, committed when the handler returns without error."""
    with session_scope() as session:
        yield session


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
    if not token:
        return None
    if token.startswith(security.API_TOKEN_PREFIX):
        return auth_service.user_for_api_token(session=session, token=token)
    claims = security.decode_access_token(token)
    if claims is None or not isinstance(claims.get("sub"), str):
        return None
    user = auth_service.get_by_username(session=session, username=claims["sub"])
    return user if user is not None and user.is_active else None


def get_current_user(session: SessionDep, token: TokenDep) -> User:
    """The authenticated user, else 401."""
    user = user_from_token(session=session, token=token)
    if user is None:
        raise _UNAUTHORIZED
    return user


CurrentUser = Annotated[User, Depends(get_current_user)]

_RANK = {Role.viewer.value: 0, Role.operator.value: 1, Role.admin.value: 2}


def require_role(role: Role) -> object:
    """A dependency refusing users below `role` with 403."""

    def _check(user: CurrentUser) -> User:
        if _RANK.get(user.role, -1) < _RANK[role.value]:
            raise HTTPException(status.HTTP_403_FORBIDDEN, f"role {role.value} required (you are {user.role})")
        return user

    return _check


OperatorUser = Annotated[User, Depends(require_role(Role.operator))]
AdminUser = Annotated[User, Depends(require_role(Role.admin))]


def require_worker(token: TokenDep) -> None:
    """Accept only the worker token."""
    if not token or not security.is_worker_token(token):
        raise _UNAUTHORIZED


WorkerAuth = Depends(require_worker)
