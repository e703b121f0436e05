"""Every endpoint, including bad input (a 4xx whose message names the field), on SQLite and PostgreSQL."""

import io
import json
from typing import Any

import h5py
import numpy as np
import pyarrow.parquet as pq
import pytest
from scipy.io import loadmat
from support.services import SMALL_SPEC, fake_columns

from backend.core.db import session_scope
from backend.main import create_app
from backend.runs import service as run_service
from backend.runs.models import Run
from backend.timeseries import service as ts
from backend.timeseries import stream
from sim_worker.engine.result import RunResult
from sim_worker.specs.common import Outcome
from sim_worker.specs.results import EndReason, Event, EventKind, Metrics
from sim_worker.specs.run import RunSpec


def _create(client: Any, headers: dict[str, str], spec: dict[str, Any] | None = None, **params: Any) -> dict:
    r = client.post("/api/v1/campaigns", json=spec or SMALL_SPEC, headers=headers, params=params)
    assert r.status_code == 201, r.text
    return r.json()


def _store_fake(run_id: int, outcome: str = "degraded") -> None:
    with session_scope() as s:
        run = s.get(Run, run_id)
        assert run is not None
        events = [
            Event(t_s=1.0, kind=EventKind.phase, name="climb"),
            Event(t_s=9.0, kind=EventKind.mode, name="inertial"),
        ]
        result = RunResult(
            spec=RunSpec.model_validate(run.spec),
            columns=fake_columns(),
            end_reason=EndReason.impact,
            events=events,
        )
        run_service.store_result(session=s, run=run, result=result)
        metrics = Metrics(miss_distance_m=12.5, impact=True, mode_changes=1)
        run_service.set_assessment(run=run, outcome=Outcome(outcome), metrics=metrics)
        run.status = "completed"


def test_openapi_and_ui(client: Any) -> None:
    schema = client.get("/openapi.json").json()
    assert "/api/v1/campaigns" in schema["paths"]
    assert "/api/v1/runs/{run_id}/timeseries" in schema["paths"]
    from backend.main import UI_DIST

    r = client.get("/")
    assert r.status_code == 200
    if (UI_DIST / "index.html").exists():  # the built UI is served at /
        assert r.text == (UI_DIST / "index.html").read_text()
    else:  # no UI build: a page pointing at the API docs
        assert "/docs" in r.text
    assert client.get("/healthz").json() == {"status": "ok"}


def test_reference_data(client: Any, viewer: dict[str, str]) -> None:
    faults = client.get("/api/v1/faults", headers=viewer).json()
    ids = {f["id"] for f in faults}
    assert {"gps.spoofing", "imu.bias", "servo.stuck"} <= ids
    assert client.get("/api/v1/faults/gps.spoofing", headers=viewer).json()["id"] == "gps.spoofing"
    r = client.get("/api/v1/faults/nope", headers=viewer)
    assert r.status_code == 404 and r.json()["field"] == "fault_id"
    assert client.get("/api/v1/aircraft", headers=viewer).json()[0]["id"] == "coyote"
    missions = {m["id"] for m in client.get("/api/v1/missions", headers=viewer).json()}
    assert {"reference", "short"} <= missions
    assert client.get("/api/v1/missions/short", headers=viewer).json()["target_north_m"] == 7000.0
    assert client.get("/api/v1/missions/x", headers=viewer).status_code == 404


@pytest.mark.parametrize(
    ("spec", "field"),
    [
        ({**SMALL_SPEC, "faults": [{"id": "gps.nope"}]}, "faults[0].id"),
        ({**SMALL_SPEC, "repetitions": 0}, "repetitions"),
        ({**SMALL_SPEC, "mission": "moon"}, "mission"),
        ({**SMALL_SPEC, "bogus": 1}, "bogus"),
        ({"mission": "short"}, "name"),
        (
            {**SMALL_SPEC, "faults": [{"id": "servo.damage", "params": {"gain": 7.0}}]},
            "faults[0].params.gain",
        ),
    ],
)
def test_create_campaign_bad_spec_names_field(
    client: Any, operator: dict[str, str], spec: dict[str, Any], field: str
) -> None:
    r = client.post("/api/v1/campaigns", json=spec, headers=operator)
    assert r.status_code == 422, r.text
    body = r.json()
    assert body["field"].startswith(field), body
    assert field in body["detail"]


