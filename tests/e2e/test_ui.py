"""The operator's path through the UI in a real browser: sign in, build and start a campaign, watch a run
live, open the run analysis and the campaign report, download an export."""

import io
import math
import re
import time
import zipfile
from pathlib import Path
from typing import Any

import httpx
import pyarrow.parquet as pq
import pytest
from uavsim_e2e import ADMIN_PASSWORD, shot

pytestmark = [pytest.mark.e2e, pytest.mark.timeout(600)]


def sign_in(page: Any, base: str) -> None:
    page.goto(base + "/")
    page.get_by_label("User name").fill("admin")
    page.get_by_label("Password").fill(ADMIN_PASSWORD)
    page.get_by_role("button", name="Sign in").click()
    page.get_by_test_id("who").wait_for()


def fly_campaign(server: str, auth: dict[str, str], spec: dict[str, Any]) -> int:
    """Create and start a campaign through the API; its id once it has finished (completed or failed)."""
    r = httpx.post(f"{server}/api/v1/campaigns", json=spec, params={"start": "true"}, headers=auth)
    assert r.status_code == 201, r.text
    cid = int(r.json()["id"])
    deadline = time.monotonic() + 180
    while httpx.get(f"{server}/api/v1/campaigns/{cid}", headers=auth).json()["status"] not in ("completed", "failed"):
        assert time.monotonic() < deadline, "the campaign did not finish"
        time.sleep(0.5)
    return cid


def wait_campaign_status(page: Any, statuses: set[str], timeout_s: float = 180) -> str:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        badge = page.locator("h1 [data-status]").first
        if badge.count():
            st = badge.get_attribute("data-status")
            if st in statuses:
                return str(st)
        time.sleep(0.5)
    raise AssertionError(f"campaign did not reach {statuses} in {timeout_s} s")


def api_token(base: str) -> str:
    r = httpx.post(f"{base}/api/v1/auth/token", data={"username": "admin", "password": ADMIN_PASSWORD})
    r.raise_for_status()
    return str(r.json()["access_token"])


