"""Secrets, sign-in throttling, token revocation, security headers, CORS, body limits, bounded inputs,
ingest into the claimed run only, the audit log, and WebSockets closed when their credentials go."""

import json
import os
import stat
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import jwt
import pytest
from spec_bounds import BAD_NUMBERS, all_paths, field_name, spec_with
from starlette.websockets import WebSocketDisconnect
from support.services import ADMIN_PASSWORD, SMALL_SPEC, configure, fake_columns, forget_login_failures, login

from backend.core.config import Settings

ROOT = Path(__file__).resolve().parents[2]


def _user(client: Any, admin: dict[str, str], name: str, role: str = "operator") -> int:
    r = client.post("/api/v1/users", json={"username": name, "password": "password-123", "role": role}, headers=admin)
    assert r.status_code == 201, r.text
    return int(r.json()["id"])


# --------------------------------------------------------------------------------------- secrets


def test_embedded_secrets_are_generated_once_and_kept_private(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    for name in ("UAVSIM_SECRET_KEY", "UAVSIM_WORKER_TOKEN", "UAVSIM_ENVIRONMENT"):
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setenv("UAVSIM_DATA_DIR", str(tmp_path))
    # several processes starting at once (the API and its workers) agree on one pair of secrets
    code = "from backend.core.config import Settings; s = Settings(_env_file=None); print(s.SECRET_KEY, s.WORKER_TOKEN)"
    procs = [
        subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True, cwd=ROOT, env=os.environ)
        for _ in range(4)
    ]
    outs = {p.communicate(timeout=60)[0].strip() for p in procs}
    assert len(outs) == 1
    key, token = outs.pop().split()
    assert len(key) >= 32 and len(token) >= 32 and key != token
    assert "change-me" not in (key, token)
    path = tmp_path / "secrets.json"
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    assert json.loads(path.read_text()) == {"SECRET_KEY": key, "WORKER_TOKEN": token}
    s = Settings(_env_file=None)  # type: ignore[call-arg]
    assert (key, token) == (s.SECRET_KEY, s.WORKER_TOKEN)
    monkeypatch.setenv("UAVSIM_SECRET_KEY", "change-me")  # the old default is a placeholder, not a secret
    assert key == Settings(_env_file=None).SECRET_KEY  # type: ignore[call-arg]


@pytest.mark.parametrize(
    "env, needle",
    [
        ({"SECRET_KEY": "change-me"}, "UAVSIM_SECRET_KEY must be set to a real secret"),
        ({"SECRET_KEY": "generate-with-openssl-rand-hex-32"}, "UAVSIM_SECRET_KEY must be set to a real secret"),
        ({"SECRET_KEY": "k" * 31}, "UAVSIM_SECRET_KEY must be at least 32 bytes"),
        ({"WORKER_TOKEN": "generate-with-openssl-rand-hex-32"}, "UAVSIM_WORKER_TOKEN must be set to a real secret"),
        ({"WORKER_TOKEN": "w"}, "UAVSIM_WORKER_TOKEN must be at least 32 bytes"),
        ({"ADMIN_PASSWORD": "change-this-admin-password"}, "UAVSIM_ADMIN_PASSWORD must not be a placeholder"),
        (
            {"DATABASE_URL": "postgresql+psycopg://uavsim:change-this-db-password@db/uavsim"},
            "placeholder password",
        ),
    ],
)
def test_production_refuses_placeholders_and_short_keys(
    monkeypatch: pytest.MonkeyPatch, env: dict[str, str], needle: str
) -> None:
    good = {"ENVIRONMENT": "production", "SECRET_KEY": "s" * 40, "WORKER_TOKEN": "t" * 40}
    for k, v in {**good, **env}.items():
        monkeypatch.setenv(f"UAVSIM_{k}", v)
    with pytest.raises(ValueError, match=needle):
        Settings(_env_file=None)  # type: ignore[call-arg]


# --------------------------------------------------------------------------------------- tokens


