"""The UI's handle on the 3D viewer: is it running, select the run it shows, and the view itself.

The viser server listens on the loopback interface only; the page and its WebSocket are reached through
`/api/v1/viewer/3d/` with the platform's sign-in (`backend/viewer/proxy.py`).
"""

import asyncio

import httpx
from fastapi import APIRouter, HTTPException, Request, Response, WebSocket, status
from pydantic import BaseModel

from backend.api.deps import CurrentUser, IdPath
from backend.viewer import proxy
from backend.viewer.handle import viewer_handle

router = APIRouter(prefix="/viewer", tags=["viewer"])
VIEW_URL = proxy.COOKIE_PATH + "/"


class ViewerStatus(BaseModel):
    """Whether the 3D viewer runs, what it shows, and the address the UI embeds."""

    running: bool
    url: str | None = None
    run_id: int | None = None


def _status() -> ViewerStatus:
    v = viewer_handle()
    if v is None:
        return ViewerStatus(running=False)
    return ViewerStatus(running=True, url=VIEW_URL, run_id=v.run_id)


def _set_cookie(response: Response, request: Request, user: object) -> None:
    secure = request.url.scheme == "https" or request.headers.get("x-forwarded-proto", "") == "https"
    response.set_cookie(
        proxy.COOKIE,
        proxy.viewer_cookie(user=user),  # type: ignore[arg-type]
        max_age=proxy.COOKIE_MINUTES * 60,
        path=proxy.COOKIE_PATH,
        httponly=True,
        samesite="strict",
        secure=secure,
    )


@router.get("", response_model=ViewerStatus)
def viewer_status(_: CurrentUser) -> ViewerStatus:
    """Whether the viser 3D viewer runs, and where the UI embeds it (`url`, signed in)."""
    return _status()


@router.post("/runs/{run_id}", response_model=ViewerStatus)
def viewer_show_run(user: CurrentUser, run_id: IdPath, request: Request, response: Response) -> ViewerStatus:
    """Show this run in the 3D viewer (live while it flies, else its stored path); sets the short-lived,
    HttpOnly cookie that lets the embedded view (`url`) in."""
    v = viewer_handle()
    if v is not None:
        v.show_run(run_id)
        _set_cookie(response, request, user)
    return _status()


@router.get(
    "/3d/{path:path}",
    response_class=Response,
    responses={200: {"content": {"text/html": {}}, "description": "the viser client"}},
)
async def viewer_page(path: str, request: Request) -> Response:
    """The 3D view's page, relayed from the viser server (a bearer token or the viewer cookie)."""
    bearer, cookie = proxy.credentials(request.headers, request.cookies, request.query_params)
    if not await asyncio.to_thread(proxy.allowed, bearer, cookie):
        raise HTTPException(
            status.HTTP_401_UNAUTHORIZED, "sign in to see the 3D view", headers={"WWW-Authenticate": "Bearer"}
        )
    v = viewer_handle()
    if v is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, "the 3D viewer is not running on this server")
    try:
        code, headers, body = await proxy.fetch_page(
            port=v.port, path=path, accept_encoding=request.headers.get("accept-encoding", "")
        )
    except (OSError, httpx.HTTPError):
        raise HTTPException(status.HTTP_502_BAD_GATEWAY, "the 3D viewer does not answer") from None
    return Response(body, status_code=code, headers=headers)


@router.websocket("/3d")
async def viewer_socket(websocket: WebSocket) -> None:
    """The viser client's WebSocket, relayed to the viser server while the credentials stay valid."""
    v = viewer_handle()
    if v is None:
        await websocket.close(code=1011, reason="the 3D viewer is not running")
        return
    await proxy.relay(websocket, port=v.port)