def test_operator_flow(server: str, page: Any, tmp_path: Path) -> None:
    base = server
    # -- sign in (a wrong password first) ------------------------------------------------------------------
    page.goto(base + "/")
    page.get_by_label("User name").fill("admin")
    page.get_by_label("Password").fill("wrong")
    page.get_by_role("button", name="Sign in").click()
    page.get_by_role("alert").wait_for()
    assert "wrong" in page.get_by_role("alert").inner_text()
    shot(page, "01-sign-in")
    sign_in(page, base)

    # -- dashboard: the local worker registers -------------------------------------------------------------
    page.get_by_role("heading", name="Dashboard").wait_for()
    page.get_by_test_id("workers").wait_for(timeout=30_000)
    assert "sitl" in page.get_by_test_id("workers").inner_text()

    # -- campaign builder ----------------------------------------------------------------------------------
    page.get_by_role("link", name="New campaign").first.click()
    page.get_by_role("heading", name="New campaign").wait_for()
    page.locator("input[name=name]").fill("e2e smoke")
    page.locator("select[name=mission]").select_option("short")
    page.locator("fieldset.phases").first.get_by_label("glide").uncheck()
    page.locator("input[name=onset]").fill("5")
    for fid in ("gps.spoofing", "servo.damage", "imu.bias"):
        page.get_by_test_id("add-fault-select").select_option(fid)
        page.get_by_role("button", name="Add fault").click()
    gain = page.get_by_test_id("fault-1").locator("input[data-param=gain]")
    gain.fill("5")  # out of range: validated as you type
    page.get_by_test_id("fault-1").get_by_text("above the maximum").wait_for()
    assert page.get_by_test_id("save-start").is_disabled()
    gain.fill("0.7")
    assert page.get_by_test_id("run-count").inner_text().strip() == "4 runs"
    page.get_by_test_id("server-check").filter(has_text="accepts").wait_for(timeout=10_000)
    shot(page, "02-campaign-builder")
    page.get_by_test_id("save-start").click()
    page.wait_for_url(re.compile(r".*#/campaigns/\d+$"))
    campaign_id = int(page.url.rsplit("/", 1)[-1])
    assert wait_campaign_status(page, {"completed", "failed"}) == "completed"
    page.get_by_test_id("runs").wait_for()
    shot(page, "03-campaign-detail")

    # -- live view: a copy of the campaign flown in real time ----------------------------------------------
    page.get_by_role("link", name="Edit a copy").click()
    page.locator("input[name=name]").wait_for()
    page.wait_for_function("document.querySelector('input[name=name]').value.includes('(copy)')")
    page.locator("select[name=pacing]").select_option("realtime")
    page.get_by_test_id("server-check").filter(has_text="accepts").wait_for(timeout=10_000)
    page.get_by_test_id("save-start").click()
    page.wait_for_url(re.compile(r".*#/campaigns/\d+$"))
    live_campaign = int(page.url.rsplit("/", 1)[-1])
    assert live_campaign != campaign_id
    page.get_by_role("link", name="live").first.wait_for(timeout=60_000)
    page.get_by_role("link", name="live").first.click()
    pfd = page.get_by_test_id("pfd")
    page.wait_for_function("document.querySelector('[data-testid=pfd]')?.dataset.t !== undefined", timeout=60_000)
    t1 = float(pfd.get_attribute("data-t"))
    pts1 = int(page.get_by_test_id("chart-roll").get_attribute("data-points"))
    roll1 = pfd.get_attribute("data-roll")
    time.sleep(3)
    t2 = float(pfd.get_attribute("data-t"))
    pts2 = int(page.get_by_test_id("chart-roll").get_attribute("data-points"))
    roll2 = pfd.get_attribute("data-roll")
    assert t2 > t1 + 1.5, (t1, t2)  # the attitude display follows the stream
    assert pts2 > pts1, (pts1, pts2)  # and so do the strip charts
    assert roll1 != roll2 or pfd.get_attribute("data-pitch") is not None
    assert page.get_by_test_id("stream-state").inner_text().startswith("stream: open")
    assert page.locator(".charts canvas").count() >= 6
    # the live map: the true track grows with the frames, the GPS and estimate tracks come with them
    live1 = _track_points(page)
    time.sleep(1.0)
    live2 = _track_points(page)
    assert live2["true"] > live1["true"] > 10 and live2["gps"] > 10 and live2["nav"] > 10, (live1, live2)
    page.get_by_role("button", name="show").click()  # the 3D view: embedded or a clear message
    page.locator("[data-testid=viewer-frame], [data-testid=viewer-off]").first.wait_for(timeout=10_000)
    if page.get_by_test_id("viewer-frame").count():
        # the viser client draws into a canvas once it has connected to its server
        page.frame_locator("[data-testid=viewer-frame]").locator("canvas").first.wait_for(timeout=20_000)
        time.sleep(1.0)
    # the viewport only: a full-page capture of the live page with the map waits past 30 s here (see the report)
    page.evaluate("window.scrollTo(0, 0)")  # the PFD and the map
    shot(page, "04-live-view", full_page=False)
    # stop the real-time copy
    page.goto(f"{base}/#/campaigns/{live_campaign}")
    asked: list[str] = []
    page.once("dialog", lambda d: (asked.append(d.message), d.dismiss()))
    page.get_by_role("button", name="Cancel").click()  # dismissed: nothing happens
    page.wait_for_timeout(500)
    assert asked and "Cancel campaign" in asked[0], asked
    assert "cancelled" not in page.locator(".titlebar").inner_text()
    page.once("dialog", lambda d: d.accept())
    page.get_by_role("button", name="Cancel").click()
    wait_campaign_status(page, {"cancelled"}, 60)
    # the bar shows the cancelled runs as such, not as a full green bar
    page.wait_for_function("document.querySelector('.progress').getAttribute('aria-label').includes('cancelled')")
    assert page.locator(".progress .bar.cancelled").evaluate("e => e.getBoundingClientRect().width") > 0

    # -- run analysis of a fault run -----------------------------------------------------------------------
    tok = api_token(base)
    runs = httpx.get(
        f"{base}/api/v1/runs",
        params={"campaign_id": campaign_id, "fault_id": "gps.spoofing"},
        headers={"Authorization": f"Bearer {tok}"},
    ).json()["items"]
    run_id = runs[0]["id"]
    page.goto(f"{base}/#/runs/{run_id}")
    page.get_by_test_id("analysis-charts").wait_for(timeout=30_000)
    page.wait_for_function("document.querySelectorAll('[data-testid=analysis-charts] canvas').length >= 7")
    assert "miss distance" in page.get_by_test_id("assessment").inner_text()
    assert "fault_onset" in page.get_by_test_id("events").inner_text()
    shot(page, "05-run-analysis")
    # a plain signed link: the browser streams the file to disk itself, the page never holds it
    csv_link = "[data-testid=exports] [data-testid=export-csv]"
    page.wait_for_function(f"document.querySelector('{csv_link}')?.href?.includes('dl=')")
    with page.expect_download() as dl:
        page.get_by_test_id("exports").get_by_test_id("export-csv").click()
    d = dl.value
    assert d.suggested_filename == f"run_{run_id}.csv"
    out = tmp_path / d.suggested_filename
    d.save_as(out)
    head = out.read_text().splitlines()
    assert len(head) > 100 and "roll_rad" in "\n".join(head[:30])

    # -- campaign report: matrix, a cell's runs, print layout ----------------------------------------------
    page.goto(f"{base}/#/campaigns/{campaign_id}/report")
    matrix = page.get_by_test_id("matrix")
    matrix.wait_for()
    cells = matrix.locator("button.cell")
    assert cells.count() == 3
    assert all(cells.nth(i).get_attribute("data-outcome") for i in range(3))
    cells.first.click()
    page.get_by_test_id("cell-detail").get_by_role("link").first.wait_for()
    shot(page, "06-campaign-report")
    page.emulate_media(media="print")
    shot(page, "07-campaign-report-print")
    page.emulate_media(media="screen")
    page.get_by_test_id("cell-detail").get_by_role("link").first.click()
    page.get_by_test_id("assessment").wait_for()

    # -- dashboard with history ----------------------------------------------------------------------------
    page.goto(base + "/#/")
    page.get_by_test_id("recent-runs").wait_for(timeout=15_000)
    shot(page, "08-dashboard")