def test_jwt_names_the_user_id_and_token_version(client: Any, admin: dict[str, str]) -> None:
    uid = _user(client, admin, "claims-user")
    token = login(client, "claims-user", "password-123")["Authorization"][7:]
    claims = jwt.decode(token, options={"verify_signature": False})
    from backend.auth.models import User
    from backend.core.db import session_scope

    with session_scope() as s:
        version = s.get(User, uid).token_version  # type: ignore[union-attr]
    assert claims["sub"] == str(uid) and claims["ver"] == version and claims["typ"] == "access"
    assert "claims-user" not in json.dumps(claims)


def test_password_change_revokes_every_jwt(client: Any, admin: dict[str, str]) -> None:
    uid = _user(client, admin, "pw-user")
    old = login(client, "pw-user", "password-123")
    also_old = login(client, "pw-user", "password-123")
    assert client.get("/api/v1/auth/me", headers=old).status_code == 200
    r = client.patch(f"/api/v1/users/{uid}", json={"password": "new-password-456"}, headers=admin)
    assert r.status_code == 200
    for h in (old, also_old):
        r = client.get("/api/v1/auth/me", headers=h)
        assert r.status_code == 401 and r.json()["field"] == "authorization"
    fresh = login(client, "pw-user", "new-password-456")
    assert client.get("/api/v1/auth/me", headers=fresh).json()["id"] == uid
    assert (
        client.post("/api/v1/auth/token", data={"username": "pw-user", "password": "password-123"}).status_code == 401
    )


def test_deactivation_revokes_tokens_for_good(client: Any, admin: dict[str, str]) -> None:
    uid = _user(client, admin, "deact-user")
    h = login(client, "deact-user", "password-123")
    api = client.post("/api/v1/auth/tokens", json={"name": "ci"}, headers=h).json()["token"]
    assert client.patch(f"/api/v1/users/{uid}", json={"is_active": False}, headers=admin).status_code == 200
    assert client.get("/api/v1/auth/me", headers=h).status_code == 401
    assert client.get("/api/v1/auth/me", headers={"Authorization": f"Bearer {api}"}).status_code == 401
    assert (
        client.post("/api/v1/auth/token", data={"username": "deact-user", "password": "password-123"}).status_code
        == 401
    )
    assert client.patch(f"/api/v1/users/{uid}", json={"is_active": True}, headers=admin).status_code == 200
    assert client.get("/api/v1/auth/me", headers=h).status_code == 401  # the old JWT stays revoked
    assert client.get("/api/v1/auth/me", headers={"Authorization": f"Bearer {api}"}).status_code == 200


def test_user_delete_and_a_recreated_name_inherits_nothing(client: Any, admin: dict[str, str]) -> None:
    uid = _user(client, admin, "ghost")
    h = login(client, "ghost", "password-123")
    cid = client.post("/api/v1/campaigns", json=SMALL_SPEC, headers=h).json()["id"]
    assert client.delete(f"/api/v1/users/{uid}", headers=h).status_code == 403  # operators cannot
    assert client.delete(f"/api/v1/users/{uid}", headers=admin).status_code == 204
    assert client.delete(f"/api/v1/users/{uid}", headers=admin).status_code == 404
    me = client.get("/api/v1/auth/me", headers=admin).json()
    r = client.delete(f"/api/v1/users/{me['id']}", headers=admin)
    assert r.status_code == 409 and "themselves" in r.json()["message"]
    assert client.get(f"/api/v1/campaigns/{cid}", headers=admin).status_code == 200  # the campaign stays
    _user(client, admin, "ghost")  # (SQLite may even hand out the same id again)
    assert client.get("/api/v1/auth/me", headers=h).status_code == 401  # same name, not the same user


# --------------------------------------------------------------------------------------- sign-in throttling


@pytest.fixture
def throttled_client(db_url: str, monkeypatch: pytest.MonkeyPatch, dispatched: Any) -> Any:
    from fastapi.testclient import TestClient

    configure(monkeypatch, db_url, LOGIN_MAX_FAILURES_PER_USER="3", LOGIN_MAX_FAILURES_PER_ADDRESS="6")
    from backend.main import create_app

    with TestClient(create_app()) as c:
        forget_login_failures()
        yield c
    from backend.core.db import reset_caches

    reset_caches()


