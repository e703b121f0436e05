"""Browser tests of the workers page, user and API-token management, the sign-in shared by tabs, and pages that
fit a 390 px phone without sideways scrolling (issue 12, "Builder, lists, campaigns, users")."""

import uuid
from typing import Any

import httpx
import pytest
from test_ui import api_token, fly_campaign, sign_in
from uavsim_e2e import shot

pytestmark = [pytest.mark.e2e, pytest.mark.timeout(600)]


def _auth(server: str) -> dict[str, str]:
    return {"Authorization": f"Bearer {api_token(server)}"}


def test_workers_users_and_api_tokens(server: str, page: Any) -> None:
    sign_in(page, server)
    admin = _auth(server)
    # workers: the local pool of `uavsim serve --workers 2`, with its two run slots
    page.get_by_role("link", name="Workers").click()
    table = page.get_by_test_id("workers-page")
    table.wait_for()
    workers = httpx.get(f"{server}/api/v1/workers", headers=admin).json()
    pool = next(w for w in workers if w["alive"])
    row = table.locator(f'tr[data-worker="{pool["name"]}"]')
    assert row.get_by_test_id("slots").inner_text() == str(pool["concurrency"]) == "2"
    shot(page, "workers")

    # users: create one, change the role, deactivate; each change is what the API then says
    name = f"op-{uuid.uuid4().hex[:6]}"
    page.get_by_role("link", name="Users").click()
    page.get_by_label("new user name").fill(name)
    page.get_by_label("new user password").fill("password-123")
    page.get_by_label("new user role").select_option("operator")
    page.get_by_role("button", name="Create").click()
    page.locator(f'tr[data-user="{name}"]').wait_for()

    def user() -> dict[str, Any]:
        return next(u for u in httpx.get(f"{server}/api/v1/users", headers=admin).json() if u["username"] == name)

    assert user()["role"] == "operator" and user()["is_active"] is True
    with page.expect_response(lambda r: "/api/v1/users/" in r.url and r.request.method == "PATCH"):
        page.get_by_label(f"role of {name}").select_option("viewer")
    assert user()["role"] == "viewer"
    with page.expect_response(lambda r: "/api/v1/users/" in r.url and r.request.method == "PATCH"):
        page.get_by_label(f"{name} active").click()  # a controlled box: it turns once the API has answered
    assert user()["is_active"] is False
    shot(page, "users")

    # API tokens: the secret is shown once and works; revoked, it no longer does
    page.get_by_role("link", name="API tokens").click()
    page.get_by_label("token name").fill("ci-pipeline")
    page.get_by_role("button", name="Create").click()
    secret = page.get_by_test_id("token-secret").locator("code").inner_text()
    assert httpx.get(f"{server}/api/v1/auth/me", headers={"Authorization": f"Bearer {secret}"}).status_code == 200
    page.on("dialog", lambda d: d.accept())
    row = page.locator('tr[data-token="ci-pipeline"]').first
    row.get_by_role("button", name="Revoke").click()
    page.locator('tr[data-token="ci-pipeline"] [data-testid="token-state"]', has_text="revoked").first.wait_for()
    assert httpx.get(f"{server}/api/v1/auth/me", headers={"Authorization": f"Bearer {secret}"}).status_code == 401
    shot(page, "tokens")


def test_sign_in_is_shared_by_tabs_and_another_user_starts_at_the_dashboard(server: str, page: Any) -> None:
    sign_in(page, server)
    # a link opened in another tab opens signed in, on its page
    tab = page.context.new_page()
    tab.goto(server + "/#/workers")
    tab.get_by_test_id("who").wait_for()
    assert tab.get_by_role("heading", name="Workers").is_visible()
    # signing out in one tab signs out the other
    tab.get_by_role("button", name="Sign out").click()
    page.get_by_label("User name").wait_for()
    tab.close()
    # signing in as someone else starts at the dashboard, not on the previous user's page
    name = f"view-{uuid.uuid4().hex[:6]}"
    r = httpx.post(
        f"{server}/api/v1/users",
        json={"username": name, "password": "password-123", "role": "viewer"},
        headers=_auth(server),
    )
    assert r.status_code == 201, r.text
    page.goto(server + "/#/tokens")
    page.get_by_label("User name").fill(name)
    page.get_by_label("Password").fill("password-123")
    page.get_by_role("button", name="Sign in").click()
    page.get_by_test_id("who").wait_for()
    page.get_by_role("heading", name="Dashboard").wait_for()
    assert page.url.endswith("/#/")


def test_pages_fit_a_phone(server: str, page: Any) -> None:
    admin = _auth(server)
    spec = {"name": "phone", "mission": "short", "seed": 8, "phases": ["level"], "faults": [{"id": "imu.bias"}]}
    cid = fly_campaign(server, admin, spec)
    rid = httpx.get(f"{server}/api/v1/runs", params={"campaign_id": cid}, headers=admin).json()["items"][0]["id"]
    page.set_viewport_size({"width": 390, "height": 844})
    sign_in(page, server)
    wide: dict[str, int] = {}
    for route in (
        "",
        "campaigns",
        "campaigns/new",
        f"campaigns/{cid}",
        "runs",
        f"runs/{rid}",
        "workers",
        "users",
        "tokens",
        "diagnosers",
    ):
        page.goto(f"{server}/#/{route}")
        page.get_by_role("heading").first.wait_for()
        page.wait_for_timeout(300)  # charts lay out after their data arrives
        width = int(page.evaluate("document.documentElement.scrollWidth"))
        if width > 391:
            wide[route or "dashboard"] = width
        shot(page, f"phone-{(route or 'dashboard').replace('/', '-')}")
    assert not wide, f"pages wider than the 390 px phone: {wide}"
