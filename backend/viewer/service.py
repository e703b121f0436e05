"""A viser server showing the selected run's aircraft pose and path, on its own port.

Start it from the process that serves the API (so it can read the in-process live hub):

    from backend.viewer.service import start_viewer
    start_viewer(port=8081)          # idempotent; the port defaults to UAVSIM_VISER_PORT or 8081

It listens on 127.0.0.1 only: the UI selects the run (`POST /api/v1/viewer/runs/{id}`) and embeds
`/api/v1/viewer/3d/`, which the API relays to this server for signed-in users (`backend/viewer/proxy.py`).
One selected run per server: every viewer of the 3D page sees the last selected run. With several API worker
processes the viewer runs in the `uavsim serve` supervisor and reads the selection from Redis
(`backend/viewer/selection.py`).

World frame: x east, y north, z up (metres from the launch point); the aircraft model is drawn in body FRD
axes and rotated by the NED attitude (yaw, pitch, roll), scaled up so it stays visible over kilometres.
"""

import contextlib
import json
import logging
import threading
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import redis
from scipy.spatial.transform import Rotation

from backend.core.config import get_settings
from backend.core.db import session_scope
from backend.live.hub import STREAM_KEY, MemoryHub, get_hub
from backend.runs.models import FINAL_RUN, Run
from backend.timeseries import service as ts
from backend.viewer.selection import read_selected, write_selected

log = logging.getLogger("uavsim.viewer")

DEFAULT_PORT = 8081
MODEL_SCALE = 25.0  # the 1 m aircraft drawn 25x so it can be seen from a kilometre away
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
class _Track:
    run_id: int
    t: list[float] = field(default_factory=list)
    pts: list[np.ndarray] = field(default_factory=list)
    live: bool = False