def _age_failures(seconds: float) -> None:
    """Move every recorded failure `seconds` into the past (instead of waiting in a unit test)."""
    from datetime import timedelta

    from sqlalchemy import select

    from backend.auth.models import LoginFailure
    from backend.core.db import session_scope

    with session_scope() as s:
        for row in s.scalars(select(LoginFailure)):
            row.first_at -= timedelta(seconds=seconds)
            row.last_at -= timedelta(seconds=seconds)


def test_login_backs_off_per_user_without_hashing(throttled_client: Any, monkeypatch: pytest.MonkeyPatch) -> None:
    from backend.core import security

    c = throttled_client
    admin = login(c, "admin", ADMIN_PASSWORD)
    c.post("/api/v1/users", json={"username": "victim", "password": "password-123"}, headers=admin)
    hashes = {"n": 0}
    real = security.verify_password

    def counting(password: str, hashed: str) -> bool:
        hashes["n"] += 1
        return real(password, hashed)

    monkeypatch.setattr(security, "verify_password", counting)
    for _ in range(3):
        r = c.post("/api/v1/auth/token", data={"username": "victim", "password": "guess"})
        assert r.status_code == 401
    assert hashes["n"] == 3
    # now even the right password waits, and no password is hashed while it does
    for pw in ("guess", "password-123"):
        r = c.post("/api/v1/auth/token", data={"username": "Victim", "password": pw})
        assert r.status_code == 429, r.text
        assert r.json()["message"].startswith("too many failed sign-ins")
        assert 1 <= int(r.headers["retry-after"]) <= 2
    assert hashes["n"] == 3
    # another user is not affected
    assert c.post("/api/v1/auth/token", data={"username": "admin", "password": ADMIN_PASSWORD}).status_code == 200
    _age_failures(3)  # the wait is over: one more failure doubles it
    assert c.post("/api/v1/auth/token", data={"username": "victim", "password": "guess"}).status_code == 401
    r = c.post("/api/v1/auth/token", data={"username": "victim", "password": "password-123"})
    assert r.status_code == 429 and 3 <= int(r.headers["retry-after"]) <= 4
    _age_failures(5)
    assert c.post("/api/v1/auth/token", data={"username": "victim", "password": "password-123"}).status_code == 200
    # a success clears the user's count
    assert c.post("/api/v1/auth/token", data={"username": "victim", "password": "guess"}).status_code == 401


def test_login_backs_off_per_address_across_user_names(throttled_client: Any) -> None:
    c = throttled_client
    for i in range(6):  # six names, two failures each at most: under the per-user limit
        assert c.post("/api/v1/auth/token", data={"username": f"nobody{i}", "password": "x"}).status_code == 401
    r = c.post("/api/v1/auth/token", data={"username": "admin", "password": ADMIN_PASSWORD})
    assert r.status_code == 429 and int(r.headers["retry-after"]) >= 1  # from this address, for now
    _age_failures(3)
    assert c.post("/api/v1/auth/token", data={"username": "admin", "password": ADMIN_PASSWORD}).status_code == 200
    # counts older than the window are dropped (the API's periodic sweep), so the table stays small
    from sqlalchemy import func, select

    from backend.auth.models import LoginFailure
    from backend.auth.throttle import forget_stale
    from backend.core.db import session_scope

    _age_failures(901)
    with session_scope() as s:
        assert forget_stale(session=s) == 7  # six names and the address
        assert s.scalar(select(func.count()).select_from(LoginFailure)) == 0


def test_unknown_and_inactive_users_cost_one_hash_like_real_ones(client: Any, monkeypatch: pytest.MonkeyPatch) -> None:
    from backend.core import security

    calls: list[str] = []
    real = security.verify_password
    monkeypatch.setattr(security, "verify_password", lambda p, h: calls.append(h) or real(p, h))
    assert client.post("/api/v1/auth/token", data={"username": "no-such-user", "password": "x" * 9}).status_code == 401
    assert client.post("/api/v1/auth/token", data={"username": "admin", "password": "x" * 9}).status_code == 401
    assert len(calls) == 2 and all(h.startswith("$argon2") for h in calls)  # one argon2 verify each