def test_bad_query_parameters_name_the_field(client: Any, viewer: dict[str, str]) -> None:
    for url, field in [
        ("/api/v1/campaigns?limit=0", "limit"),
        ("/api/v1/campaigns?status=weird", "status"),
        ("/api/v1/runs?phase=orbit", "phase"),
        ("/api/v1/runs?outcome=great", "outcome"),
        ("/api/v1/runs/abc", "run_id"),
        ("/api/v1/runs?campaign_id=x", "campaign_id"),
        # ids beyond what a database integer holds: a 422, not an overflow deep in the driver (found by fuzzing)
        ("/api/v1/runs/99999999999999999999", "run_id"),
        ("/api/v1/campaigns/3000000000", "campaign_id"),
        ("/api/v1/runs?campaign_id=99999999999999999999", "campaign_id"),
        ("/api/v1/campaigns?offset=99999999999999999999", "offset"),
        ("/api/v1/runs/0", "run_id"),
        ("/api/v1/campaigns?q=a%00b", "q"),  # NUL: no database stores it (found by fuzzing)
    ]:
        r = client.get(url, headers=viewer)
        assert r.status_code == 422, (url, r.text)
        assert r.json()["field"] == field, (url, r.json())
    r = client.post("/api/v1/campaigns", content=b"{not json", headers={**viewer, "Content-Type": "application/json"})
    assert r.status_code in (403, 422)
    r = client.post("/api/v1/campaigns?queue=moon", json=SMALL_SPEC, headers=viewer)
    assert r.status_code in (403, 422)


def test_campaign_lifecycle(client: Any, operator: dict[str, str], viewer: dict[str, str], dispatched: Any) -> None:
    c = _create(client, operator)
    assert c["status"] == "draft" and c["n_runs"] == 2 and c["progress"]["pending"] == 2
    cid = c["id"]
    page = client.get("/api/v1/campaigns", params={"q": "small", "limit": 500}, headers=viewer).json()
    assert cid in [x["id"] for x in page["items"]] and page["total"] >= 1
    assert client.get("/api/v1/campaigns", params={"status": "draft"}, headers=viewer).json()["total"] >= 1
    got = client.get(f"/api/v1/campaigns/{cid}", headers=viewer).json()
    assert got["spec"]["mission"] == "short"
    # start: the baseline is queued first; the fault run waits for it
    r = client.post(f"/api/v1/campaigns/{cid}/start", headers=operator)
    assert r.status_code == 200 and r.json()["status"] == "queued"
    assert len(dispatched.sent) == 1 and dispatched.sent[0].queue == "sitl"
    assert client.post(f"/api/v1/campaigns/{cid}/start", headers=operator).status_code == 409
    # cannot delete while queued
    r = client.delete(f"/api/v1/campaigns/{cid}", headers=operator)
    assert r.status_code == 409 and r.json()["field"] == "status"
    runs = client.get("/api/v1/runs", params={"campaign_id": cid}, headers=viewer).json()
    assert runs["total"] == 2
    statuses = sorted(r["status"] for r in runs["items"])
    assert statuses == ["pending", "queued"]
    # cancel revokes and records
    r = client.post(f"/api/v1/campaigns/{cid}/cancel", json={"reason": "test over"}, headers=operator)
    assert r.status_code == 200 and r.json()["status"] == "cancelled"
    assert dispatched.revoked == [dispatched.sent[0].task_id]
    run = client.get(f"/api/v1/runs/{runs['items'][0]['id']}", headers=viewer).json()
    assert run["status"] == "cancelled" and any(e["kind"] == "cancel" for e in run["events"])
    assert client.post(f"/api/v1/campaigns/{cid}/cancel", headers=operator).status_code == 409
    # clone, then delete both
    clone = client.post(f"/api/v1/campaigns/{cid}/clone", headers=operator)
    assert clone.status_code == 201 and clone.json()["cloned_from_id"] == cid and clone.json()["status"] == "draft"
    assert client.delete(f"/api/v1/campaigns/{cid}", headers=operator).status_code == 204
    assert client.get(f"/api/v1/campaigns/{cid}", headers=viewer).status_code == 404
    assert client.delete(f"/api/v1/campaigns/{clone.json()['id']}", headers=operator).status_code == 204


