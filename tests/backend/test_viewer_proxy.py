"""The viser 3D view listens on the loopback interface only and is reached through the API, signed in."""

import socket
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from starlette.websockets import WebSocketDisconnect
from support.net import free_port
from support.services import SMALL_SPEC, configure, login

VISER_PROTOCOL_PREFIX = "viser-v"


def _listening_addresses(port: int) -> set[str]:
    """Local addresses listening on `port` (from /proc/net/tcp{,6})."""
    out: set[str] = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            lines = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            local, state = line.split()[1], line.split()[3]
            addr, p = local.split(":")
            if state == "0A" and int(p, 16) == port:  # LISTEN
                if len(addr) == 8:
                    out.add(socket.inet_ntoa(bytes.fromhex(addr)[::-1]))
                else:
                    out.add(addr)
    return out


@pytest.fixture
def viewer_client(db_url: str, monkeypatch: pytest.MonkeyPatch, dispatched: Any) -> Iterator[tuple[Any, int]]:
    from fastapi.testclient import TestClient

    port = free_port()
    configure(monkeypatch, db_url, VISER_PORT=str(port))
    from backend.main import create_app
    from backend.viewer import proxy

    monkeypatch.setattr(proxy, "RECHECK_S", 0.2)
    with TestClient(create_app()) as c:
        yield c, port
    from backend.core.db import reset_caches

    reset_caches()


def test_viser_listens_on_loopback_only_and_the_api_relays_it_signed_in(viewer_client: tuple[Any, int]) -> None:
    c, port = viewer_client
    deadline = time.monotonic() + 20
    while not _listening_addresses(port) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert _listening_addresses(port) == {"127.0.0.1"}
    admin = login(c, "admin", "admin-pass-123")
    st = c.get("/api/v1/viewer", headers=admin).json()
    assert st["running"] is True and st["url"] == "/api/v1/viewer/3d/"
    # no credentials, or a forged cookie: refused
    assert c.get("/api/v1/viewer/3d/").status_code == 401
    c.cookies.set("uavsim_viewer", "forged", path="/api/v1/viewer/3d")
    assert c.get("/api/v1/viewer/3d/").status_code == 401
    c.cookies.clear()
    # a bearer token works; opening a view of a run sets the short-lived HttpOnly cookie the embedded page uses
    assert c.get("/api/v1/viewer/3d/", headers=admin).status_code == 200
    rid = _a_run(c, admin)
    r = c.post(f"/api/v1/viewer/runs/{rid}", headers=admin)
    view = r.json()
    assert r.status_code == 200 and view["run_id"] == rid and view["t_s"] is None
    assert view["socket_path"] == f"/api/v1/viewer/3d?view={view['view_id']}"
    assert c.post("/api/v1/viewer/runs/999999", headers=admin).status_code == 404  # no such run
    cookie = r.headers["set-cookie"].lower()
    assert "uavsim_viewer=" in cookie and "httponly" in cookie and "samesite=strict" in cookie
    assert "path=/api/v1/viewer/3d" in cookie
    page = c.get("/api/v1/viewer/3d/")  # the cookie alone
    assert page.status_code == 200 and "<html" in page.text.lower() and "viser" in page.text.lower()
    assert "frame-ancestors 'self'" in page.headers["content-security-policy"]


def _a_run(c: Any, headers: dict[str, str]) -> int:
    """A (queued) run to open views of."""
    r = c.post("/api/v1/campaigns", json=SMALL_SPEC, headers=headers)
    assert r.status_code == 201, r.text
    return int(c.get("/api/v1/runs", params={"campaign_id": r.json()["id"]}, headers=headers).json()["items"][0]["id"])


def test_a_view_is_its_owners_and_its_cursor_is_bounded(viewer_client: tuple[Any, int]) -> None:
    c, _port = viewer_client
    admin = login(c, "admin", "admin-pass-123")
    rid = _a_run(c, admin)
    view = c.post(f"/api/v1/viewer/runs/{rid}", headers=admin).json()["view_id"]
    r = c.put(f"/api/v1/viewer/views/{view}/cursor", json={"t_s": 12.5}, headers=admin)
    assert r.status_code == 200 and r.json()["t_s"] == 12.5
    assert c.get(f"/api/v1/viewer/views/{view}", headers=admin).json()["t_s"] == 12.5
    for bad in ({"t_s": -1}, {"t_s": 1e9}, {"t_s": "x"}, {}):
        r = c.put(f"/api/v1/viewer/views/{view}/cursor", json=bad, headers=admin)
        assert r.status_code == 422 and "t_s" in r.text, bad
    r = c.get("/api/v1/viewer/views/bad!", headers=admin)
    assert r.status_code == 422 and "view_id" in r.text
    assert c.get("/api/v1/viewer/views/" + "x" * 24, headers=admin).status_code == 404  # unknown
    c.post("/api/v1/users", json={"username": "other3d", "password": "password-123", "role": "viewer"}, headers=admin)
    other = login(c, "other3d", "password-123")
    assert c.get(f"/api/v1/viewer/views/{view}", headers=other).status_code == 404  # someone else's view
    assert c.put(f"/api/v1/viewer/views/{view}/cursor", json={"t_s": 1}, headers=other).status_code == 404


def test_viewer_socket_relays_viser_and_closes_when_the_user_is_deactivated(viewer_client: tuple[Any, int]) -> None:
    c, _port = viewer_client
    admin = login(c, "admin", "admin-pass-123")
    rid = _a_run(c, admin)
    r = c.post("/api/v1/users", json={"username": "v3d", "password": "password-123", "role": "viewer"}, headers=admin)
    uid = r.json()["id"]
    import viser

    proto = f"{VISER_PROTOCOL_PREFIX}{viser.__version__}"
    with pytest.raises(WebSocketDisconnect) as ei, c.websocket_connect("/api/v1/viewer/3d", subprotocols=[proto]):
        pass
    assert ei.value.code == 1008  # anonymous
    viewer = login(c, "v3d", "password-123")
    mine = c.post(f"/api/v1/viewer/runs/{rid}", headers=viewer)  # sets the cookie
    assert mine.status_code == 200
    theirs = c.post(f"/api/v1/viewer/runs/{rid}", headers=admin).json()["socket_path"]
    c.cookies.clear()
    assert c.post(f"/api/v1/viewer/runs/{rid}", headers=viewer).status_code == 200  # the viewer's cookie again
    with pytest.raises(WebSocketDisconnect) as ei, c.websocket_connect(theirs, subprotocols=[proto]):
        pass
    assert ei.value.code == 1008  # another user's view
    with c.websocket_connect(mine.json()["socket_path"], subprotocols=[proto]) as ws:
        assert ws.accepted_subprotocol == proto
        first = ws.receive()
        assert first.get("bytes")  # viser's scene, relayed
        c.patch(f"/api/v1/users/{uid}", json={"is_active": False}, headers=admin)
        with pytest.raises(WebSocketDisconnect) as ei:
            for _ in range(10_000):  # drain the scene messages until the relay closes
                ws.receive_bytes()
        assert ei.value.code == 1008 and "deactivated" in ei.value.reason
