"""Authorization matrix: every operation of the OpenAPI document x every kind of caller.

The operations come from the live OpenAPI document, so a new route without a rule in RULES fails this test.
For each caller the route must refuse (401 without a valid user credential, 403 below the required role) or
let it through (any other status: 404 for the ids used here, 422, 409...).
"""

from datetime import timedelta
from typing import Any

import jwt
import pytest
from support.services import SMALL_SPEC

from backend.core.db import utcnow
from backend.core.security import ALGORITHM

# who may call what: public, viewer < operator < admin (by rank), worker (the worker token only)
RULES: dict[tuple[str, str], str] = {
    ("POST", "/api/v1/auth/token"): "public",
    ("GET", "/healthz"): "public",
    ("GET", "/readyz"): "public",
    ("GET", "/api/v1/auth/me"): "viewer",
    ("GET", "/api/v1/auth/tokens"): "viewer",
    ("POST", "/api/v1/auth/tokens"): "viewer",
    ("POST", "/api/v1/auth/download-token"): "viewer",
    ("DELETE", "/api/v1/auth/tokens/{token_id}"): "viewer",
    ("GET", "/api/v1/users"): "admin",
    ("POST", "/api/v1/users"): "admin",
    ("PATCH", "/api/v1/users/{user_id}"): "admin",
    ("DELETE", "/api/v1/users/{user_id}"): "admin",
    ("GET", "/api/v1/faults"): "viewer",
    ("GET", "/api/v1/faults/{fault_id}"): "viewer",
    ("GET", "/api/v1/aircraft"): "viewer",
    ("GET", "/api/v1/missions"): "viewer",
    ("GET", "/api/v1/missions/{mission_id}"): "viewer",
    ("POST", "/api/v1/campaigns"): "operator",
    ("GET", "/api/v1/campaigns"): "viewer",
    ("POST", "/api/v1/campaigns/validate"): "viewer",
    ("GET", "/api/v1/campaigns/{campaign_id}"): "viewer",
    ("DELETE", "/api/v1/campaigns/{campaign_id}"): "operator",
    ("POST", "/api/v1/campaigns/{campaign_id}/start"): "operator",
    ("POST", "/api/v1/campaigns/{campaign_id}/cancel"): "operator",
    ("POST", "/api/v1/campaigns/{campaign_id}/clone"): "operator",
    ("GET", "/api/v1/campaigns/{campaign_id}/report"): "viewer",
    ("GET", "/api/v1/campaigns/{campaign_id}/diagnosis"): "viewer",
    ("GET", "/api/v1/campaigns/{campaign_id}/export"): "viewer",
    ("GET", "/api/v1/campaigns/{campaign_id}/dataset"): "viewer",
    ("GET", "/api/v1/runs"): "viewer",
    ("GET", "/api/v1/runs/{run_id}"): "viewer",
    ("GET", "/api/v1/runs/{run_id}/tlog"): "viewer",
    ("GET", "/api/v1/runs/{run_id}/timeseries"): "viewer",
    ("GET", "/api/v1/runs/{run_id}/timeseries/packed"): "viewer",
    ("GET", "/api/v1/runs/{run_id}/report"): "viewer",
    ("GET", "/api/v1/runs/{run_id}/diagnosis"): "viewer",
    ("GET", "/api/v1/runs/{run_id}/export"): "viewer",
    ("POST", "/api/v1/flights"): "operator",
    ("GET", "/api/v1/flights"): "viewer",
    ("GET", "/api/v1/flights/{flight_id}"): "viewer",
    ("GET", "/api/v1/flights/{flight_id}/timeseries"): "viewer",
    ("GET", "/api/v1/flights/{flight_id}/compare"): "viewer",
    ("GET", "/api/v1/flights/{flight_id}/compare/report"): "viewer",
    ("DELETE", "/api/v1/flights/{flight_id}"): "operator",
    ("GET", "/api/v1/workers"): "viewer",
    ("GET", "/api/v1/diagnosers"): "viewer",
    ("POST", "/api/v1/diagnosers"): "operator",
    ("POST", "/api/v1/diagnosers/upload"): "operator",
    ("GET", "/api/v1/diagnosers/{diagnoser_id}"): "viewer",
    ("GET", "/api/v1/diagnosers/{diagnoser_id}/file"): "viewer",
    ("POST", "/api/v1/diagnosers/{diagnoser_id}/evaluate"): "operator",
    ("POST", "/api/v1/diagnosers/{diagnoser_id}/default"): "operator",
    ("DELETE", "/api/v1/diagnosers/{diagnoser_id}"): "operator",
    ("POST", "/api/v1/ingest/runs/{run_id}/live"): "worker",
    ("GET", "/api/v1/viewer"): "viewer",
    ("POST", "/api/v1/viewer/runs/{run_id}"): "viewer",
    ("GET", "/api/v1/viewer/3d/{path}"): "viewer",
    ("GET", "/api/v1/viewer/views/{view_id}"): "viewer",
    ("PUT", "/api/v1/viewer/views/{view_id}/cursor"): "viewer",
    ("GET", "/api/v1/map/config"): "viewer",
    ("GET", "/api/v1/map/tiles/{z}/{x}/{y}"): "viewer",
    ("GET", "/api/v1/audit"): "admin",
    ("GET", "/api/v1/audit/export"): "admin",
}
RANK = {"viewer": 0, "operator": 1, "admin": 2}
# path parameters: ids that exist nowhere (nothing is changed by an allowed call), names that are valid
PATH_VALUES = {
    "fault_id": "gps.spoofing",
    "mission_id": "short",
    "path": "index.html",
    "view_id": "0123456789abcdef0123",  # well formed, nobody's
}
MISSING_ID = "999999"
BODIES: dict[tuple[str, str], Any] = {
    ("POST", "/api/v1/campaigns"): SMALL_SPEC,
    ("POST", "/api/v1/campaigns/validate"): SMALL_SPEC,
    ("POST", "/api/v1/auth/tokens"): {"name": "matrix"},
    ("POST", "/api/v1/auth/download-token"): {"path": "/api/v1/runs/999999/report"},
    ("POST", "/api/v1/users"): {"username": "matrix-user", "password": "password-123"},
    ("PATCH", "/api/v1/users/{user_id}"): {"full_name": "x"},
    ("POST", "/api/v1/ingest/runs/{run_id}/live"): [],
    ("POST", "/api/v1/diagnosers"): {"name": "matrix", "campaign_ids": [999999]},
    ("POST", "/api/v1/diagnosers/{diagnoser_id}/evaluate"): {"campaign_id": 999999},
    ("PUT", "/api/v1/viewer/views/{view_id}/cursor"): {"t_s": 1.0},
}


