"""The run the 3D viewer shows, kept in Redis when the viewer lives in another process than the API worker
that selects it (`uavsim serve --api-workers N`: the viewer runs in the supervisor, docs/deploy.md)."""

import redis

SELECTED_KEY = "uavsim:viewer:run"


def read_selected(client: redis.Redis) -> int | None:
    """The selected run id, or None."""
    raw = client.get(SELECTED_KEY)
    return int(raw) if raw else None


def write_selected(client: redis.Redis, run_id: int) -> None:
    """Select the run every API process and the viewer then agree on."""
    client.set(SELECTED_KEY, str(run_id))