def test_viewer_sees_no_controls(server: str, page: Any) -> None:
    tok = api_token(server)
    h = {"Authorization": f"Bearer {tok}"}
    r = httpx.post(
        f"{server}/api/v1/users",
        json={"username": "watcher", "password": "watcher-pass-123", "role": "viewer"},
        headers=h,
    )
    assert r.status_code in (201, 409), r.text
    page.goto(server + "/")
    page.get_by_label("User name").fill("watcher")
    page.get_by_label("Password").fill("watcher-pass-123")
    page.get_by_role("button", name="Sign in").click()
    page.get_by_test_id("who").wait_for()
    assert "viewer" in page.get_by_test_id("who").inner_text()
    page.get_by_role("link", name="Campaigns", exact=True).click()
    page.get_by_role("heading", name="Campaigns", exact=True).wait_for()
    assert page.get_by_role("link", name="New campaign").count() == 0
    page.goto(server + "/#/campaigns/new")
    page.get_by_text("cannot create campaigns").wait_for()


def test_reference_campaign_from_the_builder(server: str, page: Any) -> None:
    """A new operator's path: one click fills the reference campaign; the server accepts it as it is."""
    sign_in(page, server)
    page.goto(server + "/#/campaigns/new")
    page.get_by_test_id("load-reference").click()
    auth = {"Authorization": f"Bearer {api_token(server)}"}
    n_faults = len(httpx.get(f"{server}/api/v1/faults", headers=auth).json())
    expected = f"{2 * n_faults + 1} runs"
    page.wait_for_function(
        "want => document.querySelector('[data-testid=run-count]').innerText.trim() === want", arg=expected
    )
    page.get_by_test_id("server-check").wait_for(timeout=15_000)
    assert page.get_by_test_id("server-check").inner_text().startswith("✓")
    shot(page, "10-builder-reference")


