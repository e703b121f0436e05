"""The UI's handle on the 3D viewer: is it running, open a view of a run, move a view's replay cursor, and the
view itself.

The viser server listens on the loopback interface only; the page and its WebSocket are reached through
`/api/v1/viewer/3d/` with the platform's sign-in (`backend/viewer/proxy.py`). Each view (one embedded page) has
its own scene: its run, replayed at its cursor (docs/architecture.md "3D view").
"""

import asyncio
from typing import Annotated

import httpx
from fastapi import APIRouter, HTTPException, Path, Request, Response, WebSocket, status
from pydantic import BaseModel, Field

from backend.api.deps import CurrentUser, IdPath, SessionDep
from backend.auth.models import User
from backend.runs.models import Run
from backend.viewer import proxy
from backend.viewer.handle import RemoteViewer, viewer_handle
from backend.viewer.selection import VIEW_ID_RE, ViewState, valid_view_id
from backend.viewer.service import ViewerService

router = APIRouter(prefix="/viewer", tags=["viewer"])
VIEW_URL = proxy.COOKIE_PATH + "/"
SOCKET_PATH = proxy.COOKIE_PATH
MAX_T_S = 1.0e6


class ViewerStatus(BaseModel):
    """Whether the 3D viewer runs, and the page the UI embeds."""

    running: bool
    url: str | None = None


class ViewerView(ViewerStatus):
    """One embedded 3D view: its run, its replay cursor, and where its viser client connects."""

    view_id: str | None = None
    run_id: int | None = None
    t_s: float | None = Field(default=None, description="the replay cursor (s); null: the run's end, or live")
    socket_path: str | None = Field(
        default=None, description="the WebSocket path (with `?view=`) to pass in the page's `?websocket=` parameter"
    )


class CursorIn(BaseModel):
    """Where the replay cursor is (s since the run's start); null follows the run's end, or live."""

    t_s: float | None = Field(..., ge=0.0, le=MAX_T_S)


ViewIdPath = Annotated[str, Path(min_length=16, max_length=64, pattern=VIEW_ID_RE.pattern)]


def _view_out(view_id: str, state: ViewState) -> ViewerView:
    return ViewerView(
        running=True,
        url=VIEW_URL,
        view_id=view_id,
        run_id=state.run_id,
        t_s=state.t_s,
        socket_path=f"{SOCKET_PATH}?view={view_id}",
    )


def _set_cookie(response: Response, request: Request, user: User) -> None:
    secure = request.url.scheme == "https" or request.headers.get("x-forwarded-proto", "") == "https"
    response.set_cookie(
        proxy.COOKIE,
        proxy.viewer_cookie(user=user),
        max_age=proxy.COOKIE_MINUTES * 60,
        path=proxy.COOKIE_PATH,
        httponly=True,
        samesite="strict",
        secure=secure,
    )


def _own_view(view_id: str, user: User) -> tuple[ViewerService | RemoteViewer, ViewState]:
    v = viewer_handle()
    if v is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, "the 3D viewer is not running on this server")
    state = v.view(view_id) if valid_view_id(view_id) else None
    if state is None or state.user_id != user.id:
        raise HTTPException(status.HTTP_404_NOT_FOUND, "view_id: no such 3D view of yours (open it again)")
    return v, state


@router.get("", response_model=ViewerStatus)
def viewer_status(_: CurrentUser) -> ViewerStatus:
    """Whether the viser 3D viewer runs, and the page the UI embeds (`url`, signed in)."""
    return ViewerStatus(running=True, url=VIEW_URL) if viewer_handle() is not None else ViewerStatus(running=False)


@router.post("/runs/{run_id}", response_model=ViewerView)
def viewer_open_view(
    user: CurrentUser, run_id: IdPath, session: SessionDep, request: Request, response: Response
) -> ViewerView:
    """Open a 3D view of this run (live while it flies, else its stored path): a `view_id` of its own, so each
    embedded page shows its own run; sets the short-lived, HttpOnly cookie that lets the embedded view in."""
    v = viewer_handle()
    if v is None:
        return ViewerView(running=False)
    if session.get(Run, run_id) is None:
        raise HTTPException(status.HTTP_404_NOT_FOUND, f"run_id: no run {run_id}")
    view_id = v.open_view(run_id=run_id, user_id=user.id)
    _set_cookie(response, request, user)
    return _view_out(view_id, ViewState(run_id=run_id, user_id=user.id))


@router.get("/views/{view_id}", response_model=ViewerView)
def viewer_view(user: CurrentUser, view_id: ViewIdPath) -> ViewerView:
    """One of your 3D views: its run and replay cursor."""
    _, state = _own_view(view_id, user)
    return _view_out(view_id, state)


@router.put("/views/{view_id}/cursor", response_model=ViewerView)
def viewer_set_cursor(user: CurrentUser, view_id: ViewIdPath, body: CursorIn) -> ViewerView:
    """Move one of your views' replay cursor: the view's aircraft takes the recorded pose at `t_s`."""
    v, state = _own_view(view_id, user)
    v.set_cursor(view_id, state, body.t_s)
    return _view_out(view_id, ViewState(run_id=state.run_id, user_id=state.user_id, t_s=body.t_s))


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
    """The viser client's WebSocket (`?view=<view_id>`: that view's scene), relayed to the viser server while the
    credentials stay valid."""
    v = viewer_handle()
    if v is None:
        await websocket.close(code=1011, reason="the 3D viewer is not running")
        return
    view_id = websocket.query_params.get("view") or None
    if view_id is not None and not VIEW_ID_RE.match(view_id):
        await websocket.close(code=1008, reason="view: not a view id")
        return

    def owner(vid: str) -> int | None:
        st = v.view(vid)
        return st.user_id if st is not None else None

    await proxy.relay(websocket, port=v.port, view_id=view_id, view_owner=owner)
