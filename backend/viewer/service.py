"""A viser server with one scene per viewer: each embedded 3D page shows its own run, replayed at its own cursor.

Start it from the process that serves the API (so it can read the in-process live hub):

    from backend.viewer.service import start_viewer
    start_viewer(port=8081)          # idempotent; the port defaults to UAVSIM_VISER_PORT or 8081

It listens on 127.0.0.1 only: the UI opens a view of a run (`POST /api/v1/viewer/runs/{id}` returns a
`view_id`) and embeds `/api/v1/viewer/3d/`, whose viser client connects with `?view=<view_id>` through the
API's signed-in relay (`backend/viewer/proxy.py`). On connect, the client gets its own aircraft, path, target and
label (viser's per-client scene, `client.scene`); the shared scene holds only the ground grid and the launch
point. The view's run and replay cursor are kept in `backend/viewer/selection.py` (memory, or Redis when the
viewer runs in the `uavsim serve` supervisor, docs/architecture.md "3D view").

World frame: x east, y north, z up (metres from the launch point); the aircraft model is drawn in body FRD
axes and rotated by the NED attitude (yaw, pitch, roll), scaled up so it stays visible over kilometres; a
screen-space label and a screen-thick drop line mark it at any zoom.
"""

import contextlib
import json
import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any
from urllib.parse import parse_qs, urlsplit

import numpy as np
import redis
from scipy.spatial.transform import Rotation

from backend.core.config import get_settings
from backend.core.db import session_scope
from backend.live.hub import STREAM_KEY, MemoryHub, get_hub
from backend.runs.models import FINAL_RUN, Run
from backend.timeseries import service as ts
from backend.viewer.selection import ViewAccess, ViewStore, valid_view_id

log = logging.getLogger("uavsim.viewer")

DEFAULT_PORT = 8081
MODEL_SCALE = 25.0  # the 1 m aircraft drawn 25x so it can be seen from a kilometre away
MAX_PATH_POINTS = 3000
AIM_AGAIN_S = 1.5
POSE_CHANNELS = ("t_s", "north_m", "east_m", "alt_agl_m", "roll_rad", "pitch_rad", "yaw_rad")
# NED -> ENU (a proper rotation: swap north/east, flip down)
NED_TO_ENU = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])