def test_a_finished_fault_run_shows_its_judgement(server: str, page: Any) -> None:
    """The damage analysis where the operator looks: the run analysis shows what the worker judged (the same
    judgement the API stores), its detection is marked on the plots, the report shows the confusion matrix."""
    auth = {"Authorization": f"Bearer {api_token(server)}"}
    spec = {
        "name": "e2e judgement",
        "mission": {"name": "tiny", "max_duration_s": 8.0},
        "seed": 3,
        "faults": [{"id": "servo.stuck", "onset_time_s": 4.0}],
        "execution": {"record_rate_hz": 25},
    }
    cid = fly_campaign(server, auth, spec)
    runs = httpx.get(f"{server}/api/v1/runs", params={"campaign_id": cid}, headers=auth).json()["items"]
    fault = next(x for x in runs if not x["is_baseline"])
    stored = httpx.get(f"{server}/api/v1/runs/{fault['id']}/diagnosis", headers=auth).json()["diagnosis"]
    assert stored["detected"], stored

    sign_in(page, server)
    page.goto(f"{server}/#/runs/{fault['id']}")
    judgement = page.get_by_test_id("judgement")
    judgement.wait_for(timeout=30_000)
    assert judgement.get_attribute("data-detected") == "yes"
    assert judgement.get_attribute("data-mode") == stored["mode"]
    text = judgement.inner_text()
    assert stored["component"] in text and f"{stored['detection_time_s']:.2f} s" in text
    assert page.get_by_test_id("judgement-sentence").inner_text().strip() == stored["summary"].strip()
    evidence = page.get_by_test_id("evidence").locator("tbody tr")
    assert evidence.count() == len(stored["evidence"]) > 0
    assert stored["evidence"][0]["feature"] in evidence.first.inner_text()
    assert page.get_by_test_id("probabilities").locator("tbody tr").count() >= 1
    page.get_by_test_id("analysis-charts").wait_for(timeout=30_000)
    shot(page, "09-run-judgement")

    page.goto(f"{server}/#/campaigns/{cid}/report")
    cell = page.locator(f'[data-testid=confusion] [data-cell="servo.stuck|{stored["mode"]}"]')
    cell.wait_for(timeout=30_000)
    assert cell.inner_text().strip() == "1"
    assert "servo.stuck" in page.get_by_test_id("per-mode").inner_text()
    shot(page, "10-campaign-diagnosis")


