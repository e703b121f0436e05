"""Reports and data sets from the service (docs/reports.md, docs/datasets.md): a small campaign flown through
the worker's own code path (claim, pipeline, store) in this process, then its run and campaign reports as
HTML/PDF/CSV and its labelled data set as a streamed zip, read back with pypdf and pyarrow; download tokens;
bad input a 4xx naming the field. SQLite and PostgreSQL."""

import base64
import io
import json
import re
import tempfile
import threading
import time
import uuid
import zipfile
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pyarrow.parquet as pq
import uvicorn
from pypdf import PdfReader
from support.net import free_port
from support.services import login

from backend.main import create_app
from backend.taskqueue.service import execute_run

# two repetitions (two seeds) of a stuck servo and a swept IMU bias on a short mission: 2 baselines + 8 fault
# runs (three amplitudes: the least a sensitivity curve is drawn from)
SPEC: dict[str, Any] = {
    "name": "report-service",
    "mission": {"name": "tiny", "max_duration_s": 8.0},
    "seed": 5,
    "repetitions": 2,
    "faults": [
        {"id": "servo.stuck", "onset_time_s": 3.0},
        {"id": "imu.bias", "channels": ["x"], "onset_time_s": 3.0, "sweep": {"bias_x": [0.5, 3.0, 6.0]}},
    ],
    "execution": {"record_rate_hz": 25},
}
IMG = re.compile(r"<img alt='([^']+)' src='data:image/png;base64,([A-Za-z0-9+/=]+)'>")


def _fly(client: Any, headers: dict[str, str], dispatched: Any, spec: dict[str, Any]) -> dict[str, Any]:
    """Create and start `spec`, then fly every run the API dispatches with the worker's `execute_run`."""
    r = client.post("/api/v1/campaigns", json=spec, params={"start": "true"}, headers=headers)
    assert r.status_code == 201, r.text
    cid = r.json()["id"]
    deadline = time.monotonic() + 600
    while dispatched.sent:
        assert time.monotonic() < deadline, "the campaign did not finish"
        msg = dispatched.sent.pop(0)
        execute_run(run_id=msg.run_id, task_id=msg.task_id, worker_name="report-test")
    c = client.get(f"/api/v1/campaigns/{cid}", headers=headers).json()
    assert c["status"] == "completed", c
    return c


def _serve() -> tuple[uvicorn.Server, str]:
    """The app on a real HTTP server (a thread of this process, the same database)."""
    port = free_port()
    server = uvicorn.Server(uvicorn.Config(create_app(), host="127.0.0.1", port=port, log_level="warning"))
    threading.Thread(target=server.run, daemon=True).start()
    deadline = time.monotonic() + 10
    while not server.started:
        assert time.monotonic() < deadline, "the server did not start"
        time.sleep(0.05)
    return server, f"http://127.0.0.1:{port}"


def _pdf_text(data: bytes) -> tuple[PdfReader, str]:
    reader = PdfReader(io.BytesIO(data))
    return reader, "\n".join(p.extract_text() or "" for p in reader.pages)


def _images(reader: PdfReader) -> int:
    return sum(len(p.images) for p in reader.pages)


def _html_figures(text: str) -> list[str]:
    """The titles of the page's inline figures, each checked to be a real PNG."""
    found = IMG.findall(text)
    for _, data in found:
        assert base64.b64decode(data)[:8] == b"\x89PNG\r\n\x1a\n"
    return [title for title, _ in found]


