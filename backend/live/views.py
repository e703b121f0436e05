"""Live: the viewers' WebSocket and the workers' ingest endpoint."""

import asyncio
import json
from datetime import timedelta
from typing import Annotated, Any

from fastapi import APIRouter, Body, Header, WebSocket, WebSocketDisconnect, status

from backend.api.deps import IdPath, WorkerAuth, user_from_token
from backend.core.db import new_session, utcnow
from backend.core.errors import APIError
from backend.live.hub import get_hub
from backend.live.schemas import LiveEnd, LiveHello, LiveMessage
from backend.runs.models import FINAL_RUN, Run, RunStatus

FINAL_STATUSES = {s.value for s in FINAL_RUN}
# The worker's closing messages (events, `end`) arrive just after it stored the run's final state.
INGEST_GRACE_S = 30.0
MAX_BATCH = 1000
# How often an open WebSocket re-checks its token (a deactivated user or a revoked token is closed).
AUTH_RECHECK_S = 2.0

router = APIRouter(tags=["live"])


def _claim_error(run_id: int, task_id: str | None) -> str | None:
    """Why a worker may not publish into `run_id` now (None: it may)."""
    with new_session() as s:
        run = s.get(Run, run_id)
        if run is None:
            return f"run {run_id} not found"
        if not task_id or run.task_id != task_id:
            return f"run {run_id} is not claimed by this task"
        if run.status == RunStatus.running.value:
            return None
        recent = run.finished_at is not None and utcnow() - run.finished_at < timedelta(seconds=INGEST_GRACE_S)
        return None if recent else f"run {run_id} is {run.status}, not running"


@router.post("/ingest/runs/{run_id}/live", dependencies=[WorkerAuth], status_code=204)
async def ingest(
    run_id: IdPath,
    batch: Annotated[list[LiveMessage], Body(max_length=MAX_BATCH)],
    x_uavsim_task: Annotated[str | None, Header(max_length=100, description="the task id that claimed the run")] = None,
) -> None:
    """Workers push a batch of live messages of the run their task claimed, while it runs."""
    refused = await asyncio.to_thread(_claim_error, run_id, x_uavsim_task)
    if refused is not None:
        raise APIError(409, refused, field="run_id")
    await get_hub().publish(run_id, [m.model_dump(mode="json") for m in batch])


def _authorised(token: str | None, run_id: int) -> tuple[bool, str | None]:
    with new_session() as s:
        user = user_from_token(session=s, token=token)
        if user is None:
            return False, None
        run = s.get(Run, run_id)
        return True, run.status if run is not None else None


@router.websocket("/ws/runs/{run_id}")
async def run_stream(websocket: WebSocket, run_id: IdPath) -> None:
    """Frames (≥ 25 Hz) and events of a running run; a late joiner first gets the recent past.

    Auth: `?token=<JWT or API token>` or an `Authorization: Bearer` header. Messages are JSON objects with
    `type` = hello | start | frame | event | end (`LiveViewerMessage` in the OpenAPI document's components).
    """
    token = websocket.query_params.get("token")
    auth = websocket.headers.get("authorization", "")
    if not token and auth.lower().startswith("bearer "):
        token = auth[7:]
    ok, run_status = await asyncio.to_thread(_authorised, token, run_id)
    if not ok:
        await websocket.close(code=status.WS_1008_POLICY_VIOLATION, reason="authorization: invalid or missing token")
        return
    if run_status is None:
        await websocket.close(code=status.WS_1008_POLICY_VIOLATION, reason=f"run_id: run {run_id} not found")
        return
    await websocket.accept()
    hello = LiveHello(type="hello", run_id=run_id, status=RunStatus(run_status))
    await websocket.send_json(hello.model_dump(mode="json"))

    async def pump() -> None:
        async for msg in get_hub().subscribe(run_id):
            if msg.get("type") == "keepalive":
                st = await asyncio.to_thread(_authorised, token, run_id)
                if st[1] in FINAL_RUN:
                    end = LiveEnd.model_validate({"type": "end", "run_id": run_id, "status": st[1]})
                    await websocket.send_json(end.model_dump(mode="json"))
                    return
                continue
            await websocket.send_text(json.dumps(msg))
            if msg.get("type") == "end":
                return

    async def drain() -> Any:
        while True:
            await websocket.receive_text()

    async def watch() -> None:
        # the user deactivated, the password changed (JWT revoked) or the API token revoked: close
        while True:
            await asyncio.sleep(AUTH_RECHECK_S)
            still, _ = await asyncio.to_thread(_authorised, token, run_id)
            if not still:
                return

    pump_task = asyncio.create_task(pump())
    drain_task = asyncio.create_task(drain())
    watch_task = asyncio.create_task(watch())
    tasks = {pump_task, drain_task, watch_task}
    try:
        done, pending = await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
        for t in pending:
            t.cancel()
        if watch_task in done:
            await websocket.close(
                code=status.WS_1008_POLICY_VIOLATION, reason="authorization: token revoked or user deactivated"
            )
        elif pump_task in done and pump_task.exception() is None:
            await websocket.close()
    except (WebSocketDisconnect, RuntimeError):
        pass
    finally:
        for t in tasks:
            t.cancel()