def test_hil_queue_and_start_flag(client: Any, operator: dict[str, str], dispatched: Any) -> None:
    c = _create(client, operator, queue="hil.bench1", start="true")
    assert c["queue"] == "hil.bench1" and c["status"] == "queued"
    assert dispatched.sent[-1].queue == "hil.bench1"
    client.post(f"/api/v1/campaigns/{c['id']}/cancel", headers=operator)


def test_runs_timeseries_report_exports(client: Any, operator: dict[str, str], viewer: dict[str, str]) -> None:
    c = _create(client, operator)
    runs = client.get("/api/v1/runs", params={"campaign_id": c["id"]}, headers=viewer).json()["items"]
    fault_run = next(r for r in runs if not r["is_baseline"])
    base_run = next(r for r in runs if r["is_baseline"])
    _store_fake(base_run["id"], "nominal")
    _store_fake(fault_run["id"], "degraded")
    rid = fault_run["id"]
    # filters
    for params, n in [
        ({"fault_id": "servo.stuck"}, 1),
        ({"fault_id": "baseline"}, 1),
        ({"phase": "level"}, 1),
        ({"outcome": "degraded"}, 1),
        ({"outcome": "lost_control"}, 0),
    ]:
        got = client.get("/api/v1/runs", params={"campaign_id": c["id"], **params}, headers=viewer).json()
        assert got["total"] == n, params
    detail = client.get(f"/api/v1/runs/{rid}", headers=viewer).json()
    assert detail["outcome"] == "degraded" and detail["metrics"]["miss_distance_m"] == 12.5
    assert detail["seed"] == fault_run["seed"] and detail["spec"]["mission"]["name"] == "short"
    assert [e["name"] for e in detail["events"]] == ["climb", "inertial"]
    assert "alt_m" in detail["channels"] and detail["n_samples"] == 1500
    # full resolution
    full = client.get(f"/api/v1/runs/{rid}/timeseries", headers=viewer).json()
    assert full["method"] == "full" and full["n_total"] == 1500
    assert len(full["channels"]["alt_m"]["values"]) == 1500
    # within the storage plan's step for alt_m (docs/timeseries.md)
    np.testing.assert_allclose(full["channels"]["alt_m"]["values"], fake_columns()["alt_m"], rtol=0, atol=5e-5)
    # window + channel selection
    win = client.get(
        f"/api/v1/runs/{rid}/timeseries",
        params={"channels": "alt_m,roll_rad", "t0": 10, "t1": 20},
        headers=viewer,
    ).json()
    assert set(win["channels"]) == {"alt_m", "roll_rad"}
    ts_ = win["channels"]["alt_m"]["t_s"]
    assert ts_[0] >= 10 and ts_[-1] <= 20 and len(ts_) == 501
    # decimated
    for method in ("lttb", "minmax"):
        dec = client.get(
            f"/api/v1/runs/{rid}/timeseries",
            params={"channels": "alt_m", "max_points": 100, "method": method},
            headers=viewer,
        ).json()
        assert dec["method"] == method and len(dec["channels"]["alt_m"]["values"]) <= 100
    # bad time-series input
    for params, field in [
        ({"channels": "nope"}, "channels"),
        ({"max_points": 1}, "max_points"),
        ({"method": "avg"}, "method"),
        ({"t0": 5, "t1": 1}, "t1"),
        ({"t0": "x"}, "t0"),
    ]:
        r = client.get(f"/api/v1/runs/{rid}/timeseries", params=params, headers=viewer)
        assert r.status_code == 422 and r.json()["field"] == field, (params, r.text)
    assert client.get("/api/v1/runs/999999/timeseries", headers=viewer).status_code == 404
    # reports
    rep = client.get(f"/api/v1/runs/{rid}/report", headers=viewer).json()
    assert rep["outcome"] == "degraded" and rep["baseline"]["outcome"] == "nominal"
    crep = client.get(f"/api/v1/campaigns/{c['id']}/report", headers=viewer).json()
    assert crep["matrix"] == {"servo.stuck": {"level": "degraded"}}
    assert crep["cells"]["servo.stuck"]["level"]["figures"]["miss_distance_m"]["max"] == 12.5
    # exports, run and campaign, every format
    for fmt in ("csv", "parquet", "hdf5", "mat"):
        r = client.get(f"/api/v1/runs/{rid}/export", params={"format": fmt}, headers=viewer)
        assert r.status_code == 200, (fmt, r.text)
        _check_export(fmt, r.content, campaign=False)
        r = client.get(f"/api/v1/campaigns/{c['id']}/export", params={"format": fmt}, headers=viewer)
        assert r.status_code == 200, (fmt, r.text)
        _check_export(fmt, r.content, campaign=True)
    r = client.get(f"/api/v1/runs/{rid}/export", params={"format": "xls"}, headers=viewer)
    assert r.status_code == 422 and r.json()["field"] == "format"


