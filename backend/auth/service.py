"""Users, passwords and API tokens."""

import secrets
from datetime import timedelta

from sqlalchemy import select
from sqlalchemy.orm import Session

from backend.auth.models import ApiToken, Role, User
from backend.core import security
from backend.core.db import utcnow
from backend.core.errors import Conflict, NotFound

MAX_TOKEN_VERSION = 2**31 - 1  # a 32-bit column on every database
# An API token's last use is kept to the minute: a script polling with one token would otherwise write (and, on
# PostgreSQL, wait for a commit to reach the disk, queued behind the same row's lock) on every request it makes.
LAST_USE_RESOLUTION = timedelta(minutes=1)


def get_by_username(*, session: Session, username: str) -> User | None:
    """The user named `username`, if any."""
    return session.scalar(select(User).where(User.username == username))


def create_user(
    *, session: Session, username: str, password: str, role: Role = Role.viewer, full_name: str = ""
) -> User:
    """Create a user with a hashed password."""
    if get_by_username(session=session, username=username) is not None:
        raise Conflict(f"user {username!r} already exists", field="username")
    user = User(
        username=username,
        hashed_password=security.hash_password(password),
        role=role.value,
        full_name=full_name,
        # a random first version: a JWT of a deleted user whose id the database hands out again (SQLite reuses
        # the highest rowid) does not match the new user
        token_version=secrets.randbelow(MAX_TOKEN_VERSION),
    )
    session.add(user)
    session.flush()
    return user


def set_password(*, session: Session, user: User, password: str) -> None:
    """Replace a user's password; every JWT issued before is revoked."""
    user.hashed_password = security.hash_password(password)
    revoke_sessions(user=user)


def set_active(*, user: User, active: bool) -> None:
    """Activate or deactivate a user; deactivation revokes every JWT (API tokens stop with the user)."""
    if user.is_active and not active:
        revoke_sessions(user=user)
    user.is_active = active


def revoke_sessions(*, user: User) -> None:
    """Invalidate every JWT of `user` (they carry the token version this bumps)."""
    user.token_version = ((user.token_version or 0) + 1) % MAX_TOKEN_VERSION


def authenticate(*, session: Session, username: str, password: str) -> User | None:
    """The active user with these credentials, else None; the same work whether the user exists or not."""
    user = get_by_username(session=session, username=username)
    if user is None or not user.is_active:
        security.burn_verify(password)
        return None
    if not security.verify_password(password, user.hashed_password):
        return None
    return user


def access_token(
    *, user: User, kind: str = "access", expires_minutes: int | None = None, scope: str | None = None
) -> str:
    """A JWT for `user` at its current token version."""
    return security.create_access_token(
        user_id=user.id, version=user.token_version or 0, kind=kind, expires_minutes=expires_minutes, scope=scope
    )


def user_for_jwt(*, session: Session, token: str, kind: str = "access", scope: str | None = None) -> User | None:
    """The active user a JWT of `kind` (and `scope`) belongs to, if it is valid and not revoked."""
    decoded = security.decode_access_token(token, kind=kind, scope=scope)
    if decoded is None:
        return None
    user = session.get(User, decoded[0])
    if user is None or not user.is_active or (user.token_version or 0) != decoded[1]:
        return None
    return user


def delete_user(*, session: Session, user: User) -> None:
    """Delete a user and their API tokens (campaigns they created stay, without a creator)."""
    session.delete(user)


def ensure_admin(*, session: Session, password: str) -> User | None:
    """Create user `admin` with `password` when it does not exist yet (first start)."""
    if not password:
        return None
    user = get_by_username(session=session, username="admin")
    if user is None:
        user = create_user(session=session, username="admin", password=password, role=Role.admin)
    return user


def create_api_token(*, session: Session, user: User, name: str, expires_days: int | None) -> tuple[ApiToken, str]:
    """Create an API token for `user`; returns the row and the secret (shown once)."""
    secret = security.new_api_token()
    tok = ApiToken(
        user_id=user.id,
        name=name,
        prefix=secret[:10],
        token_hash=security.hash_api_token(secret),
        expires_at=utcnow() + timedelta(days=expires_days) if expires_days else None,
    )
    session.add(tok)
    session.flush()
    return tok, secret


def user_for_api_token(*, session: Session, token: str) -> User | None:
    """The user owning a valid, unrevoked, unexpired API token."""
    tok = session.scalar(select(ApiToken).where(ApiToken.token_hash == security.hash_api_token(token)))
    if tok is None or tok.revoked or (tok.expires_at is not None and tok.expires_at < utcnow()):
        return None
    now = utcnow()
    if tok.last_used_at is None or now - tok.last_used_at >= LAST_USE_RESOLUTION:
        tok.last_used_at = now
    user = session.get(User, tok.user_id)
    return user if user is not None and user.is_active else None


def revoke_api_token(*, session: Session, user: User, token_id: int) -> None:
    """Revoke one of `user`'s tokens (admins: anyone's)."""
    tok = session.get(ApiToken, token_id)
    if tok is None or (tok.user_id != user.id and user.role != Role.admin.value):
        raise NotFound("api token", token_id)
    tok.revoked = True


def user_for_token(*, session: Session, token: str | None) -> User | None:
    """The user a bearer token (JWT or API token) belongs to, or None."""
    if not token:
        return None
    if token.startswith(security.API_TOKEN_PREFIX):
        return user_for_api_token(session=session, token=token)
    return user_for_jwt(session=session, token=token)
