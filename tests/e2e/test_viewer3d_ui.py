"""The 3D view in a real browser: one scene per viewer (two pages, two runs, each sees its own), and the replay
cursor driving that page's 3D aircraft (docs/user-guide.md "3D view")."""

from typing import Any

import httpx
import pytest
from test_ui import api_token, fly_campaign, sign_in

pytestmark = [pytest.mark.e2e, pytest.mark.timeout(600)]


def _open_3d(page: Any, server: str, run_id: int) -> str:
    """Open the run's replay with its 3D view; the view id once viser shows the run's own readout (its panel;
    the label at the aircraft says the same in the WebGL canvas)."""
    page.goto(f"{server}/#/runs/{run_id}")
    page.get_by_test_id("replay").wait_for(timeout=30_000)
    page.get_by_test_id("replay-3d").click()
    frame = page.get_by_test_id("viewer-frame")
    frame.wait_for(timeout=10_000)
    page.frame_locator("[data-testid=viewer-frame]").get_by_text(f"run {run_id} · ").first.wait_for(timeout=30_000)
    return str(frame.get_attribute("data-view"))


def test_each_page_sees_its_own_run_in_3d_and_the_replay_moves_it(server: str, page: Any, browser: Any) -> None:
    auth = {"Authorization": f"Bearer {api_token(server)}"}
    spec = {
        "name": "e2e 3d",
        "mission": {"name": "tiny", "max_duration_s": 8.0},
        "seed": 9,
        "faults": [{"id": "imu.bias", "onset_time_s": 3.0}],
        "execution": {"record_rate_hz": 25},
    }
    cid = fly_campaign(server, auth, spec)
    runs = sorted(
        r["id"] for r in httpx.get(f"{server}/api/v1/runs", params={"campaign_id": cid}, headers=auth).json()["items"]
    )
    assert len(runs) == 2
    sign_in(page, server)
    other_ctx = browser.new_context(viewport={"width": 1280, "height": 800})
    other = other_ctx.new_page()
    try:
        sign_in(other, server)
        view_a = _open_3d(page, server, runs[0])
        view_b = _open_3d(other, server, runs[1])
        assert view_a != view_b
        # each page's scene has only its own run (the label viser draws at its aircraft)
        frame_a = page.frame_locator("[data-testid=viewer-frame]")
        frame_b = other.frame_locator("[data-testid=viewer-frame]")
        assert frame_a.get_by_text(f"run {runs[1]} · ").count() == 0
        assert frame_b.get_by_text(f"run {runs[0]} · ").count() == 0
        # scrub page A: its 3D aircraft takes the pose at T+5.3 s; page B's stays where it was
        page.get_by_test_id("replay-scrub").fill("5.3")
        frame_a.get_by_text(f"run {runs[0]} · T+5.3 s · replay").wait_for(timeout=10_000)
        st = httpx.get(f"{server}/api/v1/viewer/views/{view_a}", headers=auth).json()
        assert st["run_id"] == runs[0] and st["t_s"] == pytest.approx(5.3)
        assert frame_b.get_by_text(f"run {runs[1]} · T+0.0 s").count() == 1
    finally:
        other_ctx.close()
