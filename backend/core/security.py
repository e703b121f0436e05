"""Password hashing (argon2), JWT access tokens and API-token hashing."""

import hashlib
import secrets
from datetime import timedelta
from functools import lru_cache
from typing import Any

import jwt
from pwdlib import PasswordHash

from backend.core.config import get_settings
from backend.core.db import utcnow

ALGORITHM = "HS256"
API_TOKEN_PREFIX = "uvs_"
_hasher = PasswordHash.recommended()


def hash_password(password: str) -> str:
    """An argon2 hash of `password`."""
    return _hasher.hash(password)


def verify_password(password: str, hashed: str) -> bool:
    """True when `password` matches `hashed`."""
    try:
        return bool(_hasher.verify(password, hashed))
    except Exception:
        return False


@lru_cache(maxsize=1)
def _dummy_hash() -> str:
    return hash_password(secrets.token_urlsafe(16))


def burn_verify(password: str) -> None:
    """Verify `password` against a throw-away hash: a missing or inactive user costs the same time as a
    real one, so response times do not tell which user names exist."""
    verify_password(password, _dummy_hash())


def create_access_token(
    *, user_id: int, version: int, kind: str = "access", expires_minutes: int | None = None, scope: str | None = None
) -> str:
    """A signed JWT of user `user_id` at token version `version` (`kind`: access, viewer for the 3D view, or
    download, valid for the one path `scope`)."""
    settings = get_settings()
    minutes = expires_minutes if expires_minutes is not None else settings.ACCESS_TOKEN_EXPIRE_MINUTES
    now = utcnow()
    payload: dict[str, Any] = {
        "sub": str(user_id),
        "ver": version,
        "typ": kind,
        "iat": now,
        "exp": now + timedelta(minutes=minutes),
    }
    if scope is not None:
        payload["scope"] = scope
    return jwt.encode(payload, settings.SECRET_KEY, algorithm=ALGORITHM)


def decode_access_token(token: str, *, kind: str = "access", scope: str | None = None) -> tuple[int, int] | None:
    """(user id, token version) of a valid, unexpired JWT of `kind` (and of `scope`, when given), else None."""
    try:
        claims: dict[str, Any] = jwt.decode(
            token, get_settings().SECRET_KEY, algorithms=[ALGORITHM], options={"require": ["exp", "sub"]}
        )
    except jwt.PyJWTError:
        return None
    sub, ver = claims.get("sub"), claims.get("ver")
    if scope is not None and claims.get("scope") != scope:
        return None
    if claims.get("typ") != kind or not isinstance(sub, str) or not sub.isdigit() or not isinstance(ver, int):
        return None
    return int(sub), ver


def new_api_token() -> str:
    """A fresh random API token (shown once)."""
    return API_TOKEN_PREFIX + secrets.token_urlsafe(32)


def hash_api_token(token: str) -> str:
    """The stored form of an API token."""
    return hashlib.sha256(token.encode()).hexdigest()


def is_worker_token(token: str) -> bool:
    """True when `token` is the configured worker token."""
    return secrets.compare_digest(token.encode(), get_settings().WORKER_TOKEN.encode())
