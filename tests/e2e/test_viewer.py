"""The viser 3D viewer: pose maths, and a server that serves its client and follows given frames."""

import math
import time

import httpx
import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from support.net import free_port

from backend.viewer.service import ViewerService, pose_wxyz

pytestmark = pytest.mark.e2e


def _rot(q: np.ndarray, v: list[float]) -> np.ndarray:
    w, x, y, z = q
    return Rotation.from_quat([x, y, z, w]).apply(v)


def test_pose_maps_body_frd_into_enu() -> None:
    # level, heading north: body forward (x) points north (+y world), body down (z) points down (-z world)
    q = pose_wxyz(0.0, 0.0, 0.0)
    assert np.allclose(_rot(q, [1, 0, 0]), [0, 1, 0], atol=1e-9)
    assert np.allclose(_rot(q, [0, 0, 1]), [0, 0, -1], atol=1e-9)
    # heading east: forward points +x world
    assert np.allclose(_rot(pose_wxyz(0.0, 0.0, math.pi / 2), [1, 0, 0]), [1, 0, 0], atol=1e-9)
    # nose up 30 deg: forward has a positive up component
    assert _rot(pose_wxyz(0.0, math.radians(30), 0.0), [1, 0, 0])[2] == pytest.approx(0.5)
    # right wing down with positive roll
    assert _rot(pose_wxyz(math.radians(30), 0.0, 0.0), [0, 1, 0])[2] == pytest.approx(-0.5)


def test_viewer_serves_its_client_and_follows_frames() -> None:
    port = free_port()
    v = ViewerService(port=port, host="127.0.0.1")
    try:
        deadline = time.monotonic() + 20
        while True:
            try:
                r = httpx.get(f"http://127.0.0.1:{port}/", timeout=2)
                break
            except httpx.HTTPError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.2)
        assert r.status_code == 200 and "<html" in r.text.lower()
        frames = [
            {
                "t_s": i * 0.1,
                "north_m": i * 4.0,
                "east_m": 0.0,
                "alt_agl_m": 10.0 + i,
                "roll_rad": 0.1,
                "pitch_rad": 0.05,
                "yaw_rad": 0.0,
            }
            for i in range(20)
        ]
        v.show_frames(7, frames)
        assert v.status() == {"running": True, "port": port, "run_id": 7}
        assert np.allclose(v.aircraft.position, [0.0, 76.0, 29.0])
        assert v.path_handle is not None
    finally:
        v.stop()