def test_reports_and_data_set_of_a_flown_campaign(
    client: Any, admin: dict[str, str], dispatched: Any, tmp_path: Path, monkeypatch: Any
) -> None:
    viewer_headers = _viewer(client, admin)
    c = _fly(client, admin, dispatched, SPEC)
    cid = c["id"]
    runs = client.get("/api/v1/runs", params={"campaign_id": cid}, headers=admin).json()["items"]
    assert len(runs) == c["n_runs"] == 10
    fault = next(r for r in runs if r["fault_id"] == "servo.stuck")
    stored_dx = client.get(f"/api/v1/runs/{fault['id']}/diagnosis", headers=admin).json()["diagnosis"]

    # -- run report: HTML with inline figures, PDF with pages, text and images; a viewer may read both
    t0 = time.perf_counter()
    r = client.get(f"/api/v1/runs/{fault['id']}/report", params={"format": "html"}, headers=viewer_headers)
    assert r.status_code == 200, r.text
    assert r.headers["content-type"].startswith("text/html")
    assert r.headers["content-disposition"] == f'inline; filename="run_{fault["id"]}_report.html"'
    assert f"Run report: {fault['id']} ({fault['key']})" in r.text and "servo.stuck" in r.text
    assert stored_dx["summary"].split()[0] in r.text  # the stored judgement, not a new one
    titles = _html_figures(r.text)
    assert {"Altitude and airspeed", "Attitude", "Ground track"} <= set(titles), titles
    r = client.get(f"/api/v1/runs/{fault['id']}/report", params={"format": "pdf"}, headers=viewer_headers)
    assert r.status_code == 200 and r.headers["content-type"] == "application/pdf"
    assert r.headers["content-disposition"] == f'attachment; filename="run_{fault["id"]}_report.pdf"'
    reader, text = _pdf_text(r.content)
    assert len(reader.pages) >= 2 and f"Run report: {fault['id']}" in text and "servo.stuck" in text
    assert _images(reader) >= len(titles)
    print(f"run report html+pdf: {time.perf_counter() - t0:.2f} s, {len(reader.pages)} pages")

    # the JSON report is unchanged by default
    j = client.get(f"/api/v1/runs/{fault['id']}/report", headers=admin)
    assert j.status_code == 200 and j.json()["run_id"] == fault["id"]

    # -- campaign report: every finished run counted, its faults and figures present
    r = client.get(f"/api/v1/campaigns/{cid}/report", params={"format": "html"}, headers=viewer_headers)
    assert r.status_code == 200, r.text
    assert r.headers["content-disposition"] == f'inline; filename="campaign_{cid}_report.html"'
    assert "Campaign report: report-service" in r.text and "10 runs (2 baselines)" in r.text
    assert "servo.stuck" in r.text and "imu.bias" in r.text
    titles = _html_figures(r.text)
    assert {"Fault x phase matrix", "Sensitivity curves"} <= set(titles), titles
    t0 = time.perf_counter()
    r = client.get(f"/api/v1/campaigns/{cid}/report", params={"format": "pdf"}, headers=viewer_headers)
    dt = time.perf_counter() - t0
    assert r.status_code == 200 and r.headers["content-type"] == "application/pdf"
    assert r.headers["content-disposition"] == f'attachment; filename="campaign_{cid}_report.pdf"'
    reader, text = _pdf_text(r.content)
    assert "Campaign report: report-service" in text and "imu.bias" in text and "servo.stuck" in text
    assert len(reader.pages) >= 3 and _images(reader) >= len(titles)
    print(f"campaign report pdf ({c['n_runs']} runs): {dt:.2f} s, {len(reader.pages)} pages")

    # -- the tables as CSV: one cell row per fault x phase, with the repetitions counted
    r = client.get(f"/api/v1/campaigns/{cid}/report", params={"format": "csv"}, headers=admin)
    assert r.status_code == 200 and r.headers["content-type"] == "application/zip"
    with zipfile.ZipFile(io.BytesIO(r.content)) as zf:
        cells = zf.read(f"campaign_{cid}/cells.csv").decode().splitlines()
        curves = zf.read(f"campaign_{cid}/curves.csv").decode().splitlines()
    by_fault = {line.split(",")[0]: int(line.split(",")[2]) for line in cells[1:]}
    assert by_fault == {"servo.stuck": 2, "imu.bias": 6}, cells
    assert len(curves) == 1 + 3 and all(line.startswith("imu.bias,bias_x") for line in curves[1:]), curves

    # -- data set: a streamed zip whose runs and labels are the campaign's
    t0 = time.perf_counter()
    r = client.get(
        f"/api/v1/campaigns/{cid}/dataset", params={"format": "parquet", "window_s": 2.0}, headers=viewer_headers
    )
    assert r.status_code == 200, r.text
    assert r.headers["content-type"] == "application/zip"
    assert r.headers["content-disposition"] == f'attachment; filename="campaign_{cid}_dataset_parquet.zip"'
    print(f"data set: {len(r.content) / 1e6:.2f} MB in {time.perf_counter() - t0:.2f} s")
    root = f"campaign_{cid}_dataset"
    with zipfile.ZipFile(io.BytesIO(r.content)) as zf:
        names = set(zf.namelist())
        meta = pq.read_table(io.BytesIO(zf.read(f"{root}/runs.parquet"))).to_pylist()
        card = json.loads(zf.read(f"{root}/datacard.json"))
        assert zf.namelist()[0] == f"{root}/export-log.txt"  # the progress, first, a line per run and step
        log = zf.read(f"{root}/export-log.txt").decode().splitlines()
        assert sum(" read " in line for line in log) == sum(" export " in line for line in log) == len(runs)
        assert f"done: {len(runs)} runs" in log[-1] and card["content_sha256"] in log[-1]
        windows = pq.read_table(io.BytesIO(zf.read(f"{root}/windows.parquet"))).to_pylist()
        by_key = {r["key"]: r for r in runs}
        assert {m["run_id"] for m in meta} == set(by_key) and card["runs"] == len(runs)
        for m in meta:
            run = by_key[m["run_id"]]
            assert m["outcome"] == run["outcome"] and m["seed"] == int(run["seed"])
            assert m["fault_id"] == (run["fault_id"] or "none")
            samples = pq.read_table(io.BytesIO(zf.read(f"{root}/{m['file']}"))).to_pydict()
            active = np.asarray(samples["label_fault_active"])
            modes = set(samples["label_mode"])
            assert len(active) == m["samples"] == run["n_samples"]
            if run["is_baseline"]:
                assert not active.any() and modes == {"none"}
            else:
                assert active.any() and modes == {"none", run["fault_id"]}
    assert f"{root}/samples/{fault['key']}.parquet" in names
    splits = {m["seed"]: m["split"] for m in meta}
    assert all(splits[m["seed"]] == m["split"] for m in meta)  # a seed never crosses splits
    assert windows and all(w["t_end_s"] - w["t_start_s"] < 2.0 for w in windows)

    # the temporary folders are gone after a download, whole or dropped after its first chunk
    scratch = tmp_path / "scratch"
    scratch.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(scratch))
    assert client.get(f"/api/v1/campaigns/{cid}/dataset", headers=admin).status_code == 200
    assert list(scratch.iterdir()) == []
    # ... and when the client drops the download after its first chunk (a real server: the test client does not
    # tell the app that its client went away)
    server, base = _serve()
    try:
        with httpx.stream("GET", f"{base}/api/v1/campaigns/{cid}/dataset", headers=admin, timeout=60) as resp:
            assert resp.status_code == 200
            first = next(resp.iter_raw())
            assert first.startswith(b"PK")  # a zip's first local header
            assert list(scratch.iterdir())  # the data set is there while the body streams
        deadline = time.monotonic() + 20
        while list(scratch.iterdir()) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert list(scratch.iterdir()) == []
    finally:
        server.should_exit = True
    monkeypatch.undo()

    # HDF5 on the same route
    r = client.get(f"/api/v1/campaigns/{cid}/dataset", params={"format": "hdf5"}, headers=admin)
    assert r.status_code == 200
    with zipfile.ZipFile(io.BytesIO(r.content)) as zf:
        assert {f"{root}/dataset.h5", f"{root}/runs.parquet", f"{root}/datacard.json"} <= set(zf.namelist())
        assert json.loads(zf.read(f"{root}/datacard.json"))["format"] == "hdf5"

    # -- a download token opens its one path by a plain link, and nothing else
    tok = client.post(
        "/api/v1/auth/download-token", json={"path": f"/api/v1/campaigns/{cid}/report"}, headers=viewer_headers
    )
    assert tok.status_code == 200, tok.text
    dl = tok.json()["token"]
    r = client.get(f"/api/v1/campaigns/{cid}/report", params={"format": "pdf", "dl": dl})
    assert r.status_code == 200 and r.content.startswith(b"%PDF")
    assert client.get(f"/api/v1/campaigns/{cid}/dataset", params={"dl": dl}).status_code == 401
    assert client.get(f"/api/v1/runs/{fault['id']}/report", params={"dl": dl}).status_code == 401
    assert client.get(f"/api/v1/campaigns/{cid}", params={"dl": dl}).status_code == 401
    assert client.get(f"/api/v1/campaigns/{cid}", headers={"Authorization": f"Bearer {dl}"}).status_code == 401
    assert client.get(f"/api/v1/campaigns/{cid}/export", params={"dl": dl}).status_code == 401
    # the exports take a token of their own path: a plain link the browser streams to disk
    for path in (f"/api/v1/campaigns/{cid}/export", f"/api/v1/runs/{fault['id']}/export"):
        tok = client.post("/api/v1/auth/download-token", json={"path": path}, headers=viewer_headers)
        assert tok.status_code == 200, tok.text
        r = client.get(path, params={"format": "csv", "dl": tok.json()["token"]})
        assert r.status_code == 200 and r.headers["content-type"].startswith("text/csv"), r.text[:200]
        assert r.text.splitlines()[0].split(",")[:2] in (["run_id", "t_s"], ["t_s", "phase"])