def _check_export(fmt: str, data: bytes, *, campaign: bool) -> None:
    n_runs = 2 if campaign else 1
    if fmt == "csv":
        lines = data.decode().splitlines()
        assert lines[0].startswith("run_id,t_s," if campaign else "t_s,alt_m")
        assert len(lines) == 1 + 1500 * n_runs
    elif fmt == "parquet":
        table = pq.read_table(io.BytesIO(data))
        assert table.num_rows == 1500 * n_runs and "alt_m" in table.column_names
    elif fmt == "hdf5":
        with h5py.File(io.BytesIO(data), "r") as f:
            if campaign:
                assert len([k for k in f if k.startswith("run_")]) == n_runs
            else:
                assert f["alt_m"].shape == (1500,)
    else:
        m = loadmat(io.BytesIO(data))
        keys = [k for k in m if k.startswith("run_")] if campaign else ["alt_m"]
        assert len(keys) == n_runs


def test_workers_endpoint(client: Any, viewer: dict[str, str]) -> None:
    from backend.workers import service

    with session_scope() as s:
        service.register(session=s, name="sitl@test", kind="hil", bench="bench7", hostname="h", pid=1, concurrency=1)
    got = {w["name"]: w for w in client.get("/api/v1/workers", headers=viewer).json()}
    w = got["sitl@test"]
    assert w["kind"] == "hil" and w["bench"] == "bench7" and w["queue"] == "hil.bench7" and w["alive"]


def test_validate_endpoint(client: Any, viewer: dict[str, str]) -> None:
    assert client.post("/api/v1/campaigns/validate", json=SMALL_SPEC, headers=viewer).json()["valid"]
    r = client.post("/api/v1/campaigns/validate", json={**SMALL_SPEC, "seed": -1}, headers=viewer)
    assert r.status_code == 422 and r.json()["field"] == "seed"


