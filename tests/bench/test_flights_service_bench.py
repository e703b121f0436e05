"""Flight upload through the API on PostgreSQL (figures printed, no timed assertions): the whole upload
(multipart, copy, import, store) against the core importer alone on the same file, the full read of the
series back, and how long the API's event loop answers /healthz while an import runs (it runs in a thread)."""

import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from fastapi.testclient import TestClient
from support.services import ADMIN_PASSWORD, configure, create_pg_database, drop_pg_database, login, pg_available

from backend.core.db import reset_caches
from backend.core.migrate import upgrade
from backend.main import create_app
from sim_worker.engine.run import run_flight
from sim_worker.flights.export import write_tlog
from sim_worker.flights.record import import_flight
from sim_worker.specs.mission import MissionSpec
from sim_worker.specs.run import RunSpec

pytestmark = pytest.mark.bench
REPEAT = 15  # a 20 s flight's columns laid end to end: a 300 s tlog


def _long_columns() -> dict[str, np.ndarray]:
    run = run_flight(RunSpec(id="bench", mission=MissionSpec(name="tiny", max_duration_s=20.0), seed=2))
    cols = {k: np.asarray(v) for k, v in run.columns.items()}
    n = cols["t_s"].size
    dt = float(cols["t_s"][1] - cols["t_s"][0])
    out = {k: np.tile(v, REPEAT) for k, v in cols.items()}
    out["t_s"] = np.arange(n * REPEAT) * dt
    return out


def test_upload_against_the_importer_alone(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    if not pg_available():
        pytest.fail("PostgreSQL not running: the tests need the real service (scripts/services.sh starts it)")
    tlog = tmp_path / "long.tlog"
    write_tlog(_long_columns(), tlog)
    t = time.perf_counter()
    ref = import_flight(tlog)
    import_s = time.perf_counter() - t
    url = create_pg_database()
    try:
        upgrade(url)
        configure(monkeypatch, url, DATA_DIR=str(tmp_path))
        with TestClient(create_app()) as client:
            auth = login(client, "admin", ADMIN_PASSWORD)
            result: dict[str, Any] = {}

            def upload() -> None:
                t0 = time.perf_counter()
                files = {"file": ("long.tlog", tlog.read_bytes(), "application/octet-stream")}
                result["r"] = client.post("/api/v1/flights", files=files, headers=auth)
                result["s"] = time.perf_counter() - t0

            worker = threading.Thread(target=upload)
            worker.start()
            worst = 0.0
            polls = 0
            while worker.is_alive():
                t0 = time.perf_counter()
                assert client.get("/healthz").status_code == 200
                worst = max(worst, time.perf_counter() - t0)
                polls += 1
                time.sleep(0.02)
            worker.join()
            r = result["r"]
            assert r.status_code == 201, r.text
            fid = r.json()["id"]
            assert r.json()["n_samples"] == ref.n_samples
            t0 = time.perf_counter()
            body = client.get(f"/api/v1/flights/{fid}/timeseries", headers=auth)
            read_s = time.perf_counter() - t0
            assert body.status_code == 200 and len(body.json()["channels"]) == len(ref.columns) - 1
    finally:
        reset_caches()
        drop_pg_database(url)
    samples = ref.n_samples * (len(ref.columns) - 1)
    size_mb = tlog.stat().st_size / 1e6
    print(
        f"\nflight upload ({size_mb:.1f} MB tlog, {ref.n_samples} rows x {len(ref.columns) - 1} channels): "
        f"importer alone {import_s:.2f} s ({samples / import_s:,.0f} samples/s); whole upload {result['s']:.2f} s "
        f"= {result['s'] / import_s:.2f}x the importer; full series read {read_s:.2f} s "
        f"= {read_s / import_s:.2f}x the importer; /healthz during the upload: worst {worst * 1e3:.0f} ms over "
        f"{polls} polls = {worst / result['s']:.3f} of the upload's time"
    )
