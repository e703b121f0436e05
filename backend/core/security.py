"""Password hashing (argon2), JWT access tokens and API-token hashing."""

import hashlib
import secrets
from datetime import timedelta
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


def create_access_token(*, subject: str, expires_minutes: int | None = None) -> str:
    """A signed JWT naming the user."""
    settings = get_settings()
    minutes = expires_minutes if expires_minutes is not None else settings.ACCESS_TOKEN_EXPIRE_MINUTES
    payload = {"sub": subject, "exp": utcnow() + timedelta(minutes=minutes), "typ": "access"}
    return jwt.encode(payload, settings.SECRET_KEY, algorithm=ALGORITHM)


def decode_access_token(token: str) -> dict[str, Any] | None:
    """The claims of a valid JWT, else None."""
    try:
        claims: dict[str, Any] = jwt.decode(token, get_settings().SECRET_KEY, algorithms=[ALGORITHM])
    except jwt.PyJWTError:
        return None
    return claims


def new_api_token() -> str:
    """A fresh random API token (shown once)."""
    return API_TOKEN_PREFIX + secrets.token_urlsafe(32)


def hash_api_token(token: str) -> str:
    """The stored form of an API token."""
    return hashlib.sha256(token.encode()).hexdigest()


def is_worker_token(token: str) -> bool:
    """True when `token` is the configured worker token."""
    return secrets.compare_digest(token.encode(), get_settings().WORKER_TOKEN.encode())