def pose_wxyz(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Quaternion (w, x, y, z) of the body FRD frame in the ENU world from NED Euler angles (rad)."""
    r_ned_body = Rotation.from_euler("ZYX", [yaw, pitch, roll]).as_matrix()
    q = Rotation.from_matrix(NED_TO_ENU @ r_ned_body).as_quat()  # x, y, z, w
    return np.array([q[3], q[0], q[1], q[2]])


def enu(north: float, east: float, alt: float) -> np.ndarray:
    """World position (x east, y north, z up)."""
    return np.array([east, north, alt], dtype=np.float64)


@dataclass
class RunSeries:
    """What a view needs of a run: its pose channels (`POSE_CHANNELS`, seconds/metres/radians), its mission and
    whether it still flies (then the frames come from the live hub)."""

    run_id: int
    status: str
    cols: dict[str, np.ndarray] = field(default_factory=dict)
    mission: dict[str, Any] | None = None
    live: bool = False

    def __len__(self) -> int:
        return len(self.cols.get("t_s", ()))

    def sample(self, t_s: float | None) -> dict[str, float] | None:
        """The recorded sample at or before `t_s` (the first one before the start; the last one for None)."""
        n = len(self)
        if n == 0:
            return None
        i = n - 1 if t_s is None else int(np.searchsorted(self.cols["t_s"], t_s, side="right")) - 1
        i = min(max(i, 0), n - 1)
        return {k: float(self.cols[k][i]) for k in POSE_CHANNELS if k in self.cols}

    def append(self, frames: list[dict[str, Any]]) -> bool:
        """Append live frames newer than the last sample; True when any was new."""
        last = float(self.cols["t_s"][-1]) if len(self) else -np.inf
        new = [f for f in frames if float(f.get("t_s", 0.0)) > last and all(k in f for k in POSE_CHANNELS)]
        if not new:
            return False
        for k in POSE_CHANNELS:
            add = np.array([float(f[k]) for f in new])
            self.cols[k] = np.concatenate([self.cols[k], add]) if k in self.cols else add
        return True


def load_run_series(run_id: int) -> RunSeries:
    """A run's pose series from the database (empty and `live` while it has not finished)."""
    with session_scope() as s:
        run = s.get(Run, run_id)
        if run is None:
            return RunSeries(run_id=run_id, status="missing")
        status = str(run.status)
        mission = (run.spec or {}).get("mission") if isinstance(run.spec, dict) else None
        mission = mission if isinstance(mission, dict) else None
        if status not in FINAL_RUN:
            return RunSeries(run_id=run_id, status=status, mission=mission, live=True)
        try:
            cols = ts.load_columns(session=s, run_id=run_id, channels=list(POSE_CHANNELS))
        except Exception:  # no stored series (a run cancelled before flying)
            cols = {}
        ok = all(k in cols for k in POSE_CHANNELS)
        data = {k: np.asarray(cols[k], dtype=np.float64) for k in POSE_CHANNELS} if ok else {}
        return RunSeries(run_id=run_id, status=status, cols=data, mission=mission)


def live_frames(run_id: int) -> list[dict[str, Any]]:
    """The latest frames of a flying run from the live hub (in-process, or the Redis stream)."""
    hub = get_hub()
    if isinstance(hub, MemoryHub):
        ch = hub.channels.get(run_id)
        if ch is None:
            return []
        for _ in range(3):
            try:
                return [m for m in list(ch.recent) if m.get("type") == "frame"]
            except RuntimeError:  # mutated while copying
                continue
        return []
    settings = get_settings()
    if settings.REDIS_URL:
        r = redis.Redis.from_url(settings.REDIS_URL)
        try:
            entries = r.xrevrange(STREAM_KEY.format(run_id=run_id), count=50)
        finally:
            r.close()
        msgs = [json.loads(d[b"d"]) for _id, d in reversed(list(entries or []))]  # type: ignore[index]
        return [m for m in msgs if m.get("type") == "frame"]
    return []


@dataclass
class _ClientView:
    """One connected viser client: the view it asked for and its own scene nodes."""

    client: Any
    view_id: str | None
    run_id: int | None = None
    series: RunSeries | None = None
    t_shown: float | None = None
    n_drawn: int = 0
    last_path_draw: float = 0.0
    next_status_check: float = 0.0
    aim_at: float | None = None  # when to point the camera at the aircraft again (monotonic s)
    nodes: dict[str, Any] = field(default_factory=dict)


def _connection_query(server: Any, client_id: int) -> dict[str, list[str]]:
    """The query string the client's WebSocket was opened with (`?view=`, set by the API's relay). viser keeps
    the connection per client id; its request is there before the connect callbacks run."""
    try:
        conn = server._websock_server._live_connections[client_id]
        return parse_qs(urlsplit(conn.request.path).query)
    except (AttributeError, KeyError):
        return {}


class ViewerService(ViewAccess):
    """The viser server, one scene per connected client, and the thread that keeps each on its view."""

    def __init__(
        self,
        *,
        port: int,
        host: str = "127.0.0.1",
        poll_s: float = 0.1,
        selection_url: str = "",
        load: Callable[[int], RunSeries] = load_run_series,
        frames: Callable[[int], list[dict[str, Any]]] = live_frames,
    ) -> None:
        import viser  # a second of start-up and a web server: only when the 3D view is on

        self.port = port
        self.host = host
        self.poll_s = poll_s
        self.views = ViewStore(selection_url)
        self._load = load
        self._frames = frames
        self.server = viser.ViserServer(host=host, port=port, label="uavsim 3D view", verbose=False)
        # no developer panel: no logo, no share button; the panel shows the view's readout (run, time, mode)
        # instead of viser's server controls, which it shows only while it has no element of its own
        self.server.gui.configure_theme(show_logo=False, show_share_button=False, dark_mode=True)
        self.server.scene.set_up_direction("+z")
        cam = self.server.initial_camera
        cam.position = (-900.0, -1400.0, 800.0)
        cam.look_at = (0.0, 600.0, 150.0)
        cam.far = 60000.0
        self._lock = threading.Lock()
        self._clients: dict[int, _ClientView] = {}
        self._stop = threading.Event()
        self._build_static()
        self.server.on_client_connect(self._on_connect)
        self.server.on_client_disconnect(self._on_disconnect)
        self._thread = threading.Thread(target=self._loop, name="viser-viewer", daemon=True)
        self._thread.start()

    # -- public -----------------------------------------------------------------------------------------

    def shown(self) -> dict[int, tuple[int | None, float | None]]:
        """What each connected client shows: client id -> (run id, cursor time shown)."""
        with self._lock:
            return {cid: (c.run_id, c.t_shown) for cid, c in self._clients.items()}

    def client_nodes(self, client_id: int) -> dict[str, Any]:
        """A connected client's own scene nodes (aircraft, label, path, ...), for tests."""
        with self._lock:
            c = self._clients.get(client_id)
            return dict(c.nodes) if c else {}

    def status(self) -> dict[str, Any]:
        """Whether it runs, its (loopback) port, how many clients are connected."""
        with self._lock:
            n = len(self._clients)
        return {"running": not self._stop.is_set(), "port": self.port, "clients": n}

    def stop(self) -> None:
        """Stop the thread and the server."""
        self._stop.set()
        self._thread.join(timeout=5)
        with contextlib.suppress(Exception):
            self.server.stop()
        self.views.close()

    # -- clients ----------------------------------------------------------------------------------------
    async def _on_connect(self, client: Any) -> None:
        # async: runs in viser's event loop right after the connection is registered, so its request is there
        views = _connection_query(self.server, client.client_id).get("view") or [""]
        view = views[0]
        with self._lock:
            self._clients[client.client_id] = _ClientView(
                client=client, view_id=view if view and valid_view_id(view) else None
            )

    def _on_disconnect(self, client: Any) -> None:
        with self._lock:
            self._clients.pop(client.client_id, None)

    # -- scene ------------------------------------------------------------------------------------------
    def _build_static(self) -> None:
        sc = self.server.scene
        sc.add_grid(
            "/ground",
            width=20000.0,
            height=20000.0,
            plane="xy",
            cell_size=100.0,
            section_size=1000.0,
            fade_distance=30000.0,
        )
        sc.add_frame("/launch", axes_length=40.0, axes_radius=1.5)

    @staticmethod
    def _build_client(c: _ClientView, series: RunSeries) -> None:
        """The client's own aircraft, label, drop line, target and path (client-scoped nodes)."""
        sc = c.client.scene
        for node in c.nodes.values():
            with contextlib.suppress(Exception):
                node.remove()
        c.nodes = {}
        s = MODEL_SCALE
        c.nodes["aircraft"] = sc.add_frame("/aircraft", show_axes=False)
        # body FRD: x forward, y right, z down
        sc.add_box("/aircraft/fuselage", color=(230, 230, 235), dimensions=(1.0 * s, 0.12 * s, 0.12 * s))
        sc.add_box(
            "/aircraft/front_wing",
            color=(79, 195, 247),
            dimensions=(0.21 * s, 1.67 * s, 0.02 * s),
            position=(0.25 * s, 0.0, 0.0),
        )
        sc.add_box(
            "/aircraft/rear_wing",
            color=(79, 195, 247),
            dimensions=(0.18 * s, 1.335 * s, 0.02 * s),
            position=(-0.3 * s, 0.0, -0.04 * s),
        )
        for side, sign in (("l", -1.0), ("r", 1.0)):
            sc.add_box(
                f"/aircraft/vtail_{side}",
                color=(255, 183, 77),
                dimensions=(0.12 * s, 0.02 * s, 0.3 * s),
                position=(-0.45 * s, sign * 0.1 * s, -0.12 * s),
                wxyz=Rotation.from_euler("x", -sign * 40, degrees=True).as_quat()[[3, 0, 1, 2]],
            )
        # at any zoom: a label in screen pixels and a drop line to the ground in screen pixels
        c.nodes["marker"] = sc.add_frame("/marker", show_axes=False)
        c.nodes["label"] = sc.add_label("/marker/label", text=f"run {series.run_id}", font_screen_scale=1.2)
        c.nodes["drop"] = sc.add_line_segments(
            "/marker/drop",
            points=np.zeros((1, 2, 3), dtype=np.float32),
            colors=(255, 183, 77),
            thickness=2.0,
            thickness_units="screen",
        )
        if series.mission:
            m = series.mission
            pos = enu(float(m.get("target_north_m", 0.0)), float(m.get("target_east_m", 0.0)), 0.0)
            c.nodes["target"] = sc.add_icosphere(
                "/target",
                radius=max(float(m.get("strike_radius_m", 30.0)), 20.0),
                color=(255, 82, 82),
                position=pos,
                opacity=0.6,
            )
        c.nodes["readout"] = c.client.gui.add_markdown(f"run {series.run_id} · {series.status}")
        c.n_drawn = 0
        c.t_shown = None

    @staticmethod
    def _draw_path(c: _ClientView, series: RunSeries) -> None:
        n = len(series)
        if n < 2 or n == c.n_drawn:
            return
        c.n_drawn = n
        step = max(1, n // MAX_PATH_POINTS)
        cols = series.cols
        pts = np.stack([cols["east_m"][::step], cols["north_m"][::step], cols["alt_agl_m"][::step]], axis=1)
        pts = pts.astype(np.float32)
        segs = np.stack([pts[:-1], pts[1:]], axis=1)
        c.nodes["path"] = c.client.scene.add_line_segments(
            "/path", points=segs, colors=(79, 195, 247), thickness=3.0, thickness_units="screen"
        )

    @staticmethod
    def _draw_pose(c: _ClientView, series: RunSeries, t_s: float | None, *, first: bool) -> None:
        p = series.sample(t_s)
        if p is None:
            c.nodes["label"].text = c.nodes["readout"].content = f"run {series.run_id} · {series.status}, no data yet"
            return
        pos = enu(p["north_m"], p["east_m"], p["alt_agl_m"])
        with c.client.atomic():
            c.nodes["aircraft"].position = pos
            c.nodes["aircraft"].wxyz = pose_wxyz(p["roll_rad"], p["pitch_rad"], p["yaw_rad"])
            c.nodes["marker"].position = pos
            c.nodes["drop"].points = np.array([[[0.0, 0.0, 0.0], [0.0, 0.0, -max(pos[2], 0.0)]]], dtype=np.float32)
            where = "live" if series.live else ("replay" if t_s is not None else series.status)
            c.nodes["label"].text = c.nodes["readout"].content = f"run {series.run_id} · T+{p['t_s']:.1f} s · {where}"
        c.t_shown = p["t_s"]
        if first:  # a newly shown run: point this client's camera at the aircraft, now and once it has settled
            ViewerService._aim(c, pos)
            c.aim_at = time.monotonic() + AIM_AGAIN_S

    @staticmethod
    def _aim(c: _ClientView, pos: np.ndarray) -> None:
        with contextlib.suppress(Exception):
            # position first: viser moves look_at with it (keeping the orientation), then aim at the aircraft
            c.client.camera.position = (pos[0] - 300.0, pos[1] - 450.0, pos[2] + 250.0)
            c.client.camera.look_at = tuple(pos)

    # -- loop -------------------------------------------------------------------------------------------
    def _tick(self) -> None:
        with self._lock:
            clients = list(self._clients.values())
        ids = sorted({c.view_id for c in clients if c.view_id})
        states = self.views.get_many(ids)
        cache: dict[int, RunSeries] = {c.run_id: c.series for c in clients if c.run_id is not None and c.series}
        live: dict[int, list[dict[str, Any]]] = {}
        now = time.monotonic()
        for c in clients:
            if c.aim_at is not None and now >= c.aim_at and "aircraft" in c.nodes:
                # a browser that has just connected may apply the server's initial camera after our first aim
                c.aim_at = None
                self._aim(c, np.asarray(c.nodes["aircraft"].position))
            st = states.get(c.view_id) if c.view_id else None
            if st is None:
                if c.run_id is None and "label" not in c.nodes:
                    c.nodes["label"] = c.client.scene.add_label("/marker/label", text="no run selected")
                continue
            series = c.series
            first = False
            if st.run_id != c.run_id or series is None:
                series = cache.get(st.run_id) or self._load(st.run_id)
                cache[st.run_id] = series
                c.run_id, c.series = st.run_id, series
                c.next_status_check = now + 2.0
                self._build_client(c, series)
                first = True
            if series.live:
                if series.run_id not in live:
                    live[series.run_id] = self._frames(series.run_id)
                    series.append(live[series.run_id])
                last = series.sample(None)
                if last is not None and (first or last["t_s"] != c.t_shown):
                    self._draw_pose(c, series, None, first=first or c.t_shown is None)
                    if first or now - c.last_path_draw > 0.5:
                        c.last_path_draw = now
                        self._draw_path(c, series)
                elif now > c.next_status_check:  # no new frame: finished meanwhile? switch to the stored series
                    c.next_status_check = now + 2.0
                    done = self._load(series.run_id)
                    if not done.live:
                        cache[series.run_id] = done
                        c.series = done
                        self._build_client(c, done)
                        self._draw_path(c, done)
                        self._draw_pose(c, done, st.t_s, first=False)
                continue
            if first:
                self._draw_path(c, series)
            p = series.sample(st.t_s)
            if first or (p is not None and p["t_s"] != c.t_shown):
                self._draw_pose(c, series, st.t_s, first=first)

    def _loop(self) -> None:
        while not self._stop.wait(self.poll_s):
            try:
                self._tick()
            except Exception:
                log.exception("viewer update failed")
                time.sleep(1.0)


_viewer: ViewerService | None = None
_viewer_lock = threading.Lock()


def viewer_port() -> int:
    """The viewer's port: the VISER_PORT setting (UAVSIM_VISER_PORT), default 8081."""
    return get_settings().VISER_PORT or DEFAULT_PORT


def start_viewer(*, port: int | None = None, host: str = "127.0.0.1", selection_url: str = "") -> ViewerService:
    """Start the viewer once per process (later calls return the running one); loopback only by default:
    browsers reach it through the API's signed-in relay."""
    global _viewer
    with _viewer_lock:
        if _viewer is None:
            _viewer = ViewerService(
                port=port if port is not None else viewer_port(), host=host, selection_url=selection_url
            )
            log.info("3D viewer on port %s", _viewer.port)
        return _viewer


def get_viewer() -> ViewerService | None:
    """The running viewer, if any."""
    return _viewer


def stop_viewer() -> None:
    """Stop the viewer (tests, shutdown)."""
    global _viewer
    with _viewer_lock:
        if _viewer is not None:
            _viewer.stop()
            _viewer = None
