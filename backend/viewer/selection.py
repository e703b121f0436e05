"""The 3D views: which run each embedded viewer shows and its replay cursor (docs/architecture.md "3D view").

A view is one embedded 3D page (one viser client): the UI opens it for a run (`POST /api/v1/viewer/runs/{id}`),
gets a random `view_id`, and the viser client connects with `?view=<view_id>`; the replay page then moves the
view's cursor (`PUT /api/v1/viewer/views/{view_id}/cursor`). The state lives in this process's memory, or in
Redis when the viewer runs in another process than the API worker that writes it (`uavsim serve
--api-workers N`: the viewer runs in the supervisor, docs/deploy.md).
"""

import json
import re
import secrets
import threading
import time
from dataclasses import asdict, dataclass

import redis

VIEW_KEY = "uavsim:viewer:view:{view_id}"
VIEW_TTL_S = 12 * 3600  # as long as the viewer cookie
VIEW_ID_RE = re.compile(r"^[A-Za-z0-9_-]{16,64}$")
MAX_MEMORY_VIEWS = 10_000


@dataclass
class ViewState:
    """One embedded 3D view: its run, its owner, and the replay cursor (None: follow the run's end/live)."""

    run_id: int
    user_id: int
    t_s: float | None = None


def new_view_id() -> str:
    """A fresh, unguessable view id."""
    return secrets.token_urlsafe(18)


def valid_view_id(view_id: str) -> bool:
    """True for a well-formed view id (what `new_view_id` makes)."""
    return bool(VIEW_ID_RE.match(view_id))


class ViewStore:
    """View states in memory (one process) or in Redis (shared by the API processes and the supervisor)."""

    def __init__(self, redis_url: str = "") -> None:
        self._redis = redis.Redis.from_url(redis_url) if redis_url else None
        self._mem: dict[str, tuple[float, ViewState]] = {}
        self._lock = threading.Lock()

    def put(self, view_id: str, state: ViewState) -> None:
        """Create or replace a view."""
        if self._redis is not None:
            self._redis.set(VIEW_KEY.format(view_id=view_id), json.dumps(asdict(state)), ex=VIEW_TTL_S)
            return
        with self._lock:
            if len(self._mem) >= MAX_MEMORY_VIEWS:  # bounded: drop the oldest
                for k in sorted(self._mem, key=lambda k: self._mem[k][0])[: MAX_MEMORY_VIEWS // 10]:
                    del self._mem[k]
            self._mem[view_id] = (time.monotonic(), state)

    def get(self, view_id: str) -> ViewState | None:
        """A view's state, or None when unknown or expired."""
        return self.get_many([view_id]).get(view_id)

    def get_many(self, view_ids: list[str]) -> dict[str, ViewState]:
        """The states of these views (the unknown ones left out); one round trip to Redis."""
        if not view_ids:
            return {}
        if self._redis is not None:
            raws = self._redis.mget([VIEW_KEY.format(view_id=v) for v in view_ids])
            return {v: ViewState(**json.loads(raw)) for v, raw in zip(view_ids, raws, strict=True) if raw}
        with self._lock:
            now = time.monotonic()
            return {v: self._mem[v][1] for v in view_ids if v in self._mem and now - self._mem[v][0] < VIEW_TTL_S}

    def close(self) -> None:
        """Close the Redis connection, if any."""
        if self._redis is not None:
            self._redis.close()


class ViewAccess:
    """Opening, reading and moving views through `self.views`: the same for the viewer in this process
    (`ViewerService`) and for one in the supervisor (`RemoteViewer`)."""

    views: ViewStore

    def open_view(self, *, run_id: int, user_id: int) -> str:
        """A new view of this run for this user; its id goes into the viser client's WebSocket URL."""
        view_id = new_view_id()
        self.views.put(view_id, ViewState(run_id=run_id, user_id=user_id))
        return view_id

    def view(self, view_id: str) -> ViewState | None:
        """A view's state (None when unknown or expired)."""
        return self.views.get(view_id) if valid_view_id(view_id) else None

    def set_cursor(self, view_id: str, state: ViewState, t_s: float | None) -> None:
        """Move a view's replay cursor (None: back to the run's end, or live)."""
        self.views.put(view_id, ViewState(run_id=state.run_id, user_id=state.user_id, t_s=t_s))
