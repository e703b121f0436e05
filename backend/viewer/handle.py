"""How an API process reaches the 3D viewer: the viser server in this process, or (API worker processes of
`uavsim serve --api-workers N`) the one the supervisor runs on the loopback port, selected through Redis."""

from dataclasses import dataclass

import redis

from backend.core.config import get_settings
from backend.viewer.selection import read_selected, write_selected
from backend.viewer.service import ViewerService, get_viewer


@dataclass
class RemoteViewer:
    """The supervisor's viewer seen from a worker process: same `port`, `run_id` and `show_run` as a local one."""

    port: int
    redis_url: str

    @property
    def run_id(self) -> int | None:
        """The run on display."""
        with redis.Redis.from_url(self.redis_url) as r:
            return read_selected(r)

    def show_run(self, run_id: int) -> None:
        """Show this run."""
        with redis.Redis.from_url(self.redis_url) as r:
            write_selected(r, run_id)


def viewer_handle() -> ViewerService | RemoteViewer | None:
    """The viewer this process can show runs on and relay to, if any."""
    local = get_viewer()
    if local is not None:
        return local
    s = get_settings()
    if not s.API_PRIMARY and s.VISER_PORT > 0 and s.REDIS_URL:
        return RemoteViewer(port=s.VISER_PORT, redis_url=s.REDIS_URL)
    return None