# --------------------------------------------------------------------------------------- headers, CORS


def test_security_headers(client: Any, admin: dict[str, str]) -> None:
    for url, csp in [
        ("/healthz", "default-src 'none'"),
        ("/api/v1/auth/me", "default-src 'none'"),
        ("/", "frame-ancestors 'self'"),
    ]:
        r = client.get(url, headers=admin)
        assert r.headers["x-content-type-options"] == "nosniff"
        assert r.headers["referrer-policy"] == "no-referrer"
        assert csp in r.headers["content-security-policy"]
        assert "strict-transport-security" not in r.headers
    assert client.get("/api/v1/auth/me").headers["x-frame-options"] == "DENY"  # errors too


@pytest.mark.parametrize("origins", ["*", "https://ui.example"])
def test_cors_never_reflects_any_origin_with_credentials(
    db_url: str, monkeypatch: pytest.MonkeyPatch, dispatched: Any, origins: str
) -> None:
    from fastapi.testclient import TestClient

    configure(monkeypatch, db_url, CORS_ORIGINS=origins, HSTS_MAX_AGE_S="31536000")
    from backend.main import create_app

    with TestClient(create_app()) as c:
        pre = {"Origin": "https://evil.example", "Access-Control-Request-Method": "GET"}
        r = c.options("/api/v1/campaigns", headers=pre)
        got = r.headers.get("access-control-allow-origin")
        assert got != "https://evil.example"
        if origins == "*":
            assert got == "*" and "access-control-allow-credentials" not in r.headers
        r = c.get("/healthz", headers={"Origin": "https://evil.example"})
        assert r.headers.get("access-control-allow-origin") in (None, "*")
        assert r.headers["strict-transport-security"] == "max-age=31536000; includeSubDomains"
        if origins != "*":
            r = c.get("/healthz", headers={"Origin": "https://ui.example"})
            assert r.headers["access-control-allow-origin"] == "https://ui.example"
            assert r.headers["access-control-allow-credentials"] == "true"
    from backend.core.db import reset_caches

    reset_caches()


# --------------------------------------------------------------------------------------- bounded inputs


def test_bodies_are_limited_per_route(client: Any, operator: dict[str, str]) -> None:
    big = {**SMALL_SPEC, "description": "x" * 2_000_000}
    for url in ("/api/v1/campaigns", "/api/v1/campaigns/validate"):
        r = client.post(url, json=big, headers=operator)
        assert r.status_code == 413 and r.json()["field"] == "body", r.text
    r = client.post("/api/v1/auth/tokens", json={"name": "x" * 100_000}, headers=operator)
    assert r.status_code == 413 and "65,536 bytes" in r.json()["message"]

    def chunks() -> Any:  # no Content-Length: counted as it arrives
        yield b'{"name": "'
        for _ in range(40):
            yield b"y" * 50_000
        yield b'"}'

    r = client.post(
        "/api/v1/campaigns/validate", content=chunks(), headers={**operator, "Content-Type": "application/json"}
    )
    assert r.status_code == 413 and r.json()["field"] == "body"
    # a spec within the limit but with a description over its field bound
    r = client.post("/api/v1/campaigns", json={**SMALL_SPEC, "description": "d" * 10_001}, headers=operator)
    assert r.status_code == 422 and r.json()["field"] == "description"


def test_a_billion_run_sweep_is_refused_naming_the_field(client: Any, operator: dict[str, str]) -> None:
    sweep = {f"p{i}": list(range(10)) for i in range(9)}
    spec = {"name": "giant", "phases": ["level"], "faults": [{"id": "imu.bias", "sweep": sweep}]}
    for url in ("/api/v1/campaigns", "/api/v1/campaigns/validate"):
        r = client.post(url, json=spec, headers=operator)
        assert r.status_code == 422, r.text
        assert r.json()["field"] == "faults[0].sweep"
        assert "1,000,000,001 runs, more than the maximum of 10,000" in r.json()["message"]
    assert client.get("/api/v1/campaigns", params={"q": "giant"}, headers=operator).json()["total"] == 0


