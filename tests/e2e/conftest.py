"""Browser tests: a real `uavsim serve` on a temp SQLite database, driven by Playwright with Debian's Chromium.

Chromium must be at /usr/bin/chromium (`apt-get install chromium`); the tests fail, not skip, without it.
The UI must be built (`make frontend-build`); when `frontend/dist` is missing and npm is available it is built.
Screenshots go to test-artifacts/screenshots/.
"""

import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest
from support.net import free_port
from uavsim_e2e import ADMIN_PASSWORD

ROOT = Path(__file__).resolve().parents[2]
CHROMIUM = os.environ.get("UAVSIM_CHROMIUM", "/usr/bin/chromium")
CHROME_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line("markers", "e2e: browser end-to-end tests (Playwright + Chromium)")


def _ensure_ui() -> None:
    if (ROOT / "frontend" / "dist" / "index.html").exists():
        return
    npm = shutil.which("npm")
    if npm is None or not (ROOT / "frontend" / "node_modules").exists():
        pytest.fail("the UI is not built: run `make frontend-deps frontend-build` first")
    subprocess.run([npm, "run", "build"], cwd=ROOT / "frontend", check=True, capture_output=True)


@pytest.fixture(scope="session")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    """Base URL of a fresh platform (API + UI + one local worker) on a temp SQLite database."""
    if not Path(CHROMIUM).exists():
        pytest.fail(f"Chromium not found at {CHROMIUM}: apt-get install -y chromium")
    _ensure_ui()
    data = tmp_path_factory.mktemp("uavsim-e2e")
    port = free_port()
    viser_port = free_port()
    env = {
        **os.environ,
        "UAVSIM_ADMIN_PASSWORD": ADMIN_PASSWORD,
        "UAVSIM_DATABASE_URL": f"sqlite:///{data}/uavsim.db",
        "UAVSIM_DATA_DIR": str(data),
        "UAVSIM_SECRET_KEY": "e2e-secret-key-not-for-production",
        "UAVSIM_WORKER_TOKEN": "e2e-worker-token",
        "UAVSIM_ENVIRONMENT": "test",
        "UAVSIM_VISER_PORT": str(viser_port),
        "UAVSIM_API_URL": f"http://127.0.0.1:{port}",
    }
    env.pop("UAVSIM_REDIS_URL", None)
    env.pop("UAVSIM_BROKER_URL", None)
    log = open(data / "server.log", "wb")  # noqa: SIM115
    proc = subprocess.Popen(
        [sys.executable, "-m", "backend.cli", "serve", "--port", str(port), "--workers", "2"],
        cwd=ROOT,
        env=env,
        stdout=log,
        stderr=subprocess.STDOUT,
        start_new_session=True,
    )
    base = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 90
    while True:
        if proc.poll() is not None:
            log.flush()
            pytest.fail(f"uavsim serve exited ({proc.returncode}):\n{(data / 'server.log').read_text()[-3000:]}")
        try:
            if httpx.get(f"{base}/healthz", timeout=1).status_code == 200:
                break
        except httpx.HTTPError:
            pass
        if time.monotonic() > deadline:
            proc.kill()
            pytest.fail("uavsim serve did not come up in 90 s")
        time.sleep(0.3)
    try:
        yield base
    finally:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=10)
        log.close()


@pytest.fixture(scope="session")
def browser() -> Iterator[Any]:
    from playwright.sync_api import sync_playwright

    if not Path(CHROMIUM).exists():
        pytest.fail(f"Chromium not found at {CHROMIUM}: apt-get install -y chromium")
    with sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=CHROMIUM, args=CHROME_ARGS, headless=True)
        yield b
        b.close()


@pytest.fixture
def page(browser: Any, tmp_path: Path) -> Iterator[Any]:
    """A 1280×800 page; console errors and page errors fail the test."""
    ctx = browser.new_context(viewport={"width": 1280, "height": 800}, accept_downloads=True)
    pg = ctx.new_page()
    errors: list[str] = []
    pg.on("pageerror", lambda e: errors.append(f"pageerror: {e} {getattr(e, 'stack', '')}"))

    def on_console(msg: Any) -> None:
        if msg.type != "error":
            return
        url = (msg.location or {}).get("url", "")
        # expected refusals the tests provoke on purpose: a wrong password; the optional 3D-viewer endpoint; a
        # file that is no flight log
        if "Failed to load resource" in msg.text and (
            ("/api/v1/auth/token" in url and "401" in msg.text)
            or "/api/v1/viewer" in url
            or (url.endswith("/api/v1/flights") and "422" in msg.text)
        ):
            return
        errors.append(f"console: {msg.text} at {url}")

    pg.on("console", on_console)
    pg.console_errors = errors
    yield pg
    ctx.close()
    assert not errors, "errors in the browser console:\n" + "\n".join(errors)