def _operations(client: Any) -> list[tuple[str, str]]:
    doc = client.get("/openapi.json").json()
    return [
        (m.upper(), p) for p, ops in doc["paths"].items() for m in ops if m in ("get", "post", "patch", "delete", "put")
    ]


def _url(path: str) -> str:
    out = path
    for name, value in PATH_VALUES.items():
        out = out.replace("{" + name + "}", value)
    while "{" in out:
        a, b = out.index("{"), out.index("}")
        out = out[:a] + MISSING_ID + out[b + 1 :]
    return out


def _jwt(claims: dict[str, Any], key: str) -> str:
    now = utcnow()
    return jwt.encode({"iat": now, "exp": now + timedelta(minutes=5), **claims}, key, algorithm=ALGORITHM)


@pytest.fixture
def callers(client: Any, admin: dict[str, str], operator: dict[str, str], viewer: dict[str, str]) -> dict[str, Any]:
    """name -> (headers, role or None for 'no valid user', is_worker)."""
    key = "test-secret-key-that-is-long-enough-0123"  # what support.services.configure sets
    me = client.get("/api/v1/auth/me", headers=viewer).json()
    tok = client.post("/api/v1/auth/tokens", json={"name": "revoked"}, headers=viewer).json()
    assert client.delete(f"/api/v1/auth/tokens/{tok['id']}", headers=viewer).status_code == 204
    # a deactivated user's still-unexpired JWT
    r = client.post(
        "/api/v1/users", json={"username": "gone-user", "password": "password-123", "role": "admin"}, headers=admin
    )
    gone = r.json()
    from support.services import login

    gone_h = login(client, "gone-user", "password-123")
    assert client.patch(f"/api/v1/users/{gone['id']}", json={"is_active": False}, headers=admin).status_code == 200
    bearer = lambda t: {"Authorization": f"Bearer {t}"}  # noqa: E731
    return {
        "anonymous": ({}, None, False),
        "garbage": (bearer("nonsense"), None, False),
        "unknown api token": (bearer("uvs_" + "x" * 43), None, False),
        "revoked api token": (bearer(tok["token"]), None, False),
        "forged with the example key": (
            bearer(_jwt({"sub": "1", "ver": 0, "typ": "access"}, "generate-with-openssl-rand-hex-32")),
            None,
            False,
        ),
        "expired": (
            bearer(
                _jwt({"sub": str(me["id"]), "ver": 0, "typ": "access", "exp": utcnow() - timedelta(minutes=1)}, key)
            ),
            None,
            False,
        ),
        "username subject (old format)": (bearer(_jwt({"sub": "admin", "typ": "access"}, key)), None, False),
        "wrong token version": (bearer(_jwt({"sub": "1", "ver": 7, "typ": "access"}, key)), None, False),
        "3D-view cookie token as bearer": (bearer(_jwt({"sub": "1", "ver": 0, "typ": "viewer"}, key)), None, False),
        "download token as bearer": (
            bearer(_jwt({"sub": "1", "ver": 0, "typ": "download", "scope": "/api/v1/runs/999999/report"}, key)),
            None,
            False,
        ),
        "deactivated admin": (gone_h, None, False),
        "worker token": (bearer("test-worker-token"), None, True),
        "viewer": (viewer, "viewer", False),
        "operator": (operator, "operator", False),
        "admin": (admin, "admin", False),
    }


