"""Live frames of running runs, fanned out to any number of viewers, with the recent past kept.

Two sources behind one interface:
- `MemoryHub` (embedded mode): workers POST frames to the backend's ingest endpoint, the backend keeps a
  capped deque per run and pushes to every subscribed WebSocket;
- `RedisHub` (production): workers XADD to a capped Redis stream per run (`MAXLEN ~ N`); each viewer reads
  the stream's tail (the recent past) then blocks on XREAD for new entries. Any backend replica can serve
  any viewer.

Events (phase, mode, fault onset, the online detection, ...) come as the engine makes them, among hundreds of
frames: the recent past would soon lose them, so each source also keeps the run's events since its `start`
(up to `MAX_EVENTS`) and a late joiner gets the older ones first, then the recent past.
"""

import asyncio
import json
from collections import deque
from collections.abc import AsyncIterator
from dataclasses import dataclass, field
from typing import Any, Protocol

import redis.asyncio as aioredis

from backend.core.config import get_settings

STREAM_KEY = "uavsim:live:{run_id}"
EVENTS_KEY = "uavsim:live:{run_id}:events"
STREAM_TTL_S = 3600
MAX_EVENTS = 2000  # events kept per run for late joiners (a run makes tens)


def queue_redis_writes(pipe: Any, *, run_id: int, messages: list[dict[str, Any]], recent: int) -> None:
    """Queue on a Redis pipeline (sync or asyncio) the writes of a run's live messages: the capped stream and
    the run's events since its `start`. Shared by the worker's publisher and `RedisHub.publish`."""
    key, events = STREAM_KEY.format(run_id=run_id), EVENTS_KEY.format(run_id=run_id)
    for msg in messages:
        text = json.dumps(msg)
        if msg.get("type") == "start":
            pipe.delete(events)  # a retried run starts over
        elif msg.get("type") == "event":
            pipe.rpush(events, text)
        pipe.xadd(key, {"d": text}, maxlen=recent, approximate=True)
    pipe.ltrim(events, -MAX_EVENTS, -1)
    pipe.expire(key, STREAM_TTL_S)
    pipe.expire(events, STREAM_TTL_S)


class LiveSource(Protocol):
    """Where a WebSocket reads a run's live messages."""

    async def publish(self, run_id: int, messages: list[dict[str, Any]]) -> None:
        """Append messages of a run."""

    def subscribe(self, run_id: int) -> AsyncIterator[dict[str, Any]]:
        """The recent past, then live messages, until the run ends."""


@dataclass
class _Channel:
    recent: deque[dict[str, Any]]
    events: deque[dict[str, Any]] = field(default_factory=lambda: deque(maxlen=MAX_EVENTS))
    subscribers: set[asyncio.Queue[dict[str, Any]]] = field(default_factory=set)
    ended: bool = False


class MemoryHub:
    """In-process fan-out (one backend process, embedded mode)."""

    def __init__(self, recent: int = 250) -> None:
        self.recent = recent
        self.channels: dict[int, _Channel] = {}

    def _channel(self, run_id: int) -> _Channel:
        ch = self.channels.get(run_id)
        if ch is None:
            ch = self.channels[run_id] = _Channel(recent=deque(maxlen=self.recent))
        return ch

    async def publish(self, run_id: int, messages: list[dict[str, Any]]) -> None:
        """Append and push to subscribers (slow subscribers drop frames, never events)."""
        ch = self._channel(run_id)
        for msg in messages:
            if msg.get("type") == "start":
                ch.recent.clear()
                ch.events.clear()
                ch.ended = False
            elif msg.get("type") == "event":
                ch.events.append(msg)
            ch.recent.append(msg)
            if msg.get("type") == "end":
                ch.ended = True
            for q in list(ch.subscribers):
                if q.full() and msg.get("type") == "frame":
                    continue
                if q.full():
                    q.get_nowait()
                q.put_nowait(msg)

    async def subscribe(self, run_id: int) -> AsyncIterator[dict[str, Any]]:
        """The recent past, then live messages until `end`."""
        ch = self._channel(run_id)
        q: asyncio.Queue[dict[str, Any]] = asyncio.Queue(maxsize=1000)
        recent = list(ch.recent)
        in_recent = {id(m) for m in recent}
        backlog = [e for e in ch.events if id(e) not in in_recent] + recent  # older events first
        ch.subscribers.add(q)
        try:
            for msg in backlog:
                yield msg
            if ch.ended:
                return
            while True:
                msg = await q.get()
                yield msg
                if msg.get("type") == "end":
                    return
        finally:
            ch.subscribers.discard(q)


class RedisHub:
    """Redis streams: capped per-run stream, tail for late joiners, XREAD BLOCK for live."""

    def __init__(self, url: str, recent: int = 250) -> None:
        self.url = url
        self.recent = recent
        self.redis: Any = aioredis.from_url(url)

    async def publish(self, run_id: int, messages: list[dict[str, Any]]) -> None:
        """XADD each message (capped), refresh the key's TTL."""
        pipe = self.redis.pipeline(transaction=False)
        queue_redis_writes(pipe, run_id=run_id, messages=messages, recent=self.recent)
        await pipe.execute()

    async def subscribe(self, run_id: int) -> AsyncIterator[dict[str, Any]]:
        """Tail then follow the run's stream until `end`."""
        key = STREAM_KEY.format(run_id=run_id)
        pipe = self.redis.pipeline(transaction=True)  # the tail and the events as of one moment
        pipe.xrevrange(key, count=self.recent)
        pipe.lrange(EVENTS_KEY.format(run_id=run_id), 0, -1)
        tail, events = await pipe.execute()
        last = "0-0"
        backlog = []
        for entry_id, data in reversed(tail):
            last = entry_id.decode() if isinstance(entry_id, bytes) else entry_id
            backlog.append(json.loads(data[b"d"]))
        start = max((i for i, m in enumerate(backlog) if m.get("type") == "start"), default=0)
        in_tail = {data[b"d"] for _id, data in tail}
        for raw in events:  # the run's older events first (since its start: the list is reset there)
            if raw not in in_tail:
                yield json.loads(raw)
        for msg in backlog[start:]:
            yield msg
        if backlog and backlog[-1].get("type") == "end":
            return
        if not backlog:
            last = "$"
        while True:
            resp = await self.redis.xread({key: last}, block=1000, count=500)
            for _stream, entries in resp or []:
                for entry_id, data in entries:
                    last = entry_id.decode() if isinstance(entry_id, bytes) else entry_id
                    msg = json.loads(data[b"d"])
                    yield msg
                    if msg.get("type") == "end":
                        return
            if not resp:
                yield {"type": "keepalive"}

    async def close(self) -> None:
        """Close the connection pool."""
        await self.redis.aclose()


_hub: LiveSource | None = None


def get_hub() -> LiveSource:
    """The process's live source, chosen from the settings."""
    global _hub
    if _hub is None:
        s = get_settings()
        _hub = RedisHub(s.REDIS_URL, s.LIVE_RECENT_FRAMES) if s.REDIS_URL else MemoryHub(s.LIVE_RECENT_FRAMES)
    return _hub


def reset_hub() -> None:
    """Forget the hub (tests, settings changes)."""
    global _hub
    _hub = None