def test_a_campaign_flies_a_fitted_variant_and_refuses_a_bad_one(client: Any, operator: dict[str, str]) -> None:
    """The variant's scales reach every planned run's spec (what the worker flies); a bad variant is one 422
    naming its field and stores nothing."""
    variant = {"variant": "perturbed-fit", "base": "coyote", "scales": {"pitch_damping": 1.3}}
    for bad, field in (
        ({**variant, "scales": {"pitch_damping": 7.0}}, "variant.scales.pitch_damping"),
        ({**variant, "scales": {"cmq": 1.1}}, "variant.scales.cmq"),
        ({**variant, "base": "cub"}, "variant.base"),
    ):
        before = client.get("/api/v1/campaigns", headers=operator).json()["total"]
        r = client.post("/api/v1/campaigns", json={**SMALL_SPEC, "variant": bad}, headers=operator)
        assert r.status_code == 422 and r.json()["field"] == field, r.text
        assert client.get("/api/v1/campaigns", headers=operator).json()["total"] == before
    r = client.post("/api/v1/campaigns", json={**SMALL_SPEC, "variant": variant}, headers=operator)
    assert r.status_code == 201, r.text
    assert r.json()["spec"]["variant"]["variant"] == "perturbed-fit"
    runs = client.get("/api/v1/runs", params={"campaign_id": r.json()["id"]}, headers=operator).json()["items"]
    assert runs
    for run in runs:
        spec = client.get(f"/api/v1/runs/{run['id']}", headers=operator).json()["spec"]
        assert spec["aircraft_scales"]["pitch_damping"] == 1.3 and spec["aircraft_scales"]["lift_slope"] == 1.0


def test_a_critical_amplitude_search_is_refused_not_ignored(client: Any, operator: dict[str, str]) -> None:
    """The service has no search rounds: a spec with `critical` is a 422 naming the line, nothing is stored."""
    search = {"param": "gain", "lower": 0.0, "upper": 1.0, "tolerance": 0.1}
    faults = [{"id": "servo.stuck"}, {"id": "servo.damage", "critical": search}]
    spec = {**SMALL_SPEC, "name": "critical-refused", "faults": faults}
    for url in ("/api/v1/campaigns/validate", "/api/v1/campaigns"):
        r = client.post(url, json=spec, headers=operator)
        assert r.status_code == 422, r.text
        assert r.json()["field"] == "faults[1].critical" and "uavsim campaign run" in r.json()["message"]
    assert client.get("/api/v1/campaigns", params={"q": "critical-refused"}, headers=operator).json()["total"] == 0
    assert client.post("/api/v1/campaigns/validate", json=SMALL_SPEC, headers=operator).json()["valid"]


def test_bench_campaign_with_a_fault_its_link_cannot_carry_is_refused(client: Any, operator: dict[str, str]) -> None:
    """An ArduPilot JSON bench: an attitude-signal IMU fault is refused (422 naming the fault), the gyro one not."""
    from backend.workers import service

    with session_scope() as s:
        service.register(
            session=s,
            name="ap@test",
            kind="hil",
            bench="apbench",
            hostname="h",
            pid=1,
            concurrency=1,
            link={"protocol": "ardupilot_json", "endpoint": "udp:0.0.0.0:9002"},
        )
    spec = {
        "name": "ap",
        "mission": "short",
        "bench": "apbench",
        "phases": ["level"],
        "faults": [{"id": "servo.damage"}, {"id": "imu.bias"}],
    }
    r = client.post("/api/v1/campaigns", json=spec, headers=operator)
    assert r.status_code == 422 and r.json()["field"] == "faults[1]", r.text
    assert "signal 'attitude'" in r.json()["detail"]
    spec["faults"][1] = {"id": "imu.bias", "params": {"signal": "rate"}}
    assert client.post("/api/v1/campaigns", json=spec, headers=operator).status_code == 201


def test_every_route_declares_its_response() -> None:
    """The generated client is only as typed as the OpenAPI document: no route answers untyped JSON."""
    doc = create_app().openapi()
    files = {
        "application/octet-stream",
        "text/csv",
        "application/vnd.apache.parquet",
        "application/x-hdf5",
        "application/x-ndjson",
        "application/zip",  # a campaign's data set
    }
    images = {"image/png", "image/jpeg", "image/webp"}  # the map's offline tiles
    seen = 0
    for path, ops in doc["paths"].items():
        for method, op in ops.items():
            for code, resp in op["responses"].items():
                if not code.startswith("2"):
                    continue
                for media, body in resp.get("content", {}).items():
                    seen += 1
                    if media != "application/json":
                        relay = {"text/html"} if path.startswith("/api/v1/viewer/3d") else set()  # viser's pages
                        tiles = images if path == "/api/v1/map/tiles/{z}/{x}/{y}" else set()
                        # the validation report: a document to read or print (docs/flights.md §10)
                        report = (
                            {"text/html; charset=utf-8", "application/pdf"}
                            if path == "/api/v1/flights/{flight_id}/compare/report"
                            else set()
                        )
                        allowed = files | {"application/x-matlab-data"} | relay | tiles | report
                        assert media in allowed, (method, path, media)
                        continue
                    schema = body["schema"]
                    typed = "$ref" in schema or (schema.get("type") == "array" and "$ref" in schema["items"])
                    assert typed, (method, path, schema)
    assert seen > 30
    schemas = doc["components"]["schemas"]
    assert {"LiveViewerMessage", "LiveHello", "LiveFrame", "Outcome", "FinalRunStatus"} <= set(schemas)
    assert schemas["Outcome"]["enum"] == ["nominal", "degraded", "mission_failed", "lost_control", "error"]


