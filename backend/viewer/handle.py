"""How an API process reaches the 3D viewer: the viser server in this process, or (API worker processes of
`uavsim serve --api-workers N`) the one the supervisor runs on the loopback port, its views kept in Redis."""

from dataclasses import dataclass, field

from backend.core.config import get_settings
from backend.viewer.selection import ViewState, ViewStore, new_view_id, valid_view_id
from backend.viewer.service import ViewerService, get_viewer


@dataclass
class RemoteViewer:
    """The supervisor's viewer seen from a worker process: same `port`, `open_view`, `view` and `set_cursor` as a
    local one."""

    port: int
    redis_url: str
    views: ViewStore = field(init=False)

    def __post_init__(self) -> None:
        self.views = ViewStore(self.redis_url)

    def open_view(self, *, run_id: int, user_id: int) -> str:
        """A new view of this run for this user."""
        view_id = new_view_id()
        self.views.put(view_id, ViewState(run_id=run_id, user_id=user_id))
        return view_id

    def view(self, view_id: str) -> ViewState | None:
        """A view's state (None when unknown or expired)."""
        return self.views.get(view_id) if valid_view_id(view_id) else None

    def set_cursor(self, view_id: str, state: ViewState, t_s: float | None) -> None:
        """Move a view's replay cursor."""
        self.views.put(view_id, ViewState(run_id=state.run_id, user_id=state.user_id, t_s=t_s))


_remote: RemoteViewer | None = None


def viewer_handle() -> ViewerService | RemoteViewer | None:
    """The viewer this process can open views on and relay to, if any."""
    global _remote
    local = get_viewer()
    if local is not None:
        return local
    s = get_settings()
    if not s.API_PRIMARY and s.VISER_PORT > 0 and s.REDIS_URL:
        if _remote is None or _remote.port != s.VISER_PORT or _remote.redis_url != s.REDIS_URL:
            _remote = RemoteViewer(port=s.VISER_PORT, redis_url=s.REDIS_URL)
        return _remote
    return None
