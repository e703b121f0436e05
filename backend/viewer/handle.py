"""How an API process reaches the 3D viewer: the viser server in this process, or (API worker processes of
`uavsim serve --api-workers N`) the one the supervisor runs on the loopback port, its views kept in Redis."""

from dataclasses import dataclass, field

from backend.core.config import get_settings
from backend.viewer.selection import ViewAccess, ViewStore
from backend.viewer.service import ViewerService, get_viewer


@dataclass
class RemoteViewer(ViewAccess):
    """The supervisor's viewer seen from a worker process: same `port`, `open_view`, `view` and `set_cursor` as a
    local one."""

    port: int
    redis_url: str
    views: ViewStore = field(init=False)

    def __post_init__(self) -> None:
        self.views = ViewStore(self.redis_url)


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