def test_event_sequence_numbers_come_from_the_run_counter(client: Any, operator: dict[str, str]) -> None:
    """Platform events around a flight and the flight's events (stored twice: a retried attempt) stay
    uniquely numbered and in order."""
    c = _create(client, operator)
    run_id = client.get("/api/v1/runs", params={"campaign_id": c["id"]}, headers=operator).json()["items"][0]["id"]
    with session_scope() as s:
        run_service.add_event(session=s, run_id=run_id, t_s=0.0, kind=EventKind.retry, name="requeued")
    _store_fake(run_id)
    _store_fake(run_id)  # the second attempt replaces the flight's events, not the retry
    with session_scope() as s:
        run_service.add_event(session=s, run_id=run_id, t_s=0.0, kind=EventKind.cancel, name="running")
        events = run_service.events_of(session=s, run_id=run_id)
        seqs = [e.seq for e in events]
        assert len(set(seqs)) == len(seqs)
        assert [(e.kind, e.name) for e in events] == [
            ("retry", "requeued"),
            ("cancel", "running"),
            ("phase", "climb"),
            ("mode", "inertial"),
        ]
        assert s.get(Run, run_id).event_seq == max(seqs) + 1  # type: ignore[union-attr]


def test_64_bit_seeds_travel_as_strings_and_reproduce_their_run(client: Any, operator: dict[str, str]) -> None:
    """A JavaScript number keeps 53 bits: seeds leave the API as decimal strings, exact to the last digit, and a
    run's spec taken from the API validates back into the same spec (docs/api.md, 64-bit integers)."""
    big = 2**63 - 1  # the largest seed a spec accepts, far above 2**53
    c = _create(client, operator, {**SMALL_SPEC, "seed": big})
    assert client.get(f"/api/v1/campaigns/{c['id']}", headers=operator).json()["spec"]["seed"] == str(big)
    runs = client.get("/api/v1/runs", params={"campaign_id": c["id"]}, headers=operator).json()["items"]
    assert all(isinstance(r["seed"], str) and r["seed"].isdigit() for r in runs)
    assert any(int(r["seed"]) > 2**53 for r in runs)  # derived seeds are 64-bit: they would lose digits as numbers
    for r in runs:
        detail = client.get(f"/api/v1/runs/{r['id']}", headers=operator).json()
        assert detail["seed"] == r["seed"] == detail["spec"]["seed"]
        with session_scope() as s:
            stored = s.get(Run, r["id"])
            assert stored is not None
            assert int(r["seed"]) == stored.seed
            assert RunSpec.model_validate(detail["spec"]) == RunSpec.model_validate(stored.spec)