@pytest.mark.parametrize("bad", ["nan", "inf", "huge"])
def test_non_finite_and_huge_numbers_get_422_naming_the_field(client: Any, operator: dict[str, str], bad: str) -> None:
    wrong = []
    for path in all_paths():
        # the body as a client sends it: NaN / Infinity literals in the JSON text
        body = json.dumps(spec_with(path, BAD_NUMBERS[bad]))
        r = client.post(
            "/api/v1/campaigns/validate", content=body, headers={**operator, "Content-Type": "application/json"}
        )
        if r.status_code != 422 or r.json()["field"] != field_name(path):
            wrong.append(f"{field_name(path)}={bad}: {r.status_code} {r.text[:120]}")
    assert not wrong, "\n".join(wrong)


def test_timeseries_bounds_and_streamed_full_resolution(client: Any, operator: dict[str, str]) -> None:
    from backend.core.db import session_scope
    from backend.runs.models import Run
    from backend.timeseries import service as ts
    from backend.timeseries.plan import to_stored

    cid = client.post("/api/v1/campaigns", json=SMALL_SPEC, headers=operator).json()["id"]
    run_id = client.get("/api/v1/runs", params={"campaign_id": cid}, headers=operator).json()["items"][0]["id"]
    cols = fake_columns(n=30_000)
    cols["alt_m"][5] = float("nan")
    with session_scope() as s:
        ts.store_columns(session=s, run_id=run_id, columns=cols)
        s.get(Run, run_id).n_samples = 30_000  # type: ignore[union-attr]
    url = f"/api/v1/runs/{run_id}/timeseries"
    for q in ("t0=nan", "t0=inf", "t1=-inf", "t0=1e300"):
        r = client.get(f"{url}?{q}", headers=operator)
        assert r.status_code == 422 and r.json()["field"] == q.split("=")[0], (q, r.text)
    r = client.get(url, params={"channels": "alt_m,roll_rad", "t0": 100, "t1": 200}, headers=operator)
    assert r.status_code == 200 and r.headers["content-type"] == "application/json"
    doc = r.json()  # valid JSON (a NaN sample is null)
    cols = to_stored(cols)  # as store_columns stores them (docs/timeseries.md, storage plan)
    t = cols["t_s"]
    sel = (t >= 100) & (t <= 200)
    assert doc["n_total"] == int(sel.sum()) and doc["method"] == "full"
    assert doc["channels"]["roll_rad"]["values"] == cols["roll_rad"][sel].tolist()
    assert doc["channels"]["alt_m"]["t_s"] == t[sel].tolist()
    whole = client.get(url, params={"channels": "alt_m"}, headers=operator).json()
    assert whole["channels"]["alt_m"]["values"][5] is None and len(whole["channels"]["alt_m"]["values"]) == 30_000
    dec = client.get(url, params={"max_points": 500, "method": "minmax"}, headers=operator).json()
    assert set(dec["channels"]) == set(cols) - {"t_s"}
    assert all(len(c["values"]) <= 500 for c in dec["channels"].values())


def test_campaign_list_items_carry_no_description_or_spec(client: Any, operator: dict[str, str]) -> None:
    r = client.post("/api/v1/campaigns", json={**SMALL_SPEC, "description": "long " * 1500}, headers=operator)
    cid = r.json()["id"]
    assert r.json()["description"].startswith("long")
    items = client.get("/api/v1/campaigns", headers=operator).json()["items"]
    item = next(i for i in items if i["id"] == cid)
    assert "description" not in item and "spec" not in item
    detail = client.get(f"/api/v1/campaigns/{cid}", headers=operator).json()
    assert detail["description"].startswith("long") and detail["spec"]["name"] == "small"


# --------------------------------------------------------------------------------------- worker ingest


