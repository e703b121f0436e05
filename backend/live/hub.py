"""Live frames of running runs, fanned out to any number of viewers, with the recent past kept.

Two sources behind one interface:
- `MemoryHub` (embedded mode): workers POST frames to the backend's ingest endpoint, the backend keeps a
  capped deque per run and pushes to every subscribed WebSocket;
- `RedisHub` (production): workers XADD to a capped Redis stream per run (`MAXLEN ~ N`); each viewer reads
  the stream's tail (the recent past) then blocks on XREAD for new entries. Any backend replica can serve
  any viewer.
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
STREAM_TTL_S = 3600


class LiveSource(Protocol):
    """Where a WebSocket reads a run's live messages."""

    async def publish(self, run_id: int, messages: list[dict[str, Any]]) -> None:
        """Append messages of a run."""

    def subscribe(self, run_id: int) -> AsyncIterator[dict[str, Any]]:
        """The recent past, then live messages, until the run ends."""


@dataclass
class _Channel:
    recent: deque[dict[str, Any]]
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
                ch.ended = False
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
        backlog = list(ch.recent)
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
        key = STREAM_KEY.format(run_id=run_id)
        pipe = self.redis.pipeline(transaction=False)
        for msg in messages:
            pipe.xadd(key, {"d": json.dumps(msg)}, maxlen=self.recent, approximate=True)
        pipe.expire(key, STREAM_TTL_S)
        await pipe.execute()

    async def subscribe(self, run_id: int) -> AsyncIterator[dict[str, Any]]:
        """Tail then follow the run's stream until `end`."""
        key = STREAM_KEY.format(run_id=run_id)
        tail = await self.redis.xrevrange(key, count=self.recent)
        last = "0-0"
        backlog = []
        for entry_id, data in reversed(tail):
            last = entry_id.decode() if isinstance(entry_id, bytes) else entry_id
            backlog.append(json.loads(data[b"d"]))
        start = max((i for i, m in enumerate(backlog) if m.get("type") == "start"), default=0)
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