def test_campaign_report_page_and_pdf_download(server: str, page: Any, tmp_path: Path) -> None:
    """The campaign's HTML report opens from the campaign page with every figure drawn, and its PDF (and the
    run's) arrives by the browser's own download: pages, the campaign's name and faults in their text."""
    from pypdf import PdfReader

    auth = {"Authorization": f"Bearer {api_token(server)}"}
    spec = {
        "name": "e2e report",
        "mission": {"name": "tiny", "max_duration_s": 8.0},
        "seed": 4,
        "faults": [{"id": "servo.stuck", "onset_time_s": 3.0}, {"id": "imu.bias", "onset_time_s": 3.0}],
        "execution": {"record_rate_hz": 25},
    }
    cid = fly_campaign(server, auth, spec)

    sign_in(page, server)
    page.goto(f"{server}/#/campaigns/{cid}")
    report = page.get_by_test_id("reports").get_by_test_id("report-html")
    page.wait_for_function(
        "() => document.querySelector('[data-testid=reports] [data-testid=report-html]')?.href?.includes('dl=')"
    )
    dataset_href = page.get_by_test_id("dataset-parquet").get_attribute("href") or ""
    assert dataset_href.startswith(f"/api/v1/campaigns/{cid}/dataset?format=parquet&dl="), dataset_href
    shot(page, "11-campaign-downloads")
    with page.context.expect_page() as opened:
        report.click()
    html = opened.value
    html.wait_for_load_state("load")
    body = html.locator("body").inner_text()
    assert "Campaign report: e2e report" in body and "servo.stuck" in body and "imu.bias" in body
    sizes = html.evaluate("() => Array.from(document.images).map((i) => [i.complete, i.naturalWidth])")
    assert len(sizes) >= 1 and all(done and w > 0 for done, w in sizes), sizes
    shot(html, "12-campaign-report-html")
    html.close()

    with page.expect_download() as dl:
        page.get_by_test_id("reports").get_by_test_id("report-pdf").click()
    assert dl.value.suggested_filename == f"campaign_{cid}_report.pdf"
    path = tmp_path / "campaign.pdf"
    dl.value.save_as(path)
    reader = PdfReader(path)
    text = "\n".join(p.extract_text() or "" for p in reader.pages)
    assert len(reader.pages) > 0 and "Campaign report: e2e report" in text and "imu.bias" in text

    # the data set from the export area: a zip whose runs are the campaign's
    with page.expect_download() as dl:
        page.get_by_test_id("dataset-parquet").click()
    assert dl.value.suggested_filename == f"campaign_{cid}_dataset_parquet.zip"
    path = tmp_path / "dataset.zip"
    dl.value.save_as(path)
    with zipfile.ZipFile(path) as zf:
        meta = pq.read_table(io.BytesIO(zf.read(f"campaign_{cid}_dataset/runs.parquet"))).to_pylist()
    runs = httpx.get(f"{server}/api/v1/runs", params={"campaign_id": cid}, headers=auth).json()["items"]
    assert {m["run_id"] for m in meta} == {x["key"] for x in runs}

    # the run analysis page: the run's damage report the same way
    fault = next(x for x in runs if x["fault_id"] == "servo.stuck")
    page.goto(f"{server}/#/runs/{fault['id']}")
    page.wait_for_function(
        "() => document.querySelector('[data-testid=exports] [data-testid=report-pdf]')?.href?.includes('dl=')"
    )
    with page.expect_download() as dl:
        page.get_by_test_id("exports").get_by_test_id("report-pdf").click()
    path = tmp_path / "run.pdf"
    dl.value.save_as(path)
    reader = PdfReader(path)
    text = "\n".join(p.extract_text() or "" for p in reader.pages)
    assert len(reader.pages) > 1 and f"Run report: {fault['id']}" in text and "servo.stuck" in text