def test_worker_ingests_only_into_the_run_its_task_claimed(client: Any, operator: dict[str, str]) -> None:
    from datetime import timedelta

    from backend.core.db import session_scope, utcnow
    from backend.runs.models import Run

    cid = client.post("/api/v1/campaigns", json=SMALL_SPEC, headers=operator).json()["id"]
    runs = client.get("/api/v1/runs", params={"campaign_id": cid}, headers=operator).json()["items"]
    rid, other = runs[0]["id"], runs[1]["id"]
    w = {"Authorization": "Bearer test-worker-token"}
    url = f"/api/v1/ingest/runs/{rid}/live"
    frame = [{"type": "start", "run_id": rid, "sent_at": 0.0}]  # a valid live message (their contract: live/schemas)
    r = client.post(url, json=frame, headers={**w, "X-Uavsim-Task": "task-a"})
    assert r.status_code == 409 and r.json()["field"] == "run_id"  # pending: nobody claimed it
    with session_scope() as s:
        run = s.get(Run, rid)
        assert run is not None
        run.status, run.task_id = "running", "task-a"
    assert client.post(url, json=frame, headers={**w, "X-Uavsim-Task": "task-a"}).status_code == 204
    assert client.post(url, json=frame, headers=w).status_code == 409  # no claim shown
    assert client.post(url, json=frame, headers={**w, "X-Uavsim-Task": "task-b"}).status_code == 409
    r = client.post(f"/api/v1/ingest/runs/{other}/live", json=frame, headers={**w, "X-Uavsim-Task": "task-a"})
    assert r.status_code == 409  # not the run this task claimed
    r = client.post(url, json={"x": 1}, headers={**w, "X-Uavsim-Task": "task-a"})
    assert r.status_code == 422 and r.json()["field"] == "body"
    r = client.post(url, json=frame * 1001, headers={**w, "X-Uavsim-Task": "task-a"})
    assert r.status_code == 422 and "at most 1000" in r.json()["message"]
    r = client.post(url, content=b"[" + b" " * 1_100_000 + b"]", headers={**w, "X-Uavsim-Task": "task-a"})
    assert r.status_code == 413
    with session_scope() as s:
        run = s.get(Run, rid)
        assert run is not None
        run.status, run.finished_at = "completed", utcnow()
    assert client.post(url, json=frame, headers={**w, "X-Uavsim-Task": "task-a"}).status_code == 204  # closing
    with session_scope() as s:
        run = s.get(Run, rid)
        assert run is not None
        run.finished_at = utcnow() - timedelta(minutes=5)
    r = client.post(url, json=frame, headers={**w, "X-Uavsim-Task": "task-a"})
    assert r.status_code == 409 and "completed, not running" in r.json()["message"]


# --------------------------------------------------------------------------------------- audit log


