"""Worker side of the live stream: frames and the run's events, sent from a background thread.

Embedded mode: batched HTTP POSTs to the backend's ingest endpoint with the worker token. Production:
XADD to the run's capped Redis stream. The simulation never waits on the network: a full buffer drops frames.
"""

import contextlib
import functools
import json
import logging
import queue
import ssl
import threading
import time
from typing import Any

import httpx
import redis

from backend.core.config import Settings
from backend.live.hub import queue_redis_writes
from backend.live.schemas import LiveEnd, LiveEvent, LiveFrame, LiveStart
from sim_worker.specs.common import Outcome
from sim_worker.specs.results import Event
from sim_worker.specs.telemetry import TelemetryFrame

log = logging.getLogger("uavsim.live")


class LivePublisher:
    """Publishes one run's live messages; call `frame()` from `on_frame`, `close()` at the end."""

    def __init__(self, *, settings: Settings, run_id: int, task_id: str = "", max_rate_hz: float | None = None) -> None:
        self.settings = settings
        self.run_id = run_id
        self.task_id = task_id  # proves the claim to the ingest endpoint (embedded mode)
        # frames per wall-clock second, by default the simulated frame rate: a paced run loses none, an unpaced one
        # (hundreds of times real time) sends what a live view can draw, not what it flies
        self.max_rate_hz = settings.LIVE_FRAME_RATE_HZ if max_rate_hz is None else max_rate_hz
        self.min_interval = 1.0 / self.max_rate_hz if self.max_rate_hz > 0 else 0.0
        self._last_sent = 0.0
        self._q: queue.Queue[dict[str, Any] | None] = queue.Queue(maxsize=2000)
        self._thread = threading.Thread(target=self._loop, name=f"live-{run_id}", daemon=True)
        self._thread.start()
        self.put(LiveStart(type="start", run_id=run_id, sent_at=time.time()))

    def put(self, msg: LiveStart | LiveFrame | LiveEvent | LiveEnd) -> None:
        """Queue a message (dropped if the sender is far behind)."""
        with contextlib.suppress(queue.Full):
            self._q.put_nowait(msg.model_dump(mode="json"))

    def frame(self, frame: TelemetryFrame) -> None:
        """A frame from the run engine, at most at max rate (phase and mode changes come as the engine's events)."""
        now = time.monotonic()
        if now - self._last_sent < self.min_interval:
            return
        self._last_sent = now
        self.send_frame(frame)

    def send_frame(self, frame: TelemetryFrame) -> None:
        """A frame whatever the rate: for an engine that limits it itself (`run_flight(frame_max_wall_hz=...)`)."""
        fields = frame.model_dump()
        fields["run_id"] = self.run_id
        self.put(LiveFrame(type="frame", **fields, sent_at=time.time()))

    def event(self, ev: Event) -> None:
        """A run event, as the engine makes it (`run_flight(on_event=...)`)."""
        self.put(LiveEvent(type="event", run_id=self.run_id, **ev.model_dump(mode="json"), sent_at=time.time()))

    def close(self, status: str, *, outcome: Outcome | None = None) -> None:
        """Send `end` and flush."""
        end = {"type": "end", "run_id": self.run_id, "status": status, "outcome": outcome, "sent_at": time.time()}
        self.put(LiveEnd.model_validate(end))
        self._q.put(None)
        self._thread.join(timeout=5.0)

    def _loop(self) -> None:
        sender = (
            _RedisSender(self.settings, self.run_id)
            if self.settings.REDIS_URL
            else _HttpSender(self.settings, self.run_id, self.task_id)
        )
        try:
            done = False
            while not done:
                batch: list[dict[str, Any]] = []
                item = self._q.get()
                if item is None:
                    done = True
                else:
                    batch.append(item)
                while not done and len(batch) < 200:
                    try:
                        item = self._q.get_nowait()
                    except queue.Empty:
                        break
                    if item is None:
                        done = True
                    else:
                        batch.append(item)
                if batch:
                    try:
                        sender.send(batch)
                    except Exception as exc:  # the live view is best effort; the run goes on
                        log.debug("live publish failed: %s", exc)
        finally:
            sender.close()


@functools.cache
def _tls_context() -> ssl.SSLContext:
    """One TLS context per process: httpx builds a new one per client otherwise, a few ms of every run."""
    return ssl.create_default_context()


class _HttpSender:
    def __init__(self, settings: Settings, run_id: int, task_id: str) -> None:
        self.url = f"{settings.API_URL.rstrip('/')}/api/v1/ingest/runs/{run_id}/live"
        headers = {"Authorization": f"Bearer {settings.WORKER_TOKEN}", "X-Uavsim-Task": task_id}
        self.client = httpx.Client(timeout=2.0, headers=headers, verify=_tls_context())

    def send(self, batch: list[dict[str, Any]]) -> None:
        self.client.post(self.url, content=json.dumps(batch), headers={"Content-Type": "application/json"})

    def close(self) -> None:
        self.client.close()


class _RedisSender:
    def __init__(self, settings: Settings, run_id: int) -> None:
        self.run_id = run_id
        self.recent = settings.LIVE_RECENT_FRAMES
        self.redis = redis.Redis.from_url(settings.REDIS_URL)

    def send(self, batch: list[dict[str, Any]]) -> None:
        pipe = self.redis.pipeline(transaction=False)
        queue_redis_writes(pipe, run_id=self.run_id, messages=batch, recent=self.recent)
        pipe.execute()

    def close(self) -> None:
        self.redis.close()
