"""The OpenAPI document is true: schemathesis with all its checks (no 5xx, status codes, content types, response
bodies and headers against the document, schema-valid requests accepted, invalid ones refused, ...) finds no
failure, first operation by operation, then statefully (chained calls with ids taken from earlier answers).
Deterministic (derandomised) and bounded, on SQLite and PostgreSQL."""

from collections import Counter
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import schemathesis
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, settings
from hypothesis import given as hyp_given
from schemathesis.specs.openapi.checks import positive_data_acceptance
from support.services import ADMIN_PASSWORD, configure, create_pg_database, drop_pg_database, login

from backend.core.db import get_engine, reset_caches
from backend.core.migrate import upgrade
from backend.main import create_app

EXAMPLES_PER_OPERATION = 10
# The live WebSocket and the workers' ingest (worker token) have their own tests.
EXCLUDED = r"/(ws|ingest)/"
# A 3D view's id is random by design (a capability): chained into the next calls it makes hypothesis draw
# differently when it replays a chain (FlakyStrategyDefinition). The stateless pass covers those routes.
# `/runs/{id}/timeseries/packed` takes the ids and parameters of `/runs/{id}/timeseries`, which the chains
# cover; as a further rule it turned the derandomised chains into a FlakyStrategyDefinition (no response failed
# its check: every step was valid), so it is left to the stateless pass and tests/backend/test_api.py.
EXCLUDED_FROM_CHAINS = r"(/(ws|ingest|viewer)/|/timeseries/packed$)"
# Rules beyond JSON Schema: a campaign spec is checked against the catalog and the mission (fault ids, onset
# inside the flight, ...), an uploaded diagnoser must be a skops file, an uploaded flight a log the importer
# reads (docs/flights.md). A schema-valid request may be refused with 422 naming the field; everywhere else
# schema-valid means accepted.
SEMANTIC = {
    "POST /api/v1/campaigns",
    "POST /api/v1/campaigns/validate",
    "POST /api/v1/diagnosers/upload",
    "POST /api/v1/flights",
}
ACCEPTED = {401, 403, 404, 409, 422}  # besides 2xx, for the operations in SEMANTIC


def _validate(case: Any, response: Any) -> None:
    """All of schemathesis's checks; for SEMANTIC operations a 422 counts as accepting well-formed data."""
    if case.operation.label in SEMANTIC:
        case.validate_response(response, excluded_checks=[positive_data_acceptance])
        generation = case.meta.generation if case.meta is not None else None
        if generation is not None and generation.mode.is_positive:
            assert response.status_code < 300 or response.status_code in ACCEPTED, (
                f"{case.operation.label}: schema-valid request answered {response.status_code}: {response.text[:200]}"
            )
    else:
        case.validate_response(response)


def _failures(exc: BaseException) -> list[str]:
    return [f"{type(e).__name__}: {str(e).splitlines()[0][:200]}" for e in getattr(exc, "exceptions", [exc])]


def test_every_operation_keeps_to_the_document(client: Any, operator: dict[str, str]) -> None:
    spec = {"name": "fuzz", "mission": "short", "faults": [{"id": "imu.bias"}]}
    assert client.post("/api/v1/campaigns", json=spec, headers=operator).status_code == 201  # ids that exist
    schema = schemathesis.openapi.from_asgi("/openapi.json", client.app).exclude(path_regex=EXCLUDED)
    failures: Counter[str] = Counter()
    tested = 0
    for result in schema.get_all_operations():
        op = result.ok()
        tested += 1

        @hyp_given(case=op.as_strategy())
        @settings(
            max_examples=EXAMPLES_PER_OPERATION,
            deadline=None,
            derandomize=True,
            database=None,
            suppress_health_check=list(HealthCheck),
        )
        def check(case: Any) -> None:
            response = case.call(headers=operator, timeout=120)
            try:
                _validate(case, response)
            except Exception as exc:
                for f in _failures(exc):
                    failures[f"{case.operation.label}: {f}"] += 1

        check()
    assert tested >= 25
    assert not failures, failures.most_common(10)
    # the admin can still sign in: fuzzing went through an operator's token
    assert login(client, "admin", ADMIN_PASSWORD)


@pytest.fixture(params=["sqlite", "postgresql"])
def own_client(
    request: pytest.FixtureRequest, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, dispatched: Any
) -> Iterator[Any]:
    """An app on a database of its own: the chains run as admin and may change any user (the admin's own
    password too), which must not reach the other tests' shared database."""
    url = f"sqlite:///{tmp_path}/chain.db" if request.param == "sqlite" else create_pg_database()
    try:
        upgrade(url)
        configure(monkeypatch, url, DATA_DIR=str(tmp_path))
        with TestClient(create_app()) as c:
            yield c
    finally:
        reset_caches()
        get_engine.cache_clear()
        if request.param == "postgresql":
            drop_pg_database(url)


def test_chained_calls_keep_to_the_document(own_client: Any) -> None:
    client = own_client
    admin = login(client, "admin", ADMIN_PASSWORD)
    spec = {"name": "chain", "mission": "short", "faults": [{"id": "imu.bias"}]}
    assert client.post("/api/v1/campaigns", json=spec, headers=admin).status_code == 201
    schema = schemathesis.openapi.from_asgi("/openapi.json", client.app).exclude(path_regex=EXCLUDED_FROM_CHAINS)
    headers = dict(admin)
    calls: Counter[str] = Counter()

    class Chain(schema.as_state_machine()):  # type: ignore[misc]
        def get_call_kwargs(self, case: Any) -> dict[str, Any]:
            return {"headers": headers, "timeout": 120}

        def validate_response(self, response: Any, case: Any, *args: Any, **kwargs: Any) -> None:
            calls[case.operation.label] += 1
            _validate(case, response)

    Chain.run(
        settings=settings(
            max_examples=25,
            stateful_step_count=6,
            deadline=None,
            derandomize=True,
            database=None,
            suppress_health_check=list(HealthCheck),
        )
    )
    # the chains went past the first call: ids from one answer fed the next operations
    print(f"\nstateful: {sum(calls.values())} calls over {len(calls)} operations")
    assert len(calls) >= 10, calls


def test_a_body_that_cannot_be_parsed_is_a_422_naming_it(client: Any, operator: dict[str, str]) -> None:
    headers = {**operator, "Content-Type": "application/json"}
    r = client.post("/api/v1/campaigns/validate", content=b"\xff{not json", headers=headers)
    assert r.status_code == 422 and r.json()["field"] == "body", r.text
