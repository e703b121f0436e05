"""Property-based fuzzing of every REST operation from the OpenAPI schema (schemathesis): bad input of any
shape gets a 4xx, never a 500. Deterministic (derandomised) and bounded, on SQLite and PostgreSQL."""

from typing import Any

import schemathesis
from hypothesis import HealthCheck, given, settings
from support.services import ADMIN_PASSWORD, login

EXAMPLES_PER_OPERATION = 12
SKIP = ("/ws/", "/ingest/")  # WebSocket and worker-token ingest are covered by their own tests


def test_no_operation_answers_a_server_error(client: Any, operator: dict[str, str]) -> None:
    # a campaign with runs, so that ids in paths sometimes exist
    spec = {"name": "fuzz", "mission": "short", "faults": [{"id": "imu.bias"}]}
    r = client.post("/api/v1/campaigns", json=spec, headers=operator)
    assert r.status_code == 201, r.text
    schema = schemathesis.openapi.from_dict(client.get("/openapi.json").json())
    failures: list[str] = []
    tested = 0
    for result in schema.get_all_operations():
        op = result.ok()
        if any(s in op.path for s in SKIP):
            continue
        tested += 1

        @given(case=op.as_strategy())
        @settings(
            max_examples=EXAMPLES_PER_OPERATION,
            deadline=None,
            derandomize=True,
            database=None,
            suppress_health_check=list(HealthCheck),
        )
        def check(case: Any) -> None:
            kw = case.as_transport_kwargs(base_url="")
            headers = {**(kw.get("headers") or {}), **operator}
            data = kw.get("data")
            resp = client.request(
                kw["method"],
                kw["url"],
                params=kw.get("params"),
                headers=headers,
                content=data if isinstance(data, bytes | str) else None,
                json=kw.get("json"),
            )
            if resp.status_code >= 500:
                failures.append(f"{kw['method']} {kw['url']} params={kw.get('params')} -> {resp.status_code}")

        check()
    assert tested >= 25
    assert not failures, failures[:5]
    # the admin can still sign in: fuzzing went through an operator's token
    assert login(client, "admin", ADMIN_PASSWORD)