def _expected(rule: str, role: str | None, is_worker: bool) -> int | None:
    """401/403 when the caller must be refused, None when it must get through."""
    if rule == "public":
        return None
    if rule == "worker":
        return None if is_worker else 401
    if role is None:
        return 401
    return None if RANK[role] >= RANK[rule] else 403


def test_every_route_has_a_rule_and_every_caller_gets_what_it_should(client: Any, callers: dict[str, Any]) -> None:
    ops = _operations(client)
    missing = [f"{m} {p}" for m, p in ops if (m, p) not in RULES]
    assert not missing, f"routes without an authorization rule in RULES: {missing}"
    assert len(ops) >= 35
    wrong: list[str] = []
    for method, path in ops:
        rule = RULES[(method, path)]
        for name, (headers, role, is_worker) in callers.items():
            body = BODIES.get((method, path))
            kw: dict[str, Any] = {"headers": headers}
            if body is not None:
                kw["json"] = body
            elif method in ("POST", "PATCH"):
                kw["json"] = {}
            r = client.request(method, _url(path), **kw)
            want = _expected(rule, role, is_worker)
            got = r.status_code
            if want is None and got in (401, 403):
                wrong.append(f"{method} {path} as {name}: refused {got} ({r.text[:80]})")
            elif want is not None and got != want:
                wrong.append(f"{method} {path} as {name}: expected {want}, got {got}")
            assert got < 500, f"{method} {path} as {name}: {got} {r.text[:200]}"
    assert not wrong, "\n".join(wrong)


def test_refusals_name_the_authorization_field(client: Any, viewer: dict[str, str]) -> None:
    r = client.get("/api/v1/users", headers=viewer)
    assert r.status_code == 403 and r.json()["field"] == "authorization" and "admin" in r.json()["message"]
    r = client.get("/api/v1/users")
    assert r.status_code == 401 and r.headers["www-authenticate"] == "Bearer"
