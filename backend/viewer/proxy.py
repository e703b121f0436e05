"""The viser 3D view behind the platform's sign-in: its page and its WebSocket relayed from the loopback port.

The viser server listens on 127.0.0.1 only; the browser loads `/api/v1/viewer/3d/` (and the viser client
opens its WebSocket on `/api/v1/viewer/3d?view=<view_id>`, given in the page's `?websocket=` parameter) with
either a bearer token or the short-lived, HttpOnly viewer cookie the API sets when the UI opens a view of a run
(`POST /api/v1/viewer/runs/{id}`). The view id is passed on to the viser server, which gives that client the
view's own scene; a view belongs to the user who opened it. The WebSocket is closed when the user is
deactivated or the credential revoked, as the live stream is.
"""

import asyncio
import contextlib
from collections.abc import Callable
from typing import Any
from urllib.parse import urlencode

import httpx
import websockets
from fastapi import WebSocket
from sqlalchemy.orm import Session
from websockets.asyncio.client import connect

from backend.auth import service as auth_service
from backend.auth.models import User
from backend.core.db import new_session

COOKIE = "uavsim_viewer"
COOKIE_PATH = "/api/v1/viewer/3d"
COOKIE_MINUTES = 12 * 60
UPSTREAM_HOST = "127.0.0.1"
RECHECK_S = 2.0
# what the viser client may ask for: its page (and nothing outside it; viser serves a single file)
_PASS_HEADERS = ("content-type", "content-encoding", "cache-control", "etag", "last-modified")


def viewer_cookie(*, user: User) -> str:
    """A JWT of kind `viewer` for the 3D view's cookie (revoked like the user's other JWTs)."""
    return auth_service.access_token(user=user, kind="viewer", expires_minutes=COOKIE_MINUTES)


def viewer_user(*, session: Session, bearer: str | None, cookie: str | None) -> User | None:
    """The user a 3D-view request belongs to: a bearer token (JWT or API token), else the viewer cookie."""
    if bearer:
        return auth_service.user_for_token(session=session, token=bearer)
    if cookie:
        return auth_service.user_for_jwt(session=session, token=cookie, kind="viewer")
    return None


def credentials(headers: Any, cookies: dict[str, str], query: Any) -> tuple[str | None, str | None]:
    """(bearer token, viewer cookie) of a request: Authorization header or `?token=`, and the cookie."""
    auth = headers.get("authorization", "")
    bearer = auth[7:] if auth.lower().startswith("bearer ") else (query.get("token") or None)
    return bearer, cookies.get(COOKIE)


def allowed(bearer: str | None, cookie: str | None) -> bool:
    """True when the credentials belong to an active user (own session: call it in a thread)."""
    return user_id_of(bearer, cookie) is not None


def user_id_of(bearer: str | None, cookie: str | None) -> int | None:
    """The id of the active user the credentials belong to, or None (own session: call it in a thread)."""
    with new_session() as s:
        user = viewer_user(session=s, bearer=bearer, cookie=cookie)
        return user.id if user is not None else None


async def fetch_page(*, port: int, path: str, accept_encoding: str) -> tuple[int, dict[str, str], bytes]:
    """GET `path` from the viser server on the loopback port: status, headers worth passing on, and the body
    as sent (still gzip-encoded when the browser accepts it; the page is about 1 MB)."""
    async with (
        httpx.AsyncClient(base_url=f"http://{UPSTREAM_HOST}:{port}", timeout=10.0) as client,
        client.stream("GET", "/" + path.lstrip("/"), headers={"Accept-Encoding": accept_encoding}) as resp,
    ):
        body = b"".join([chunk async for chunk in resp.aiter_raw()])
        headers = {k: v for k, v in resp.headers.items() if k.lower() in _PASS_HEADERS}
        return resp.status_code, headers, body


async def relay(
    websocket: WebSocket, *, port: int, view_id: str | None = None, view_owner: Callable[[str], int | None]
) -> None:
    """Accept `websocket` if its credentials are valid (and the view, if any, is the user's), then relay it to
    the viser server, with the view id, until either side closes or the credentials stop being valid."""
    bearer, cookie = credentials(websocket.headers, websocket.cookies, websocket.query_params)
    uid = await asyncio.to_thread(user_id_of, bearer, cookie)
    if uid is None:
        await websocket.close(code=1008, reason="authorization: sign in to see the 3D view")
        return
    if view_id is not None and await asyncio.to_thread(view_owner, view_id) != uid:
        await websocket.close(code=1008, reason="view: no such 3D view of yours (open it again)")
        return
    query = "?" + urlencode({"view": view_id}) if view_id else ""
    offered = [p.strip() for p in websocket.headers.get("sec-websocket-protocol", "").split(",") if p.strip()]
    try:
        upstream = await connect(
            f"ws://{UPSTREAM_HOST}:{port}/{query}",
            subprotocols=offered or None,  # type: ignore[arg-type]
            max_size=None,
            open_timeout=10,
        )
    except (OSError, websockets.WebSocketException):
        await websocket.close(code=1011, reason="the 3D viewer is not running")
        return
    await websocket.accept(subprotocol=upstream.subprotocol)

    async def down() -> None:  # viser -> browser
        async for msg in upstream:
            if isinstance(msg, bytes):
                await websocket.send_bytes(msg)
            else:
                await websocket.send_text(msg)

    async def up() -> None:  # browser -> viser
        while True:
            msg = await websocket.receive()
            if msg["type"] == "websocket.disconnect":
                return
            if msg.get("bytes") is not None:
                await upstream.send(msg["bytes"])
            elif msg.get("text") is not None:
                await upstream.send(msg["text"])

    async def watch() -> None:
        while True:
            await asyncio.sleep(RECHECK_S)
            if not await asyncio.to_thread(allowed, bearer, cookie):
                return

    tasks = {asyncio.create_task(down()), asyncio.create_task(up()), watch_task := asyncio.create_task(watch())}
    try:
        done, _ = await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
        with contextlib.suppress(Exception):
            if watch_task in done:
                await websocket.close(code=1008, reason="authorization: token revoked or user deactivated")
            else:
                await websocket.close()
    finally:
        for t in tasks:
            t.cancel()
        with contextlib.suppress(Exception):
            await upstream.close()