def _viewer(client: Any, admin: dict[str, str]) -> dict[str, str]:
    name = f"report-viewer-{uuid.uuid4().hex[:6]}"  # the database lives for the session
    r = client.post(
        "/api/v1/users", json={"username": name, "password": "password-123", "role": "viewer"}, headers=admin
    )
    assert r.status_code == 201, r.text
    return login(client, name, "password-123")


def test_reports_refuse_what_is_not_there_or_too_big(
    client: Any, admin: dict[str, str], monkeypatch: Any, dispatched: Any
) -> None:
    r = client.post("/api/v1/campaigns", json=SPEC, headers=admin)  # a draft: nothing flown
    assert r.status_code == 201, r.text
    cid = r.json()["id"]
    run_id = client.get("/api/v1/runs", params={"campaign_id": cid}, headers=admin).json()["items"][0]["id"]
    for path in (f"/api/v1/campaigns/{cid}/report", f"/api/v1/runs/{run_id}/report"):
        for fmt in ("html", "pdf"):
            r = client.get(path, params={"format": fmt}, headers=admin)
            assert r.status_code == 409 and r.json()["field"] == "status", r.text
            assert "pending" in r.text or "no completed run" in r.text
    r = client.get(f"/api/v1/campaigns/{cid}/dataset", headers=admin)
    assert r.status_code == 409 and "no completed run" in r.json()["message"]
    # unknown ids, bad parameters: 4xx naming the field
    assert client.get("/api/v1/campaigns/999999/report", params={"format": "pdf"}, headers=admin).status_code == 404
    assert client.get("/api/v1/runs/999999/report", params={"format": "html"}, headers=admin).status_code == 404
    assert client.get("/api/v1/campaigns/999999/dataset", headers=admin).status_code == 404
    for path, params, field in [
        (f"/api/v1/campaigns/{cid}/report", {"format": "docx"}, "format"),
        (f"/api/v1/runs/{run_id}/report", {"format": "csv"}, "format"),
        (f"/api/v1/campaigns/{cid}/dataset", {"format": "csv"}, "format"),
        (f"/api/v1/campaigns/{cid}/dataset", {"window_s": "nan"}, "window_s"),
        (f"/api/v1/campaigns/{cid}/dataset", {"window_s": "inf"}, "window_s"),
        (f"/api/v1/campaigns/{cid}/dataset", {"window_s": "0"}, "window_s"),
        (f"/api/v1/campaigns/{cid}/dataset", {"window_s": "601"}, "window_s"),
        (f"/api/v1/campaigns/{cid}/dataset", {"window_s": "x"}, "window_s"),
        (f"/api/v1/campaigns/{cid}/dataset", {"dl": "x" * 2001}, "dl"),
    ]:
        r = client.get(path, params=params, headers=admin)
        assert r.status_code == 422 and field in r.json()["field"], (params, r.text)
    # bounded by settings: a campaign with more runs than a report or a data set covers is refused, naming it
    monkeypatch.setenv("UAVSIM_MAX_REPORT_RUNS", "3")
    monkeypatch.setenv("UAVSIM_MAX_DATASET_RUNS", "3")
    from backend.core.config import get_settings

    get_settings.cache_clear()
    r = client.get(f"/api/v1/campaigns/{cid}/report", params={"format": "pdf"}, headers=admin)
    assert r.status_code == 413 and "UAVSIM_MAX_REPORT_RUNS" in r.text and "at most 3" in r.text
    r = client.get(f"/api/v1/campaigns/{cid}/dataset", headers=admin)
    assert r.status_code == 413 and "UAVSIM_MAX_DATASET_RUNS" in r.text
    get_settings.cache_clear()
    # download tokens: only for report and data-set paths, only signed in
    bad = ["/api/v1/campaigns/1", "/api/v1/auth/me", "/api/v1/runs/1/report/../../users", "x" * 300]
    for path in bad:
        r = client.post("/api/v1/auth/download-token", json={"path": path}, headers=admin)
        assert r.status_code == 422 and r.json()["field"].endswith("path"), r.text
    r = client.post("/api/v1/auth/download-token", json={"path": f"/api/v1/runs/{run_id}/report"})
    assert r.status_code == 401
    assert client.get(f"/api/v1/runs/{run_id}/report", params={"dl": "not-a-token"}).status_code == 401