def test_audit_log_records_who_did_what_and_exports_it(client: Any, admin: dict[str, str]) -> None:
    uid = _user(client, admin, "auditee")
    op = login(client, "auditee", "password-123")
    client.post("/api/v1/auth/token", data={"username": "auditee", "password": "wrong-one"})
    cid = client.post("/api/v1/campaigns", json=SMALL_SPEC, headers=op).json()["id"]
    assert client.post(f"/api/v1/campaigns/{cid}/start", headers=op).status_code == 200
    assert client.post(f"/api/v1/campaigns/{cid}/cancel", json={"reason": "audit test"}, headers=op).status_code == 200
    clone = client.post(f"/api/v1/campaigns/{cid}/clone", headers=op).json()["id"]
    assert client.delete(f"/api/v1/campaigns/{clone}", headers=op).status_code == 204
    tok = client.post("/api/v1/auth/tokens", json={"name": "ci"}, headers=op).json()
    client.delete(f"/api/v1/auth/tokens/{tok['id']}", headers=op)
    client.patch(f"/api/v1/users/{uid}", json={"role": "viewer", "password": "another-pass-1"}, headers=admin)
    assert client.get("/api/v1/audit", headers=op).status_code == 401  # signed out by the new password
    assert client.get("/api/v1/audit", headers=login(client, "auditee", "another-pass-1")).status_code == 403
    page = client.get("/api/v1/audit", params={"limit": 1000}, headers=admin).json()
    got = [(e["action"], e["actor"], e["target_type"], e["target_id"]) for e in reversed(page["items"])]
    expected = [
        ("user.create", "admin", "user", uid),
        ("auth.login", "auditee", "", None),
        ("auth.login_failed", "auditee", "", None),
        ("campaign.create", "auditee", "campaign", cid),
        ("campaign.start", "auditee", "campaign", cid),
        ("campaign.cancel", "auditee", "campaign", cid),
        ("campaign.clone", "auditee", "campaign", clone),
        ("campaign.delete", "auditee", "campaign", clone),
        ("token.create", "auditee", "api_token", tok["id"]),
        ("token.revoke", "auditee", "api_token", tok["id"]),
        ("user.update", "admin", "user", uid),
        ("auth.login", "auditee", "", None),
    ]
    it = iter(got)
    assert all(e in it for e in expected), got  # in this order (other tests' events may sit between)
    upd = next(e for e in page["items"] if e["action"] == "user.update" and e["target_id"] == uid)
    assert upd["detail"]["role"] == ["operator", "viewer"] and upd["detail"]["password"] == "changed"
    assert "another-pass-1" not in json.dumps(page)
    only = client.get("/api/v1/audit", params={"action": "campaign", "actor": "auditee"}, headers=admin).json()
    assert {e["action"] for e in only["items"]} == {
        f"campaign.{a}" for a in ("create", "start", "cancel", "clone", "delete")
    }
    r = client.get("/api/v1/audit", params={"action": "DROP TABLE"}, headers=admin)
    assert r.status_code == 422 and r.json()["field"] == "action"
    csv_text = client.get("/api/v1/audit/export", params={"format": "csv", "actor": "auditee"}, headers=admin).text
    lines = csv_text.strip().splitlines()
    assert lines[0].startswith("id,at,actor_id,actor,actor_role,action") and len(lines) == 1 + only["total"] + 5
    jl = client.get("/api/v1/audit/export", params={"format": "jsonl", "action": "campaign.start"}, headers=admin)
    recs = [json.loads(x) for x in jl.text.strip().splitlines()]
    assert jl.headers["content-type"].startswith("application/x-ndjson")
    assert any(r["target_id"] == cid and r["actor"] == "auditee" for r in recs)


# --------------------------------------------------------------------------------------- WebSockets


@pytest.mark.parametrize("how", ["deactivate", "password", "revoke api token"])
def test_open_live_stream_is_closed_when_its_credentials_go(
    client: Any, admin: dict[str, str], monkeypatch: pytest.MonkeyPatch, how: str
) -> None:
    from backend.live import views as live_views

    monkeypatch.setattr(live_views, "AUTH_RECHECK_S", 0.2)
    uid = _user(client, admin, f"watcher-{how.replace(' ', '-')}", role="viewer")
    h = login(client, f"watcher-{how.replace(' ', '-')}", "password-123")
    token = h["Authorization"][7:]
    if how == "revoke api token":
        tok = client.post("/api/v1/auth/tokens", json={"name": "ws"}, headers=h).json()
        token = tok["token"]
    cid = client.post("/api/v1/campaigns", json=SMALL_SPEC, headers=admin).json()["id"]
    rid = client.get("/api/v1/runs", params={"campaign_id": cid}, headers=admin).json()["items"][0]["id"]
    with client.websocket_connect(f"/api/v1/ws/runs/{rid}?token={token}") as ws:
        assert ws.receive_json()["type"] == "hello"
        time.sleep(0.5)  # still open while the credentials are good
        if how == "deactivate":
            client.patch(f"/api/v1/users/{uid}", json={"is_active": False}, headers=admin)
        elif how == "password":
            client.patch(f"/api/v1/users/{uid}", json={"password": "changed-pass-9"}, headers=admin)
        else:
            client.delete(f"/api/v1/auth/tokens/{tok['id']}", headers=h)
        with pytest.raises(WebSocketDisconnect) as ei:
            ws.receive_json()
        assert ei.value.code == 1008 and "revoked or user deactivated" in ei.value.reason
