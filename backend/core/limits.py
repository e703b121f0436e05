"""Request body size limits per route: 413 naming `body`, before the body is read into memory.

Checked on Content-Length when there is one, and on the bytes actually received otherwise (chunked
uploads), so no route ever buffers more than its limit.
"""

import json
from typing import Any

from fastapi import HTTPException

from backend.core.config import Settings, get_settings

API = "/api/v1"
MAX_DIAGNOSER_FILE_BYTES = 64 << 20  # an uploaded diagnoser (the shipped one, 300 trees, is 1.3 MB)


def body_limit(path: str, method: str, settings: Settings) -> int:
    """The largest body (bytes) a request to `path` may carry."""
    return _limit(path, method, settings)[0]


def _limit(path: str, method: str, settings: Settings) -> tuple[int, str]:
    """The limit of `path` and the setting that sets it ("" when it is not a setting)."""
    if method == "POST" and path in (f"{API}/campaigns", f"{API}/campaigns/validate"):
        return settings.MAX_SPEC_BODY_BYTES, "UAVSIM_MAX_SPEC_BODY_BYTES"  # a campaign spec
    if method == "POST" and path == f"{API}/diagnosers/upload":
        return MAX_DIAGNOSER_FILE_BYTES, ""
    if method == "POST" and path == f"{API}/flights":
        return settings.MAX_FLIGHT_UPLOAD_BYTES, "UAVSIM_MAX_FLIGHT_UPLOAD_BYTES"  # a flight log (+ mapping)
    if path.startswith(f"{API}/ingest/"):
        return settings.MAX_INGEST_BODY_BYTES, "UAVSIM_MAX_INGEST_BODY_BYTES"  # a worker's batch of live messages
    return settings.MAX_BODY_BYTES, "UAVSIM_MAX_BODY_BYTES"


class BodyTooLarge(HTTPException):
    """Raised from `receive` when a body without (or with a false) Content-Length exceeds its limit.

    An HTTPException, so FastAPI's body parsing passes it on to the error handlers (a 413 naming `body`).
    """

    def __init__(self, limit: int, setting: str = "") -> None:
        super().__init__(413, _message(limit, setting))


def _message(limit: int, setting: str) -> str:
    return f"request body larger than {limit:,} bytes" + (f" ({setting})" if setting else "")


def _too_large(limit: int, setting: str) -> tuple[dict[str, Any], bytes]:
    message = _message(limit, setting)
    body = json.dumps({"detail": f"body: {message}", "field": "body", "message": message}).encode()
    start = {
        "type": "http.response.start",
        "status": 413,
        "headers": [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode())],
    }
    return start, body


class LimitBody:
    """ASGI middleware enforcing `body_limit`."""

    def __init__(self, app: Any) -> None:
        self.app = app

    async def __call__(self, scope: dict[str, Any], receive: Any, send: Any) -> None:
        if scope["type"] != "http" or scope.get("method") in ("GET", "HEAD", "OPTIONS"):
            await self.app(scope, receive, send)
            return
        limit, setting = _limit(scope.get("path", ""), scope.get("method", ""), get_settings())
        for name, value in scope.get("headers", []):
            if name == b"content-length":
                try:
                    declared = int(value)
                except ValueError:
                    declared = 0
                if declared > limit:
                    await self._refuse(send, limit, setting)
                    return
        received = 0
        started = False

        async def counted_receive() -> Any:
            nonlocal received
            message = await receive()
            if message.get("type") == "http.request":
                received += len(message.get("body", b""))
                if received > limit:
                    raise BodyTooLarge(limit, setting)
            return message

        async def watched_send(message: Any) -> None:
            nonlocal started
            if message.get("type") == "http.response.start":
                started = True
            await send(message)

        try:
            await self.app(scope, counted_receive, watched_send)
        except BodyTooLarge:
            if not started:
                await self._refuse(send, limit, setting)

    @staticmethod
    async def _refuse(send: Any, limit: int, setting: str) -> None:
        start, body = _too_large(limit, setting)
        await send(start)
        await send({"type": "http.response.body", "body": body})
