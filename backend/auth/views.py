"""Auth and users: OAuth2 password flow, current user, users (admin), API tokens."""

from typing import Annotated

from fastapi import APIRouter, Depends, HTTPException, status
from fastapi.security import OAuth2PasswordRequestForm
from sqlalchemy import select

from backend.api.deps import AdminUser, CurrentUser, IdPath, SessionDep
from backend.auth import service
from backend.auth.models import ApiToken, Role, User
from backend.auth.schemas import ApiTokenCreate, ApiTokenOut, TokenOut, UserCreate, UserOut, UserUpdate
from backend.core import security
from backend.core.errors import Conflict, NotFound

router = APIRouter(prefix="/auth", tags=["auth"])
users_router = APIRouter(prefix="/users", tags=["users"])


@router.post("/token", response_model=TokenOut)
def login(session: SessionDep, form: Annotated[OAuth2PasswordRequestForm, Depends()]) -> TokenOut:
    """OAuth2 password flow: exchange username/password for a JWT."""
    user = service.authenticate(session=session, username=form.username, password=form.password)
    if user is None:
        raise HTTPException(
            status.HTTP_401_UNAUTHORIZED, "wrong username or password", headers={"WWW-Authenticate": "Bearer"}
        )
    return TokenOut(access_token=security.create_access_token(subject=user.username))


@router.get("/me", response_model=UserOut)
def me(user: CurrentUser) -> User:
    """The authenticated user."""
    return user


@router.get("/tokens", response_model=list[ApiTokenOut])
def list_tokens(session: SessionDep, user: CurrentUser) -> list[ApiToken]:
    """The caller's API tokens."""
    return list(session.scalars(select(ApiToken).where(ApiToken.user_id == user.id).order_by(ApiToken.id)))


@router.post("/tokens", response_model=ApiTokenOut, status_code=201)
def create_token(session: SessionDep, user: CurrentUser, body: ApiTokenCreate) -> ApiTokenOut:
    """Create an API token for the caller (the secret is returned once)."""
    tok, secret = service.create_api_token(session=session, user=user, name=body.name, expires_days=body.expires_days)
    out = ApiTokenOut.model_validate(tok)
    out.token = secret
    return out


@router.delete("/tokens/{token_id}", status_code=204)
def revoke_token(session: SessionDep, user: CurrentUser, token_id: IdPath) -> None:
    """Revoke an API token."""
    service.revoke_api_token(session=session, user=user, token_id=token_id)


@users_router.get("", response_model=list[UserOut])
def list_users(session: SessionDep, _: AdminUser) -> list[User]:
    """Every user (admin)."""
    return list(session.scalars(select(User).order_by(User.id)))


@users_router.post("", response_model=UserOut, status_code=201)
def create_user(session: SessionDep, _: AdminUser, body: UserCreate) -> User:
    """Create a user (admin)."""
    return service.create_user(
        session=session,
        username=body.username,
        password=body.password,
        role=body.role,
        full_name=body.full_name,
    )


@users_router.patch("/{user_id}", response_model=UserOut)
def update_user(session: SessionDep, admin: AdminUser, user_id: IdPath, body: UserUpdate) -> User:
    """Change a user's role, name, password or active flag (admin)."""
    user = session.get(User, user_id)
    if user is None:
        raise NotFound("user", user_id)
    if user.id == admin.id and (body.role not in (None, Role.admin) or body.is_active is False):
        raise Conflict("an admin cannot demote or deactivate themselves", field="role")
    if body.password is not None:
        service.set_password(session=session, user=user, password=body.password)
    if body.role is not None:
        user.role = body.role.value
    if body.full_name is not None:
        user.full_name = body.full_name
    if body.is_active is not None:
        user.is_active = body.is_active
    return user