def test_the_campaign_report_carries_the_sensitivity_curves(client: Any, operator: dict[str, str]) -> None:
    """A fault swept over three amplitudes gives one curve per phase in the JSON report: the core's curves
    (docs/reports.md) from the judged runs, amplitudes ascending, shares counted from the stored outcomes."""
    spec = {**SMALL_SPEC, "faults": [{"id": "servo.damage", "sweep": {"gain": [0.9, 0.3, 0.6]}}]}
    c = _create(client, operator, spec)
    runs = client.get("/api/v1/runs", params={"campaign_id": c["id"]}, headers=operator).json()["items"]
    judged = {0.3: "mission_failed", 0.6: "degraded", 0.9: "nominal"}
    for r in runs:
        if r["is_baseline"]:
            continue
        _store_fake(r["id"], judged[float(r["fault"]["sweep"]["gain"])])
    curves = client.get(f"/api/v1/campaigns/{c['id']}/report", headers=operator).json()["curves"]
    assert [(k["fault"], k["param"], k["phase"]) for k in curves] == [("servo.damage", "gain", "level")]
    curve = curves[0]
    assert curve["amplitude"] == [0.3, 0.6, 0.9] and curve["runs"] == [1, 1, 1]
    assert curve["worse_than_nominal"] == [1.0, 1.0, 0.0]
    assert curve["miss_distance_m"] == [12.5, 12.5, 12.5]


def _unpack(a: dict[str, Any]) -> list[float | None]:
    """A `PackedArray`'s values, computed as a client does: `(k * mul) / div`, `k` the running sum of `dk`."""
    if a["dk"] is None:
        return a["v"]
    k = np.cumsum(np.asarray(a["dk"], dtype=np.int64))
    return ((k.astype(np.float64) * a["mul"]) / a["div"]).tolist()


def _bits(v: list[float | None]) -> list[int | None]:
    return [None if x is None else int(np.float64(x).view(np.int64)) for x in v]


def test_runs_timeseries_packed_equals_json(client: Any, operator: dict[str, str], viewer: dict[str, str]) -> None:
    c = _create(client, operator)
    runs = client.get("/api/v1/runs", params={"campaign_id": c["id"]}, headers=viewer).json()["items"]
    fault_run = next(r for r in runs if not r["is_baseline"])
    base_run = next(r for r in runs if r["is_baseline"])
    _store_fake(base_run["id"], "nominal")  # a baseline is stored lossless: no step holds its values
    _store_fake(fault_run["id"], "degraded")
    with session_scope() as s:  # a non-finite sample: that channel goes as it is, null in both forms
        cols = fake_columns()
        cols["airspeed_mps"][7] = np.nan
        ts.store_columns(session=s, run_id=fault_run["id"], columns=cols)
    packed_kinds: set[bool] = set()
    for rid in (fault_run["id"], base_run["id"]):
        for params in [
            {},
            {"channels": "alt_m,roll_rad", "t0": 10.01, "t1": 20},
            {"max_points": 100, "method": "lttb"},
            {"max_points": 100, "method": "minmax"},
            {"max_points": 100, "method": "stride", "channels": "gps_satellites,phase_code,airspeed_mps"},
        ]:
            plain = client.get(f"/api/v1/runs/{rid}/timeseries", params=params, headers=viewer).json()
            r = client.get(f"/api/v1/runs/{rid}/timeseries/packed", params=params, headers=viewer)
            assert r.status_code == 200 and r.headers["content-type"] == "application/json"
            packed = r.json()
            assert {k: v for k, v in packed.items() if k != "channels"} == {
                k: v for k, v in plain.items() if k != "channels"
            }
            assert list(packed["channels"]) == list(plain["channels"]), params
            for name, ch in packed["channels"].items():
                for part in ("t_s", "values"):
                    assert _bits(_unpack(ch[part])) == _bits(plain["channels"][name][part]), (rid, params, name)
                    packed_kinds.add(ch[part]["dk"] is not None)
    assert packed_kinds == {True, False}  # both kinds of array were compared
    one = client.get(f"/api/v1/runs/{fault_run['id']}/timeseries/packed", headers=viewer).json()["channels"]
    assert one["alt_m"]["values"]["div"] == 1e4 and one["roll_rad"]["values"]["div"] == 1e6
    assert one["alt_m"]["t_s"]["div"] == 50.0 and one["airspeed_mps"]["values"]["dk"] is None
    assert None in one["airspeed_mps"]["values"]["v"]
    for params, field in [({"channels": "nope"}, "channels"), ({"max_points": 1}, "max_points")]:
        r = client.get(f"/api/v1/runs/{fault_run['id']}/timeseries/packed", params=params, headers=viewer)
        assert r.status_code == 422 and r.json()["field"] == field, (params, r.text)
    assert client.get("/api/v1/runs/999999/timeseries/packed", headers=viewer).status_code == 404


