"""The user guide's screenshots (docs/user-guide.md): every page at 1440×900, a few at a 390×844 phone.

Not collected by `make e2e` (its name is no test_*.py); `make docs-screenshots` runs it and writes docs/img/
(or `UAVSIM_GUIDE_SHOTS=<dir>`). Each page is captured once its data has arrived; pages with the map or a live
stream are captured as the viewport (a full-page capture of them waits on the map's canvas past 30 s), the
others whole. The PNGs are reduced to 256 colours to keep the repository small.
"""

import os
import time
from pathlib import Path
from typing import Any

import httpx
import pytest
from PIL import Image
from test_ui import api_token, fly_campaign, sign_in

pytestmark = [pytest.mark.e2e, pytest.mark.timeout(900)]

ROOT = Path(__file__).resolve().parents[2]
OUT = Path(os.environ.get("UAVSIM_GUIDE_SHOTS", ROOT / "docs" / "img"))
DESKTOP = {"width": 1440, "height": 900}
PHONE = {"width": 390, "height": 844}
SHOT_TIMEOUT_MS = 120_000  # the machine may be busy: the capture waits for fonts and a frame of every canvas


def _save(page: Any, name: str, *, full_page: bool = True, element: Any = None) -> Path:
    OUT.mkdir(parents=True, exist_ok=True)
    path = OUT / f"{name}.png"
    if element is not None:  # the viewport clipped to it: an element capture waits for the map to be "stable"
        box = element.bounding_box()
        page.screenshot(path=str(path), clip=box, timeout=SHOT_TIMEOUT_MS)
    else:
        page.screenshot(path=str(path), full_page=full_page, timeout=SHOT_TIMEOUT_MS)
    with Image.open(path) as im:
        small = im.convert("RGB").quantize(colors=256, method=Image.Quantize.MEDIANCUT)
    small.save(path, optimize=True)
    return path


def _page(browser: Any, viewport: dict[str, int]) -> tuple[Any, Any]:
    ctx = browser.new_context(viewport=viewport)
    return ctx, ctx.new_page()


def _ready(page: Any, server: str, route: str, heading: str | None = None) -> None:
    page.goto(f"{server}/#/{route}")
    (page.get_by_role("heading", name=heading, exact=True) if heading else page.get_by_role("heading")).first.wait_for(
        timeout=30_000
    )
    page.wait_for_load_state("networkidle")
    page.wait_for_timeout(400)  # charts lay out after their data arrives


def _wait_map(page: Any) -> None:
    page.wait_for_function(
        "() => Number(document.querySelector('[data-testid=track-map]')?.dataset.trackLayers) >= 3", timeout=30_000
    )
    page.wait_for_timeout(600)  # a render frame of the map's canvas


