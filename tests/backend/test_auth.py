"""Auth: password flow, JWT, API tokens, roles, worker token."""

from typing import Any

from support.services import SMALL_SPEC


def test_login_and_me(client: Any, admin: dict[str, str]) -> None:
    me = client.get("/api/v1/auth/me", headers=admin).json()
    assert me["username"] == "admin" and me["role"] == "admin"
    r = client.post("/api/v1/auth/token", data={"username": "admin", "password": "wrong"})
    assert r.status_code == 401
    r = client.post("/api/v1/auth/token", data={"username": "admin"})
    assert r.status_code == 422 and r.json()["field"] == "password"


def test_unauthenticated_and_bad_tokens(client: Any) -> None:
    for h in ({}, {"Authorization": "Bearer nonsense"}, {"Authorization": "Bearer uvs_nonsense"}):
        r = client.get("/api/v1/campaigns", headers=h)
        assert r.status_code == 401 and r.json()["field"] == "authorization"


def test_viewer_cannot_change_anything(client: Any, viewer: dict[str, str], operator: dict[str, str]) -> None:
    assert client.get("/api/v1/campaigns", headers=viewer).status_code == 200
    assert client.post("/api/v1/campaigns", json=SMALL_SPEC, headers=viewer).status_code == 403
    cid = client.post("/api/v1/campaigns", json=SMALL_SPEC, headers=operator).json()["id"]
    for method, url in [
        ("post", f"/api/v1/campaigns/{cid}/start"),
        ("post", f"/api/v1/campaigns/{cid}/cancel"),
        ("post", f"/api/v1/campaigns/{cid}/clone"),
        ("delete", f"/api/v1/campaigns/{cid}"),
        ("get", "/api/v1/users"),
        ("post", "/api/v1/users"),
    ]:
        r = getattr(client, method)(url, headers=viewer)
        assert r.status_code == 403, (method, url, r.text)
    assert client.get("/api/v1/users", headers=operator).status_code == 403
    assert client.delete(f"/api/v1/campaigns/{cid}", headers=operator).status_code == 204


def test_api_tokens(client: Any, operator: dict[str, str]) -> None:
    r = client.post("/api/v1/auth/tokens", json={"name": "ci"}, headers=operator)
    assert r.status_code == 201
    tok = r.json()
    assert tok["token"].startswith("uvs_")
    h = {"Authorization": f"Bearer {tok['token']}"}
    assert client.get("/api/v1/auth/me", headers=h).json()["role"] == "operator"
    assert client.post("/api/v1/campaigns", json=SMALL_SPEC, headers=h).status_code == 201
    listed = client.get("/api/v1/auth/tokens", headers=operator).json()
    assert tok["id"] in [t["id"] for t in listed] and all(t["token"] is None for t in listed)
    assert client.delete(f"/api/v1/auth/tokens/{tok['id']}", headers=operator).status_code == 204
    assert client.get("/api/v1/auth/me", headers=h).status_code == 401
    r = client.post("/api/v1/auth/tokens", json={"name": ""}, headers=operator)
    assert r.status_code == 422 and r.json()["field"] == "name"


def test_user_admin(client: Any, admin: dict[str, str]) -> None:
    r = client.post("/api/v1/users", json={"username": "bob", "password": "short"}, headers=admin)
    assert r.status_code == 422 and r.json()["field"] == "password"
    r = client.post(
        "/api/v1/users", json={"username": "u-role", "password": "password-1", "role": "god"}, headers=admin
    )
    assert r.status_code == 422 and r.json()["field"] == "role"
    client.post("/api/v1/users", json={"username": "dup-user", "password": "password-1"}, headers=admin)
    r = client.post("/api/v1/users", json={"username": "dup-user", "password": "password-1"}, headers=admin)
    assert r.status_code == 409 and r.json()["field"] == "username"
    uid = next(u["id"] for u in client.get("/api/v1/users", headers=admin).json() if u["username"] == "dup-user")
    r = client.patch(f"/api/v1/users/{uid}", json={"role": "operator"}, headers=admin)
    assert r.json()["role"] == "operator"
    me = client.get("/api/v1/auth/me", headers=admin).json()
    assert client.patch(f"/api/v1/users/{me['id']}", json={"role": "viewer"}, headers=admin).status_code == 409


def test_worker_token_only_for_ingest(client: Any, admin: dict[str, str]) -> None:
    w = {"Authorization": "Bearer test-worker-token"}
    # the messages are a typed contract: a frame missing its fields is refused, naming the first
    r = client.post("/api/v1/ingest/runs/1/live", json=[{"type": "frame", "t_s": 0}], headers=w)
    assert r.status_code == 422 and r.json()["field"].startswith("[0].frame."), r.json()
    # the worker token is not a user credential, and a user token cannot ingest
    assert client.post("/api/v1/ingest/runs/1/live", json=[], headers=admin).status_code == 401
    assert client.get("/api/v1/campaigns", headers=w).status_code == 401
    # (ingest into a run the worker claimed: test_security.py)


def test_production_refuses_default_secrets(monkeypatch: Any) -> None:
    import pytest

    from backend.core.config import Settings

    monkeypatch.setenv("UAVSIM_ENVIRONMENT", "production")
    monkeypatch.delenv("UAVSIM_SECRET_KEY", raising=False)
    with pytest.raises(ValueError, match="UAVSIM_SECRET_KEY"):
        Settings(_env_file=None)  # type: ignore[call-arg]
    monkeypatch.setenv("UAVSIM_SECRET_KEY", "s3cret-real-and-long-enough-0123456789")
    monkeypatch.setenv("UAVSIM_WORKER_TOKEN", "w-real-and-long-enough-0123456789-abcdef")
    assert Settings(_env_file=None).ENVIRONMENT == "production"  # type: ignore[call-arg]
