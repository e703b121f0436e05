"""The UI's handle on the 3D viewer: is it running, on which port; select the run it shows.

Include with `api_router.include_router(backend.viewer.views.router)`; start the server with
`backend.viewer.service.start_viewer(port=...)` in the API process.
"""

from fastapi import APIRouter
from pydantic import BaseModel

from backend.api.deps import CurrentUser, IdPath
from backend.viewer.service import get_viewer

router = APIRouter(prefix="/viewer", tags=["viewer"])


class ViewerStatus(BaseModel):
    """Where the 3D viewer is and what it shows."""

    running: bool
    port: int | None = None
    url: str | None = None
    run_id: int | None = None


def _status() -> ViewerStatus:
    v = get_viewer()
    if v is None:
        return ViewerStatus(running=False)
    return ViewerStatus(**v.status())


@router.get("", response_model=ViewerStatus)
def viewer_status(_: CurrentUser) -> ViewerStatus:
    """Whether the viser 3D viewer runs, and its port (the UI embeds http://<host>:<port>/)."""
    return _status()


@router.post("/runs/{run_id}", response_model=ViewerStatus)
def viewer_show_run(_: CurrentUser, run_id: IdPath) -> ViewerStatus:
    """Show this run in the 3D viewer (live while it flies, else its stored path)."""
    v = get_viewer()
    if v is not None:
        v.show_run(run_id)
    return _status()
