"""Late joiners of a run's live stream get the run's events even when the recent past has lost them: events come
as the engine makes them, among many frames (docs/api.md, live). In-process hub and real Redis alike."""

import asyncio
from typing import Any

from support.services import redis_test_url

from backend.live.hub import MemoryHub, RedisHub


def _event(t: float, kind: str, name: str) -> dict[str, Any]:
    return {"type": "event", "run_id": 1, "t_s": t, "kind": kind, "name": name, "reason": "", "data": {}, "sent_at": 0}


def _frame(t: float) -> dict[str, Any]:
    return {"type": "frame", "run_id": 1, "t_s": t}


def _flight() -> list[dict[str, Any]]:
    """A flight whose early events are far older than the 5 messages of recent past the hubs keep here."""
    out: list[dict[str, Any]] = [{"type": "start", "run_id": 1}, _event(0.0, "phase", "launch")]
    out += [_frame(0.1 * i) for i in range(1, 30)]
    out.append(_event(3.0, "fault_onset", "servo.stuck"))
    out += [_frame(3.0 + 0.1 * i) for i in range(1, 30)]
    out.append(_event(6.0, "diagnosis", "fault_detected"))
    out += [_frame(6.0 + 0.1 * i) for i in range(1, 3)]
    return out


async def _late_join(hub: Any, run_id: int, messages: list[dict[str, Any]]) -> list[dict[str, Any]]:
    await hub.publish(run_id, messages)
    await hub.publish(run_id, [{"type": "end", "run_id": run_id, "status": "completed"}])
    return [m async for m in hub.subscribe(run_id)]


def _check(got: list[dict[str, Any]]) -> None:
    events = [(m["kind"], m["name"]) for m in got if m["type"] == "event"]
    # every event once, in order, though only the detection is still in the recent past
    assert events == [("phase", "launch"), ("fault_onset", "servo.stuck"), ("diagnosis", "fault_detected")], got
    # then the recent past as it was (its last 5 messages): a frame, the detection, two frames, the end
    assert [m["type"] for m in got[-5:]] == ["frame", "event", "frame", "frame", "end"], got
    assert sum(m["type"] == "frame" for m in got) == 3


def test_memory_hub_keeps_the_events_for_late_joiners() -> None:
    hub = MemoryHub(recent=5)
    _check(asyncio.run(_late_join(hub, 1, _flight())))


def test_memory_hub_forgets_the_events_of_an_earlier_attempt() -> None:
    hub = MemoryHub(recent=5)
    retry = [{"type": "start", "run_id": 1}, _event(0.0, "phase", "launch"), *[_frame(0.1 * i) for i in range(1, 9)]]
    got = asyncio.run(_late_join(hub, 1, _flight() + retry))
    assert [(m["kind"], m["name"]) for m in got if m["type"] == "event"] == [("phase", "launch")]


def test_redis_hub_keeps_the_events_for_late_joiners() -> None:
    async def main() -> list[dict[str, Any]]:
        hub = RedisHub(redis_test_url(), recent=5)
        try:
            return await _late_join(hub, 41, _flight())
        finally:
            await hub.close()

    _check(asyncio.run(main()))


def test_redis_hub_forgets_the_events_of_an_earlier_attempt() -> None:
    async def main() -> list[dict[str, Any]]:
        hub = RedisHub(redis_test_url(), recent=5)
        retry = [{"type": "start", "run_id": 42}, _event(0.0, "phase", "launch")]
        retry += [_frame(0.1 * i) for i in range(1, 9)]
        try:
            return await _late_join(hub, 42, _flight() + retry)
        finally:
            await hub.close()

    got = asyncio.run(main())
    assert [(m["kind"], m["name"]) for m in got if m["type"] == "event"] == [("phase", "launch")]