def test_replay_and_signal_panels_of_a_finished_run(server: str, page: Any) -> None:
    """A finished run replays through the PFD and the trajectory (play, speed, scrub, a click on a chart seeks);
    the displayed values at a scrubbed time are the stored ones; a picked channel's panel with its counterparts
    and a sweep's runs overlaid reads a value for every line at the cursor; the copied URL reopens the view."""
    auth = {"Authorization": f"Bearer {api_token(server)}"}
    spec = {
        "name": "e2e replay",
        "mission": {"name": "tiny", "max_duration_s": 8.0},
        "seed": 6,
        "faults": [{"id": "imu.bias", "onset_time_s": 3.0, "sweep": {"bias_x": [2.0, 6.0, 12.0]}}],
        "execution": {"record_rate_hz": 25},
    }
    cid = fly_campaign(server, auth, spec)
    runs = httpx.get(f"{server}/api/v1/runs", params={"campaign_id": cid}, headers=auth).json()["items"]
    sweep = sorted(r["id"] for r in runs if r["fault_id"] == "imu.bias")
    assert len(sweep) == 3
    run_id = sweep[0]
    stored = httpx.get(
        f"{server}/api/v1/runs/{run_id}/timeseries", params={"channels": "roll_rad"}, headers=auth
    ).json()["channels"]["roll_rad"]

    sign_in(page, server)
    page.goto(f"{server}/#/runs/{run_id}")
    page.get_by_test_id("replay").wait_for(timeout=30_000)
    pfd = page.get_by_test_id("pfd")
    assert abs(float(pfd.get_attribute("data-t")) - stored["t_s"][0]) < 0.006

    # -- play at 2x: the replay time and the PFD move ---------------------------------------------------------
    page.get_by_test_id("replay-speed").select_option("2")
    page.get_by_test_id("replay-play").click()
    page.wait_for_function(
        "Number(document.querySelector('[data-testid=replay-time]').dataset.t) > 1.5", timeout=10_000
    )
    page.wait_for_function("Number(document.querySelector('[data-testid=pfd]').dataset.t) > 1.5")
    page.get_by_test_id("replay-play").click()  # pause
    paused = float(page.get_by_test_id("replay-time").get_attribute("data-t"))
    page.wait_for_timeout(500)
    assert float(page.get_by_test_id("replay-time").get_attribute("data-t")) == paused

    # -- scrub: the PFD shows the stored sample at that time ---------------------------------------------------
    page.get_by_test_id("replay-scrub").fill("5.3")
    page.wait_for_function("document.querySelector('[data-testid=replay-time]').dataset.t === '5.30'")
    i = max(k for k, t in enumerate(stored["t_s"]) if t <= 5.3)
    assert abs(float(pfd.get_attribute("data-t")) - stored["t_s"][i]) < 0.006
    assert abs(float(pfd.get_attribute("data-roll")) - stored["values"][i] * 180 / math.pi) < 0.006
    aircraft = page.get_by_test_id("trajectory").get_by_test_id("aircraft")
    at_53 = (aircraft.get_attribute("data-x"), aircraft.get_attribute("data-y"))

    # -- a click on a chart seeks there ------------------------------------------------------------------------
    over = page.locator("[data-testid=analysis-charts] .u-over").first
    box = over.bounding_box()
    over.click(position={"x": box["width"] * 0.25, "y": box["height"] / 2})
    page.wait_for_function("Number(document.querySelector('[data-testid=replay-time]').dataset.t) < 4")
    assert (aircraft.get_attribute("data-x"), aircraft.get_attribute("data-y")) != at_53

    # -- a panel of a picked channel, its counterparts, the sweep overlaid -------------------------------------
    panels = page.get_by_test_id("signal-panel")
    n0 = panels.count()
    page.get_by_test_id("add-panel").select_option("imu_roll_rad")
    page.wait_for_function(f"document.querySelectorAll('[data-testid=signal-panel]').length === {n0 + 1}")
    mine = panels.nth(n0)
    assert mine.get_attribute("data-channels") == "imu_roll_rad"
    mine.get_by_role("button", name="+ true/measured/estimated").click()
    page.wait_for_function(
        f"document.querySelectorAll('[data-testid=signal-panel]')[{n0}].dataset.channels"
        " === 'roll_rad,imu_roll_rad,fc_roll_cmd_rad'"
    )
    page.get_by_test_id("overlay-picker").locator("summary").click()
    page.get_by_test_id("overlay-picker").get_by_role("button", name="all runs of this fault (2)").click()
    for other in sweep[1:]:
        page.get_by_test_id("overlay-picker").locator(f"input[data-run='{other}']").wait_for()
        assert page.get_by_test_id("overlay-picker").locator(f"input[data-run='{other}']").is_checked()
    legend = mine.locator(".u-legend .u-series")
    # 3 channels of this run, of the baseline and of the 2 other sweep runs, plus the time column
    page.wait_for_function(
        f"document.querySelectorAll('[data-testid=signal-panel]')[{n0}]"
        ".querySelectorAll('.u-legend .u-series').length === 13"
    )
    assert f"roll_rad · run {sweep[2]}" in mine.inner_text()
    # the readout at the cursor: a value for every line (one time base), not "—", once every series has arrived
    page.locator("[data-testid=signals][data-loading=no]").wait_for()
    mine.locator(".u-over").hover(position={"x": box["width"] * 0.6, "y": 40})
    values = [legend.nth(k).locator(".u-value").inner_text() for k in range(legend.count())]
    assert all(v not in ("—", "") for v in values), values
    shot(page, "13-run-replay-signals", full_page=True)

    # -- the copied URL reopens the same view ------------------------------------------------------------------
    page.mouse.move(0, 0)
    page.get_by_test_id("replay-scrub").fill("6.1")
    page.wait_for_function("location.hash.includes('t=6.10')", timeout=5_000)
    url = page.url
    channels = [panels.nth(k).get_attribute("data-channels") for k in range(panels.count())]
    assert "o=" in url and "p=" in url
    page.goto(f"{server}/#/")
    page.get_by_role("heading", name="Dashboard").wait_for()
    page.goto(url)
    page.get_by_test_id("replay").wait_for(timeout=30_000)
    page.wait_for_function("document.querySelector('[data-testid=replay-time]').dataset.t === '6.10'")
    assert [panels.nth(k).get_attribute("data-channels") for k in range(panels.count())] == channels
    page.wait_for_function(
        f"document.querySelectorAll('[data-testid=signal-panel]')[{n0}]"
        ".querySelectorAll('.u-legend .u-series').length === 13"
    )
    j = max(k for k, t in enumerate(stored["t_s"]) if t <= 6.1)
    assert abs(float(pfd.get_attribute("data-roll")) - stored["values"][j] * 180 / math.pi) < 0.006