def test_user_guide_screenshots(server: str, browser: Any) -> None:
    auth = {"Authorization": f"Bearer {api_token(server)}"}
    spec = {
        "name": "guide: GPS and IMU faults in level flight",
        "mission": "short",
        "seed": 12,
        "phases": ["level"],
        "faults": [
            {"id": "gps.spoofing", "params": {"lat_offset_deg": 0.003, "lon_offset_deg": 0.002, "ramp_s": 5.0}},
            {"id": "imu.bias"},
        ],
        "execution": {"record_rate_hz": 25},
    }
    deadline = time.monotonic() + 60  # the local workers have registered (and declared their queue)
    while not any(w["alive"] for w in httpx.get(f"{server}/api/v1/workers", headers=auth).json()):
        assert time.monotonic() < deadline, "no worker registered"
        time.sleep(0.5)
    cid = fly_campaign(server, auth, spec)
    runs = httpx.get(f"{server}/api/v1/runs", params={"campaign_id": cid}, headers=auth).json()["items"]
    spoofed = next(r["id"] for r in runs if r["fault_id"] == "gps.spoofing")
    # a run flying in real time for the live page and the dashboard
    live_spec = {
        "name": "guide: live",
        "mission": "short",
        "seed": 13,
        "phases": ["level"],
        "faults": [{"id": "imu.bias"}],
    }
    live_spec["execution"] = {"record_rate_hz": 25, "pacing": "realtime"}
    r = httpx.post(f"{server}/api/v1/campaigns", json=live_spec, params={"start": "true"}, headers=auth)
    assert r.status_code == 201, r.text
    live_cid = r.json()["id"]

    ctx, page = _page(browser, DESKTOP)
    try:
        page.goto(f"{server}/")
        page.get_by_label("User name").wait_for()
        _save(page, "login")
        sign_in(page, server)

        deadline = time.monotonic() + 120
        flying: list[dict[str, Any]] = []
        while not flying:
            assert time.monotonic() < deadline, "no run of the live campaign started flying"
            flying = httpx.get(
                f"{server}/api/v1/runs", params={"campaign_id": live_cid, "status": "running"}, headers=auth
            ).json()["items"]
            time.sleep(0.5)
        _ready(page, server, "", "Dashboard")
        page.get_by_test_id("flying").wait_for(timeout=30_000)
        _save(page, "dashboard")

        page.goto(f"{server}/#/runs/{flying[0]['id']}/live")
        page.wait_for_function("document.querySelector('[data-testid=pfd]')?.dataset.t !== undefined", timeout=60_000)
        page.wait_for_timeout(3000)  # a few seconds of charts
        _save(page, "live-run", full_page=False)

        _ready(page, server, "campaigns/new", "New campaign")
        page.get_by_role("button", name="Reference campaign").click()
        page.get_by_test_id("server-check").filter(has_text="accepts").wait_for(timeout=15_000)
        _save(page, "builder", full_page=False)
        _ready(page, server, f"campaigns/{cid}")
        _save(page, "campaign-detail")
        _ready(page, server, f"campaigns/{cid}/report")
        page.get_by_test_id("matrix").wait_for()
        _save(page, "campaign-report")
        _ready(page, server, "runs")
        _save(page, "runs")

        _ready(page, server, f"runs/{spoofed}")
        page.locator("[data-testid=signals][data-loading=no]").wait_for(timeout=30_000)
        _wait_map(page)
        _save(page, "run-analysis", full_page=False)
        page.get_by_test_id("analysis-charts").scroll_into_view_if_needed()
        page.wait_for_timeout(300)
        _save(page, "run-signals", full_page=False)
        m = page.get_by_test_id("track-map")
        m.scroll_into_view_if_needed()
        _wait_map(page)
        _save(page, "run-map", element=m)

        replay = page.get_by_test_id("replay")
        replay.scroll_into_view_if_needed()
        page.get_by_test_id("replay-scrub").fill("40")
        page.get_by_test_id("replay-3d").click()
        frame = page.frame_locator("[data-testid=viewer-frame]")
        frame.get_by_text(f"run {spoofed} · T+40.0 s · replay").wait_for(timeout=30_000)
        page.wait_for_timeout(1500)  # the 3D canvas draws the pose
        _save(page, "replay", full_page=False)

        for route, heading, name in (
            ("flights", None, "flights"),
            ("workers", "Workers", "workers"),
            ("users", "Users", "users"),
            ("tokens", None, "tokens"),
            ("diagnosers", None, "diagnosers"),
        ):
            _ready(page, server, route, heading)
            _save(page, name)
    finally:
        ctx.close()

    ctx, phone = _page(browser, PHONE)
    try:
        sign_in(phone, server)
        _ready(phone, server, "", "Dashboard")
        _save(phone, "phone-dashboard", full_page=False)
        _ready(phone, server, f"runs/{spoofed}")
        phone.locator("[data-testid=signals][data-loading=no]").wait_for(timeout=30_000)
        _save(phone, "phone-run-analysis", full_page=False)
        _ready(phone, server, f"campaigns/{cid}/report")
        _save(phone, "phone-campaign-report", full_page=False)
        width = int(phone.evaluate("document.documentElement.scrollWidth"))
        assert width <= PHONE["width"] + 1, width
    finally:
        ctx.close()
    httpx.post(f"{server}/api/v1/campaigns/{live_cid}/cancel", headers=auth)
