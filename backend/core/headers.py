"""Security headers on every response, and CORS that never reflects any origin together with credentials."""

from typing import Any

from fastapi import FastAPI
from fastapi.middleware.cors import CORSMiddleware

from backend.core.config import Settings

# The UI and the 3D view may be framed by the platform's own pages only; API answers by nobody.
PAGE_CSP = "frame-ancestors 'self'; base-uri 'self'; object-src 'none'; form-action 'self'"
API_CSP = "default-src 'none'; frame-ancestors 'none'"


def security_headers(*, content_type: str, hsts_max_age_s: int) -> list[tuple[bytes, bytes]]:
    """The headers added to a response of `content_type`."""
    json_like = content_type.startswith(("application/json", "application/problem+json"))
    out = [
        (b"x-content-type-options", b"nosniff"),
        (b"referrer-policy", b"no-referrer"),
        (b"x-frame-options", b"DENY" if json_like else b"SAMEORIGIN"),
        (b"content-security-policy", (API_CSP if json_like else PAGE_CSP).encode()),
        (b"cross-origin-opener-policy", b"same-origin"),
    ]
    if hsts_max_age_s > 0:
        out.append((b"strict-transport-security", f"max-age={hsts_max_age_s}; includeSubDomains".encode()))
    return out


class SecurityHeaders:
    """ASGI middleware adding `security_headers` (a handler's own value of a header wins)."""

    def __init__(self, app: Any, *, hsts_max_age_s: int = 0) -> None:
        self.app = app
        self.hsts = hsts_max_age_s

    async def __call__(self, scope: dict[str, Any], receive: Any, send: Any) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return

        async def with_headers(message: Any) -> None:
            if message.get("type") == "http.response.start":
                headers = list(message.get("headers", []))
                have = {k.lower() for k, _ in headers}
                ctype = next((v.decode("latin-1") for k, v in headers if k.lower() == b"content-type"), "")
                for k, v in security_headers(content_type=ctype, hsts_max_age_s=self.hsts):
                    if k not in have:
                        headers.append((k, v))
                message = {**message, "headers": headers}
            await send(message)

        await self.app(scope, receive, with_headers)


def install_cors(app: FastAPI, settings: Settings) -> None:
    """CORS from UAVSIM_CORS_ORIGINS: listed origins get credentials; `*` allows any origin without them."""
    origins = [o.strip() for o in settings.CORS_ORIGINS.split(",") if o.strip()]
    if not origins:
        return
    wildcard = "*" in origins
    app.add_middleware(
        CORSMiddleware,
        allow_origins=["*"] if wildcard else origins,
        allow_credentials=not wildcard,  # never echo an arbitrary Origin together with credentials
        allow_methods=["*"],
        allow_headers=["*"],
    )
