"""Flights in a real browser: upload a tlog (made from a flown run by the core's writer) through the page with
its progress bar, land on its charts, compare it and open the comparison's report, find it in the list, see a
refused file's message, delete it."""

import re
from pathlib import Path
from typing import Any

import pytest
from uavsim_e2e import ADMIN_PASSWORD, shot

from sim_worker.engine.run import run_flight
from sim_worker.flights.export import write_tlog
from sim_worker.specs.mission import MissionSpec
from sim_worker.specs.run import RunSpec

pytestmark = [pytest.mark.e2e, pytest.mark.timeout(300)]


def test_upload_a_flight_through_the_page_and_see_it_listed(server: str, page: Any, tmp_path: Path) -> None:
    run = run_flight(RunSpec(id="e2e-flight", mission=MissionSpec(name="tiny", max_duration_s=30.0), seed=5))
    tlog = tmp_path / "bench-day.tlog"
    write_tlog(run.columns, tlog)
    png = tmp_path / "photo.tlog"  # named like a log; the content is a PNG signature and header
    png.write_bytes(b"\x89PNG\r\n\x1a\n" + b"\x00\x00\x00\rIHDR" + bytes(17))

    page.goto(server + "/")
    page.get_by_label("User name").fill("admin")
    page.get_by_label("Password").fill(ADMIN_PASSWORD)
    page.get_by_role("button", name="Sign in").click()
    page.get_by_test_id("who").wait_for()
    page.get_by_role("link", name="Flights").click()
    page.get_by_role("heading", name="Flights", exact=True).wait_for()

    # a file that is no log: the server's message is shown, nothing is listed
    page.get_by_label("flight log file").set_input_files(str(png))
    page.get_by_role("button", name="Upload").click()
    alert = page.get_by_test_id("upload-form").get_by_role("alert")
    alert.wait_for(timeout=20_000)
    assert "unknown log format" in alert.inner_text()
    assert page.get_by_test_id("flights").count() == 0

    # the tlog: its size is shown before sending, the progress bar while sending, its page after
    page.get_by_label("flight log file").set_input_files(str(tlog))
    size = page.get_by_test_id("upload-size").inner_text()
    assert "bench-day.tlog" in size and "kB" in size
    page.get_by_role("button", name="Upload").click()
    page.get_by_test_id("upload-progress").wait_for(timeout=10_000)
    page.wait_for_url(re.compile(r".*#/flights/\d+$"), timeout=60_000)
    page.get_by_role("heading", name=re.compile("bench-day")).wait_for()
    assert "tlog" in page.get_by_test_id("flight-meta").inner_text()
    assert "ATTITUDE.roll" in page.get_by_test_id("raw-names").inner_text()
    page.get_by_test_id("flight-charts").wait_for(timeout=30_000)
    page.wait_for_function("document.querySelectorAll('[data-testid=flight-charts] canvas').length >= 6")
    points = page.get_by_test_id("chart-imu_roll_rad").get_attribute("data-points")
    assert int(points or 0) > 500  # at 50 Hz, every sample (fewer than the 2000 asked for)
    # compared with itself: the table says nothing between them
    fid = page.url.rsplit("/", 1)[1]
    page.get_by_label("compare with", exact=True).select_option("flight")
    page.get_by_label("id to compare with").fill(fid)
    page.get_by_role("button", name="Compare").click()
    table = page.get_by_test_id("comparison")
    table.wait_for(timeout=20_000)
    roll = table.locator("tr", has_text="imu_roll_rad").inner_text()
    assert "0.000 °" in roll and "1.0000" in roll, roll
    # its validation report: a plain link signed with a download token, opening the page with its figures
    link = page.get_by_test_id("validation-report").get_by_test_id("report-html")
    page.wait_for_function(
        "document.querySelector('[data-testid=validation-report] [data-testid=report-html]')?.href.includes('dl=')"
    )
    href = link.get_attribute("href") or ""
    assert f"flights/{fid}/compare/report?" in href and f"flight_id={fid}" in href and "format=html" in href
    report = page.request.get(server + href)
    assert report.status == 200 and report.headers["content-type"].startswith("text/html")
    assert "Agreement per channel" in report.text() and "data:image/png;base64," in report.text()
    shot(page, "flights-detail")

    # listed and found by name; deleted after the confirmation
    page.get_by_role("link", name="← all flights").click()
    listing = page.get_by_test_id("flights")
    listing.wait_for()
    assert "bench-day" in listing.inner_text()
    page.get_by_label("search flights").fill("no-such-flight")
    page.get_by_text("No flight matches.").wait_for()
    page.get_by_label("search flights").fill("bench")
    listing.wait_for()
    row = listing.locator("tr", has_text="bench-day")
    assert "tlog" in row.inner_text()
    shot(page, "flights-list")
    row.get_by_role("button", name="Delete").click()
    row.get_by_role("button", name=re.compile("Delete bench-day")).click()
    page.get_by_text("No flight matches.").wait_for(timeout=10_000)