class ViewerService:
    """The viser server and the thread that keeps its scene on the selected run."""

    def __init__(self, *, port: int, host: str = "127.0.0.1", poll_s: float = 0.1, selection_url: str = "") -> None:
        import viser  # a second of start-up and a web server: only when the 3D view is on

        self.port = port
        self.host = host
        self.poll_s = poll_s
        self.server = viser.ViserServer(host=host, port=port, label="uavsim 3D view", verbose=False)
        self.server.scene.set_up_direction("+z")
        cam = self.server.initial_camera
        cam.position = (-900.0, -1400.0, 800.0)
        cam.look_at = (0.0, 600.0, 150.0)
        cam.far = 60000.0
        self._lock = threading.Lock()
        self._wanted: int | None = None
        # API worker processes select the run through Redis when this viewer runs in the supervisor
        self._selection = redis.Redis.from_url(selection_url) if selection_url else None
        self._track: _Track | None = None
        self._stop = threading.Event()
        self._last_path_draw = 0.0
        self._build_static()
        self._thread = threading.Thread(target=self._loop, name="viser-viewer", daemon=True)
        self._thread.start()

    # -- public -----------------------------------------------------------------------------------------
    @property
    def run_id(self) -> int | None:
        """The run on display."""
        return self._wanted

    def show_run(self, run_id: int) -> None:
        """Show this run (live while it flies, else its stored time series)."""
        with self._lock:
            self._wanted = run_id
        if self._selection is not None:
            write_selected(self._selection, run_id)

    def show_frames(self, run_id: int, frames: list[dict[str, Any]]) -> None:
        """Show explicit frames (tests, replays): path and last pose."""
        track = _Track(run_id=run_id)
        for f in frames:
            self._append(track, f)
        with self._lock:
            self._wanted = run_id
            self._track = track
        self._draw(track, frames[-1] if frames else None, force=True)

    def status(self) -> dict[str, Any]:
        """Whether it runs, its (loopback) port, the run shown."""
        return {"running": not self._stop.is_set(), "port": self.port, "run_id": self._wanted}

    def stop(self) -> None:
        """Stop the thread and the server."""
        self._stop.set()
        self._thread.join(timeout=5)
        with contextlib.suppress(Exception):
            self.server.stop()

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
        self.aircraft = sc.add_frame("/aircraft", show_axes=False)
        s = MODEL_SCALE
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
        sc.add_box(
            "/aircraft/vtail_l",
            color=(255, 183, 77),
            dimensions=(0.12 * s, 0.02 * s, 0.3 * s),
            position=(-0.45 * s, -0.1 * s, -0.12 * s),
            wxyz=Rotation.from_euler("x", 40, degrees=True).as_quat()[[3, 0, 1, 2]],
        )
        sc.add_box(
            "/aircraft/vtail_r",
            color=(255, 183, 77),
            dimensions=(0.12 * s, 0.02 * s, 0.3 * s),
            position=(-0.45 * s, 0.1 * s, -0.12 * s),
            wxyz=Rotation.from_euler("x", -40, degrees=True).as_quat()[[3, 0, 1, 2]],
        )
        self.status_label = sc.add_label("/aircraft/label", text="no run selected", position=(0.0, 0.0, -1.2 * s))
        self.path_handle: Any = None
        self.target_handle: Any = None

    def _draw(self, track: _Track, last: dict[str, Any] | None, *, force: bool = False) -> None:
        sc = self.server.scene
        if last is not None:
            self.aircraft.position = enu(float(last["north_m"]), float(last["east_m"]), float(last["alt_agl_m"]))
            self.aircraft.wxyz = pose_wxyz(float(last["roll_rad"]), float(last["pitch_rad"]), float(last["yaw_rad"]))
            self.status_label.text = f"run {track.run_id}  T+{float(last.get('t_s', 0)):.1f} s  {last.get('mode', '')}"
            if force:  # a newly shown run: point every connected camera at the aircraft
                target = self.aircraft.position
                for client in self.server.get_clients().values():
                    with contextlib.suppress(Exception):
                        client.camera.look_at = tuple(target)
                        client.camera.position = (target[0] - 600.0, target[1] - 900.0, target[2] + 500.0)
        now = time.monotonic()
        if len(track.pts) >= 2 and (force or now - self._last_path_draw > 0.5):
            self._last_path_draw = now
            pts = np.asarray(track.pts[:: max(1, len(track.pts) // 3000)], dtype=np.float32)
            segs = np.stack([pts[:-1], pts[1:]], axis=1)
            self.path_handle = sc.add_line_segments(
                "/path", points=segs, colors=(79, 195, 247), thickness=3.0, thickness_units="screen"
            )

    def _set_target(self, mission: dict[str, Any] | None) -> None:
        if not mission:
            return
        pos = enu(float(mission.get("target_north_m", 0.0)), float(mission.get("target_east_m", 0.0)), 0.0)
        r = float(mission.get("strike_radius_m", 30.0))
        self.target_handle = self.server.scene.add_icosphere(
            "/target", radius=max(r, 20.0), color=(255, 82, 82), position=pos, opacity=0.6
        )

    @staticmethod
    def _append(track: _Track, f: dict[str, Any]) -> None:
        t = float(f.get("t_s", 0.0))
        if track.t and t <= track.t[-1]:
            return
        track.t.append(t)
        track.pts.append(enu(float(f["north_m"]), float(f["east_m"]), float(f["alt_agl_m"])))

    # -- data -------------------------------------------------------------------------------------------
    def _load_run(self, run_id: int) -> tuple[_Track, dict[str, Any] | None, str]:
        track = _Track(run_id=run_id)
        with session_scope() as s:
            run = s.get(Run, run_id)
            if run is None:
                return track, None, "missing"
            status = str(run.status)
            mission = (run.spec or {}).get("mission") if isinstance(run.spec, dict) else None
            self._set_target(mission)
            if status in FINAL_RUN:
                names = ["north_m", "east_m", "alt_agl_m", "roll_rad", "pitch_rad", "yaw_rad", "t_s"]
                try:
                    cols = ts.load_columns(session=s, run_id=run_id, channels=names)
                except Exception:
                    cols = {}
                if cols and "north_m" in cols and len(cols["north_m"]):
                    n = len(cols["north_m"])
                    for i in range(0, n, max(1, n // 4000)):
                        self._append(track, {k: float(cols[k][i]) for k in names if k in cols})
                    last: dict[str, Any] = {k: float(cols[k][-1]) for k in names if k in cols}
                    last["mode"] = status
                    return track, last, status
        track.live = True
        return track, None, status

    def _live_frames(self, run_id: int) -> list[dict[str, Any]]:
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

    def _loop(self) -> None:
        shown: int | None = None
        next_status_check = 0.0
        while not self._stop.wait(self.poll_s):
            try:
                if self._selection is not None:
                    selected = read_selected(self._selection)
                    with self._lock:
                        self._wanted = selected if selected is not None else self._wanted
                with self._lock:
                    wanted = self._wanted
                    track = self._track
                if wanted is None:
                    continue
                if wanted != shown or track is None or track.run_id != wanted:
                    track, last, status = self._load_run(wanted)
                    with self._lock:
                        self._track = track
                    shown = wanted
                    if not track.live:
                        self._draw(track, last, force=True)
                        if last is None:
                            self.status_label.text = f"run {wanted}: {status}, no data"
                    continue
                if track.live:
                    frames = self._live_frames(wanted)
                    for f in frames:
                        self._append(track, f)
                    if frames:
                        self._draw(track, frames[-1])
                    elif time.monotonic() > next_status_check:
                        # finished meanwhile: switch to the stored series
                        next_status_check = time.monotonic() + 2.0
                        t2, last, status = self._load_run(wanted)
                        if not t2.live:
                            with self._lock:
                                self._track = t2
                            self._draw(t2, last, force=True)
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
