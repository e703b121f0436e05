"""Helpers of the browser tests (imported by conftest.py and the test modules)."""

from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
SHOTS = ROOT / "test-artifacts" / "screenshots"
ADMIN_PASSWORD = "e2e-admin-password"


def shot(page: Any, name: str, full_page: bool = True) -> Path:
    """Save a screenshot of the page to test-artifacts/screenshots/<name>.png."""
    SHOTS.mkdir(parents=True, exist_ok=True)
    path = SHOTS / f"{name}.png"
    page.screenshot(path=str(path), full_page=full_page)
    return path
