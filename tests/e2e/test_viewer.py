"""The viser 3D viewer: pose maths, and one scene per viewer (its own run, at its own replay cursor)."""

import asyncio
import contextlib
import math
import struct
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import httpx
import msgspec
import numpy as np
import pytest
import viser
import websockets
import zstandard
from scipy.spatial.transform import Rotation
from support.net import free_port
from viser._messages import ViewerCameraMessage
from websockets.typing import Subprotocol

from backend.viewer.service import RunSeries, ViewerService, pose_wxyz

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


def _series(run_id: int) -> RunSeries:
    """A finished run flying north at 10*run_id m/s for 10 s (recorded at 2 Hz)."""
    t = np.arange(0.0, 10.0, 0.5)
    zero = np.zeros_like(t)
    cols = {"t_s": t, "north_m": t * 10.0 * run_id, "east_m": zero, "alt_agl_m": 50.0 + t}
    return RunSeries(
        run_id=run_id, status="completed", cols={**cols, "roll_rad": zero, "pitch_rad": zero + 0.1, "yaw_rad": zero}
    )


def _decoded(frame: bytes) -> bytes:
    """The msgpack part of one viser message frame (8-byte sizes, then zstd; docs in viser's infra)."""
    size, csize = struct.unpack_from("<QQ", frame)
    return zstandard.ZstdDecompressor().decompress(frame[16 : 16 + csize], max_output_size=size)


async def _two_viewers(
    port: int, views: list[str], v: ViewerService
) -> tuple[list[bytes], dict[int, tuple[int | None, float | None]], dict[int, dict[str, Any]]]:
    """Connect one viser client per view; what each received, and what the server shows each (still connected)."""
    proto = Subprotocol(f"viser-v{viser.__version__}")
    deadline = time.monotonic() + 20
    while True:
        try:
            socks = [
                await websockets.connect(f"ws://127.0.0.1:{port}/?view={vid}", subprotocols=[proto]) for vid in views
            ]
            break
        except OSError:
            if time.monotonic() > deadline:
                raise
            await asyncio.sleep(0.2)
    # viser counts a client as connected from its first camera report, as the browser sends it
    cam = ViewerCameraMessage(
        wxyz=(1.0, 0.0, 0.0, 0.0),
        position=(0.0, 0.0, 100.0),
        fov=1.0,
        near=0.1,
        far=1e4,
        image_height=400,
        image_width=600,
        look_at=(0.0, 0.0, 0.0),
        up_direction=(0.0, 0.0, 1.0),
    )
    got = [b"" for _ in socks]

    async def drain(i: int, until: Callable[[], bool]) -> None:
        end = time.monotonic() + 10
        while time.monotonic() < end and not until():
            with contextlib.suppress(TimeoutError):
                got[i] += _decoded(await asyncio.wait_for(socks[i].recv(), 0.2))  # type: ignore[arg-type]

    for s in socks:
        await s.send(msgspec.msgpack.encode(cam.as_serializable_dict()))
    await asyncio.gather(
        *(drain(i, lambda: len(v.shown()) == 2 and all(t is not None for _, t in v.shown().values())) for i in range(2))
    )
    shown = v.shown()
    nodes = {cid: v.client_nodes(cid) for cid in shown}
    for s in socks:
        await s.close()
    return got, shown, nodes


def test_each_viewer_sees_its_own_run_and_replay_cursor() -> None:
    port = free_port()
    v = ViewerService(port=port, host="127.0.0.1", load=_series, frames=lambda _rid: [])
    try:
        r = httpx.get(f"http://127.0.0.1:{port}/", timeout=5)
        assert r.status_code == 200 and "<html" in r.text.lower()
        a, b = v.open_view(run_id=7, user_id=1), v.open_view(run_id=8, user_id=1)
        state = v.view(a)
        assert state is not None and state.run_id == 7
        v.set_cursor(a, state, 2.0)  # viewer A replays at T+2 s, viewer B follows the end of its run
        # in a thread of its own: Playwright's sync API leaves an event loop running in this one (the e2e session)
        with ThreadPoolExecutor(1) as pool:
            wire, shown, nodes = pool.submit(asyncio.run, _two_viewers(port, [a, b], v)).result()
        assert sorted(shown.values()) == [(7, 2.0), (8, 9.5)]
        by_run = {run: cid for cid, (run, _t) in shown.items()}
        # each client's own aircraft at its run's recorded pose at its cursor (ENU: y north, z up)
        assert np.allclose(nodes[by_run[7]]["aircraft"].position, [0.0, 2.0 * 70.0, 52.0])
        assert np.allclose(nodes[by_run[8]]["aircraft"].position, [0.0, 9.5 * 80.0, 59.5])
        assert np.allclose(nodes[by_run[7]]["aircraft"].wxyz, pose_wxyz(0.0, 0.1, 0.0))
        # and on the wire: each browser was told only about its own run
        first, second = wire
        assert b"run 7" in first and b"run 8" not in first
        assert b"run 8" in second and b"run 7" not in second
    finally:
        v.stop()