# the map's track colours (frontend/src/components/RunMap.tsx TRACK_COLORS)
TRACK_RGB = {"true": (0x4F, 0xC3, 0xF7), "gps": (0xFF, 0xB7, 0x4D), "nav": (0xE0, 0x40, 0xFB)}
COUNT_PIXELS = """(rgb) => {
  let n = 0;
  for (const c of document.querySelectorAll('[data-testid=track-map] canvas')) {
    const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
    const near = (i, k) => Math.abs(d[i + k] - rgb[k]) < 24;
    for (let i = 0; i < d.length; i += 4) if (d[i + 3] > 200 && near(i, 0) && near(i, 1) && near(i, 2)) n++;
  }
  return n;
}"""


def _track_points(page: Any) -> dict[str, int]:
    attr = page.get_by_test_id("track-map").get_attribute("data-track-points") or ""
    return {k: int(v) for k, v in (p.split(":") for p in attr.split())}


def test_map_shows_true_gps_and_estimated_tracks_of_a_spoofed_run(server: str, page: Any) -> None:
    """A GPS-spoofing run's map draws three tracks (true, GPS-reported, the flight computer's estimate) and
    the baseline; the GPS track leaves the true one by the spoofed shift; a layer toggles, the map zooms,
    the cursor reads coordinates. Then the runs list filters by status."""
    auth = {"Authorization": f"Bearer {api_token(server)}"}
    spec = {
        "name": "e2e map",
        "mission": {"name": "tiny", "max_duration_s": 10.0},
        "seed": 5,
        "faults": [
            {
                "id": "gps.spoofing",
                "onset_time_s": 3.0,
                "params": {"lat_offset_deg": 0.002, "lon_offset_deg": 0.002, "ramp_s": 2.0},
            }
        ],
        "execution": {"record_rate_hz": 25},
    }
    cid = fly_campaign(server, auth, spec)
    runs = httpx.get(f"{server}/api/v1/runs", params={"campaign_id": cid}, headers=auth).json()["items"]
    fault = next(x for x in runs if not x["is_baseline"])
    assert fault["status"] == "completed", fault
    stored = httpx.get(
        f"{server}/api/v1/runs/{fault['id']}/timeseries",
        params={"channels": "lat_deg,gps_lat_deg,gps_fix_type", "max_points": 6000, "method": "stride"},
        headers=auth,
    ).json()["channels"]
    n_true = sum(v is not None for v in stored["lat_deg"]["values"])
    n_gps = sum(f is not None and f >= 2 for f in stored["gps_fix_type"]["values"])
    # the spoofed GPS ends ~0.002° (220 m) north of the true position
    assert stored["gps_lat_deg"]["values"][-1] - stored["lat_deg"]["values"][-1] > 0.0015

    sign_in(page, server)
    page.goto(f"{server}/#/runs/{fault['id']}")
    m = page.get_by_test_id("track-map")
    m.wait_for(timeout=30_000)
    page.wait_for_function(
        "() => Number(document.querySelector('[data-testid=track-map]')?.dataset.trackLayers) >= 4", timeout=30_000
    )
    pts = _track_points(page)
    assert pts["true"] == n_true and pts["gps"] == n_gps > 50, (pts, n_true, n_gps)
    assert pts["nav"] > 50 and pts["baseline"] > 50, pts
    m.scroll_into_view_if_needed()
    z_all = float(m.get_attribute("data-zoom") or "nan")  # tracks, launch and target: km apart
    page.get_by_test_id("map-fit-tracks").click()  # the tracks only: a few hundred metres
    page.wait_for_function(
        f"() => Number(document.querySelector('[data-testid=track-map]').dataset.zoom) > {z_all + 1}", timeout=5_000
    )
    page.wait_for_timeout(500)  # a render frame of the canvas after the fit
    m.screenshot(path=str(shot(page, "12-run-page-with-map").with_name("12-run-map.png")))
    drawn = {k: page.evaluate(COUNT_PIXELS, list(rgb)) for k, rgb in TRACK_RGB.items()}
    assert all(n > 100 for n in drawn.values()), drawn

    # the GPS layer off: its colour leaves the canvas, the others stay
    page.get_by_test_id("map-legend-gps").get_by_role("checkbox").uncheck()
    page.wait_for_function("() => document.querySelector('[data-testid=track-map]').dataset.trackLayers === '3'")
    page.wait_for_timeout(300)
    assert page.evaluate(COUNT_PIXELS, list(TRACK_RGB["gps"])) < drawn["gps"] / 20
    assert page.evaluate(COUNT_PIXELS, list(TRACK_RGB["true"])) > 100
    page.get_by_test_id("map-legend-gps").get_by_role("checkbox").check()

    # zoom in with the control: one level deeper
    z0 = float(m.get_attribute("data-zoom") or "nan")
    m.locator(".ol-zoom-in").click()
    page.wait_for_function(
        f"() => Number(document.querySelector('[data-testid=track-map]').dataset.zoom) > {z0 + 0.9}", timeout=5_000
    )
    assert m.locator(".ol-scale-bar").count() == 1
    box = m.locator(".trackmap-canvas").bounding_box()
    page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    assert re.search(
        r"\d+\.\d{6}° N, \d+\.\d{6}° E · \d+ m from target", page.get_by_test_id("map-cursor").inner_text()
    )

    # the runs list: filter by status through the select, the URL keeps it, the table shows only those
    page.goto(f"{server}/#/runs?campaign_id={cid}")
    page.get_by_test_id("runs").wait_for()
    assert page.get_by_test_id("runs").locator("tbody tr").count() == 2
    page.get_by_test_id("runs-filters").get_by_label("status").select_option("running")
    page.get_by_text("No run matches.").wait_for()
    assert "status=running" in page.url
    page.get_by_test_id("runs-filters").get_by_label("status").select_option("completed")
    page.get_by_test_id("runs").wait_for()
    rows = page.get_by_test_id("runs").locator("tbody tr")
    assert rows.count() == 2 and "status=completed" in page.url
    first = "() => document.querySelector('[data-testid=runs] tbody tr')?.dataset.runId"
    base_id = next(x["id"] for x in runs if x["is_baseline"])
    assert page.evaluate(first) == str(base_id)  # by id, ascending: the baseline first
    page.get_by_test_id("sort-id").click()  # the sorted column again: descending
    page.wait_for_function(f"() => ({first})() === '{fault['id']}'")
    assert "order=desc" in page.url
    page.get_by_test_id("sort-outcome").click()  # another column: ascending, by severity
    page.wait_for_function("() => location.href.includes('sort=outcome') && !location.href.includes('order=desc')")
    outcomes = (
        page.get_by_test_id("runs")
        .locator("tbody [data-outcome]")
        .evaluate_all("els => els.map(e => e.dataset.outcome)")
    )
    order = ["nominal", "degraded", "mission_failed", "lost_control", "error"]
    assert [order.index(o) for o in outcomes] == sorted(order.index(o) for o in outcomes), outcomes
