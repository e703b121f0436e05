"""Auth and users: OAuth2 password flow, current user, users (admin), API tokens."""

from typing import Annotated

from fastapi import APIRouter, Depends, HTTPException, Request, status
from fastapi.security import OAuth2PasswordRequestForm
from sqlalchemy import select

from backend.api.deps import AdminUser, AuditDep, CurrentUser, IdPath, SessionDep, client_address
from backend.audit import service as audit_service
from backend.auth import service, throttle
from backend.auth.models import ApiToken, Role, User
from backend.auth.schemas import (
    ApiTokenCreate,
    ApiTokenOut,
    DownloadTokenCreate,
    DownloadTokenOut,
    TokenOut,
    UserCreate,
    UserOut,
    UserUpdate,
)
from backend.core.config import get_settings
from backend.core.errors import Conflict, NotFound

router = APIRouter(prefix="/auth", tags=["auth"])
users_router = APIRouter(prefix="/users", tags=["users"])


@router.post("/token", response_model=TokenOut)
def login(session: SessionDep, request: Request, form: Annotated[OAuth2PasswordRequestForm, Depends()]) -> TokenOut:
    """OAuth2 password flow: exchange username/password for a JWT. Repeated failures of a user name or from
    an address are throttled (429 with Retry-After)."""
    client = client_address(request)
    keys = [throttle.user_key(form.username), throttle.address_key(client)]
    wait = throttle.retry_after(session=session, keys=keys)
    if wait is not None:
        raise HTTPException(
            status.HTTP_429_TOO_MANY_REQUESTS,
            f"too many failed sign-ins: try again in {wait} s",
            headers={"Retry-After": str(wait)},
        )
    user = service.authenticate(session=session, username=form.username, password=form.password)
    if user is None:
        throttle.record_failure(session=session, keys=keys)
        audit_service.record(
            session=session, action="auth.login_failed", actor=None, actor_name=form.username, client=client
        )
        session.commit()  # the failure counts even though the request fails
        raise HTTPException(
            status.HTTP_401_UNAUTHORIZED, "wrong username or password", headers={"WWW-Authenticate": "Bearer"}
        )
    throttle.record_success(session=session, username=form.username)
    audit_service.record(session=session, action="auth.login", actor=user, client=client)
    return TokenOut(access_token=service.access_token(user=user))


@router.post("/download-token", response_model=DownloadTokenOut)
def download_token(user: CurrentUser, body: DownloadTokenCreate) -> DownloadTokenOut:
    """A short-lived token that opens one report or data-set path by a plain link (`?dl=`), so the browser
    downloads it itself; revoked with the user's other JWTs."""
    minutes = get_settings().DOWNLOAD_TOKEN_MINUTES
    token = service.access_token(user=user, kind="download", expires_minutes=minutes, scope=body.path)
    return DownloadTokenOut(path=body.path, token=token, expires_in_s=minutes * 60)


@router.get("/me", response_model=UserOut)
def me(user: CurrentUser) -> User:
    """The authenticated user."""
    return user


@router.get("/tokens", response_model=list[ApiTokenOut])
def list_tokens(session: SessionDep, user: CurrentUser) -> list[ApiToken]:
    """The caller's API tokens."""
    return list(session.scalars(select(ApiToken).where(ApiToken.user_id == user.id).order_by(ApiToken.id)))


@router.post("/tokens", response_model=ApiTokenOut, status_code=201)
def create_token(session: SessionDep, user: CurrentUser, body: ApiTokenCreate, audit: AuditDep) -> ApiTokenOut:
    """Create an API token for the caller (the secret is returned once)."""
    tok, secret = service.create_api_token(session=session, user=user, name=body.name, expires_days=body.expires_days)
    audit("token.create", target_type="api_token", target_id=tok.id, name=tok.name, prefix=tok.prefix)
    out = ApiTokenOut.model_validate(tok)
    out.token = secret
    return out


@router.delete("/tokens/{token_id}", status_code=204)
def revoke_token(session: SessionDep, user: CurrentUser, token_id: IdPath, audit: AuditDep) -> None:
    """Revoke an API token."""
    service.revoke_api_token(session=session, user=user, token_id=token_id)
    audit("token.revoke", target_type="api_token", target_id=token_id)


@users_router.get("", response_model=list[UserOut])
def list_users(session: SessionDep, _: AdminUser) -> list[User]:
    """Every user (admin)."""
    return list(session.scalars(select(User).order_by(User.id)))


@users_router.post("", response_model=UserOut, status_code=201)
def create_user(session: SessionDep, _: AdminUser, body: UserCreate, audit: AuditDep) -> User:
    """Create a user (admin)."""
    user = service.create_user(
        session=session,
        username=body.username,
        password=body.password,
        role=body.role,
        full_name=body.full_name,
    )
    audit("user.create", target_type="user", target_id=user.id, username=user.username, role=user.role)
    return user


@users_router.patch("/{user_id}", response_model=UserOut)
def update_user(session: SessionDep, admin: AdminUser, user_id: IdPath, body: UserUpdate, audit: AuditDep) -> User:
    """Change a user's role, name, password or active flag (admin). A new password or a deactivation signs
    the user out everywhere (their JWTs are revoked, open live views closed)."""
    user = session.get(User, user_id)
    if user is None:
        raise NotFound("user", user_id)
    if user.id == admin.id and (body.role not in (None, Role.admin) or body.is_active is False):
        raise Conflict("an admin cannot demote or deactivate themselves", field="role")
    changes: dict[str, object] = {}
    if body.password is not None:
        service.set_password(session=session, user=user, password=body.password)
        changes["password"] = "changed"
    if body.role is not None and body.role.value != user.role:
        changes["role"] = [user.role, body.role.value]
        user.role = body.role.value
    if body.full_name is not None:
        user.full_name = body.full_name
    if body.is_active is not None and body.is_active != user.is_active:
        changes["is_active"] = [user.is_active, body.is_active]
        service.set_active(user=user, active=body.is_active)
    audit("user.update", target_type="user", target_id=user.id, username=user.username, **changes)
    return user


@users_router.delete("/{user_id}", status_code=204)
def delete_user(session: SessionDep, admin: AdminUser, user_id: IdPath, audit: AuditDep) -> None:
    """Delete a user and their API tokens (admin; not oneself). Their campaigns stay, without a creator."""
    user = session.get(User, user_id)
    if user is None:
        raise NotFound("user", user_id)
    if user.id == admin.id:
        raise Conflict("an admin cannot delete themselves", field="user_id")
    audit("user.delete", target_type="user", target_id=user.id, username=user.username, role=user.role)
    service.delete_user(session=session, user=user)