def test_runs_timeseries_read_in_batches_is_the_same_document(
    client: Any, operator: dict[str, str], viewer: dict[str, str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """The streamed document reads its blobs a byte budget at a time: a budget of one byte (a query per channel)
    gives the same bytes as one query for all; a channel asked twice is sent once."""
    c = _create(client, operator)
    rid = client.get("/api/v1/runs", params={"campaign_id": c["id"]}, headers=viewer).json()["items"][0]["id"]
    _store_fake(rid, "degraded")
    asked = {"channels": "alt_m,roll_rad,alt_m,airspeed_mps", "max_points": 100}
    paths = ("timeseries", "timeseries/packed")
    whole = {path: client.get(f"/api/v1/runs/{rid}/{path}", params=asked, headers=viewer) for path in paths}
    monkeypatch.setattr(stream, "BLOB_BATCH_BYTES", 1)
    for path, first in whole.items():
        again = client.get(f"/api/v1/runs/{rid}/{path}", params=asked, headers=viewer)
        assert first.status_code == again.status_code == 200 and again.content == first.content, path
        assert list(again.json()["channels"]) == ["alt_m", "roll_rad", "airspeed_mps"]
    sizes = {"t_s": 5, "a": 4, "b": 0, "c": 9, "d": 2}
    assert ts.blob_batches(names=["t_s", "a", "x", "b", "c", "d"], sizes=sizes, budget_bytes=9) == [
        ["t_s", "a", "b"],
        ["c"],
        ["d"],
    ]


def test_a_finished_runs_small_series_is_kept_whole_until_the_run_changes(
    client: Any, operator: dict[str, str], viewer: dict[str, str]
) -> None:
    """stream.KEPT_VALUES: a decimated document of a completed run comes from the document cache, byte for byte
    the streamed one; a new attempt's series replace it; a run still flying is never kept."""
    from backend.campaigns.cache import document_cache
    from backend.core.db import utcnow

    c = _create(client, operator)
    rid = client.get("/api/v1/runs", params={"campaign_id": c["id"]}, headers=viewer).json()["items"][0]["id"]

    def store(*, lift_m: float, status: str) -> None:
        with session_scope() as s:
            run = s.get(Run, rid)
            assert run is not None
            cols = fake_columns()
            cols["alt_m"] = cols["alt_m"] + lift_m
            result = RunResult(spec=RunSpec.model_validate(run.spec), columns=cols, end_reason=EndReason.impact)
            run_service.store_result(session=s, run=run, result=result)
            run.status, run.attempt, run.finished_at = status, run.attempt + 1, utcnow()

    params = {"channels": "alt_m,roll_rad", "max_points": 200}
    cache = document_cache()

    def get() -> tuple[bytes, int]:
        hits = cache.hits
        r = client.get(f"/api/v1/runs/{rid}/timeseries", params=params, headers=viewer)
        assert r.status_code == 200, r.text
        return r.content, cache.hits - hits

    store(lift_m=0.0, status="completed")
    first, hit = get()
    again, hit_again = get()
    assert (hit, hit_again) == (0, 1) and again == first
    streamed = b"".join(
        stream.series_body(
            owner="run_id", owner_id=rid, names=["alt_m", "roll_rad"], t0=None, t1=None, max_points=200, method="lttb"
        )
    )
    assert first == streamed

    store(lift_m=100.0, status="completed")  # a new attempt's series
    lifted, hit = get()
    assert hit == 0 and lifted != first
    lifted_alt, first_alt = (np.array(json.loads(doc)["channels"]["alt_m"]["values"]) for doc in (lifted, first))
    np.testing.assert_allclose(lifted_alt - first_alt, 100.0, atol=1e-3)

    store(lift_m=0.0, status="running")
    assert [get()[1] for _ in range(2)] == [0, 0]
