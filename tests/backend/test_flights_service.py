"""Flights in the service: upload of real logs (made here from a flown run by the core's writers), list, search,
detail, series, compare and its validation report, delete; bad files refused with one message naming what is
wrong, and nothing half-stored.
On SQLite and PostgreSQL (the `client` fixture)."""

import hashlib
import struct
import zlib
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from sqlalchemy import func, select

from backend.core.config import get_settings
from backend.core.db import session_scope
from backend.flights import service
from backend.flights.models import Flight, FlightSeries
from sim_worker.engine.parquet import write_run_parquet
from sim_worker.engine.run import run_flight
from sim_worker.flights.export import write_csv, write_dataflash, write_tlog, write_ulog
from sim_worker.flights.record import import_flight
from sim_worker.flights.store import write_flight
from sim_worker.specs.mission import MissionSpec
from sim_worker.specs.run import RunSpec

URL = "/api/v1/flights"
FORMATS = {"ulog": ".ulg", "dataflash": ".bin", "parquet": ".parquet"}


def _png() -> bytes:
    """A real 1x1 PNG image."""

    def chunk(kind: bytes, body: bytes) -> bytes:
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))

    ihdr = struct.pack(">IIBBBBB", 1, 1, 8, 2, 0, 0, 0)
    return (
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", ihdr)
        + chunk(b"IDAT", zlib.compress(b"\x00\xff\x00\x00"))
        + chunk(b"IEND", b"")
    )


def _without(tlog: Path, dest: Path, drop: str) -> Path:
    """The tlog with every message of type `drop` left out (a log lacking what the importer needs)."""
    from pymavlink import mavutil

    out = bytearray()
    mlog = mavutil.mavlogfile(str(tlog))
    try:
        while (m := mlog.recv_msg()) is not None:
            if m.get_type() != drop:
                out += struct.pack(">Q", round(m._timestamp * 1e6)) + bytes(m.get_msgbuf())
    finally:
        mlog.close()
    dest.write_bytes(bytes(out))
    return dest


@pytest.fixture(scope="module")
def logs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Log files from one short simulated flight: a tlog, a CSV with its mapping, and broken variants."""
    d = tmp_path_factory.mktemp("flights")
    run = run_flight(RunSpec(id="flight", mission=MissionSpec(name="tiny", max_duration_s=20.0), seed=11))
    tlog = d / "run.tlog"
    write_tlog(run.columns, tlog)
    data = tlog.read_bytes()
    (d / "truncated.tlog").write_bytes(data[: len(data) // 2 - 7])
    (d / "empty.tlog").write_bytes(b"")
    (d / "image.tlog").write_bytes(_png())
    write_csv(run.columns, d / "run.csv", d / "mapping.json")
    # ULog, DataFlash and Parquet by the project's own writers, each whole, cut inside its last message, and
    # lacking attitude (the ULog's topic renamed, the DataFlash ATT format renamed, a flight Parquet without yaw)
    write_ulog(run.columns, d / "run.ulg")
    write_dataflash(run.columns, d / "run.bin")
    write_run_parquet(run, d / "run.parquet")
    (d / "parquet.yaml").write_text(
        "time: {source: t_s}\ncolumns:\n"
        + "".join(f"  - {{source: imu_{a}_rad, observable: imu_{a}_rad}}\n" for a in ("roll", "pitch", "yaw"))
    )
    for name in ("run.ulg", "run.bin", "run.parquet"):
        whole = (d / name).read_bytes()
        (d / f"cut-{name}").write_bytes(whole[: len(whole) - 7])
    ulog = (d / "run.ulg").read_bytes()
    (d / "noatt.ulg").write_bytes(
        ulog.replace(b"vehicle_attitude:", b"vehicle_attitudX:").replace(
            b"\x00\x00\x00vehicle_attitude", b"\x00\x00\x00vehicle_attitudX"
        )
    )
    df = (d / "run.bin").read_bytes()
    (d / "noatt.bin").write_bytes(df.replace(b"\x80\x01", b"\x80\x0c", 1).replace(b"ATT\x00", b"ATX\x00", 1))
    record = import_flight(d / "run.bin")
    del record.columns["imu_yaw_rad"]
    write_flight(record, d / "noyaw")
    return {
        "tlog": tlog,
        "truncated": d / "truncated.tlog",
        "empty": d / "empty.tlog",
        "png": d / "image.tlog",
        "no_attitude": _without(tlog, d / "no_attitude.tlog", "ATTITUDE"),
        "csv": d / "run.csv",
        "mapping": d / "mapping.json",
        **{
            f"{fmt}{kind}": d / f"{pre}run{suf}"
            for fmt, suf in FORMATS.items()
            for kind, pre in (("", ""), ("_cut", "cut-"))
        },
        "ulog_noatt": d / "noatt.ulg",
        "dataflash_noatt": d / "noatt.bin",
        "parquet_noatt": d / "noyaw" / "flight.parquet",
        "parquet_mapping": d / "parquet.yaml",
    }


def _counts() -> tuple[int, int]:
    with session_scope() as s:
        return (
            int(s.scalar(select(func.count()).select_from(Flight)) or 0),
            int(s.scalar(select(func.count()).select_from(FlightSeries)) or 0),
        )


def _upload(client: Any, headers: dict[str, str], path: Path, *, filename: str | None = None, **extra: Any) -> Any:
    files: dict[str, Any] = {"file": (filename or path.name, path.read_bytes(), "application/octet-stream")}
    if "mapping" in extra:
        m = extra.pop("mapping")
        files["mapping"] = (m.name, m.read_bytes(), "application/json")
    return client.post(URL, files=files, data=extra, headers=headers)


def test_a_tlog_is_uploaded_listed_searched_read_and_deleted(
    client: Any, operator: dict[str, str], viewer: dict[str, str], admin: dict[str, str], logs: dict[str, Path]
) -> None:
    before = _counts()
    # the name says PNG: the content says tlog, and the content wins
    r = _upload(client, operator, logs["tlog"], filename="holiday.png", name="field test 7")
    assert r.status_code == 201, r.text
    f = r.json()
    reference = import_flight(logs["tlog"])
    assert f["source_format"] == "tlog" and f["name"] == "field test 7"
    assert f["sha256"] == hashlib.sha256(logs["tlog"].read_bytes()).hexdigest()
    assert f["size_bytes"] == logs["tlog"].stat().st_size
    assert f["n_samples"] == reference.n_samples == 1001 and f["rate_hz"] == 50.0
    assert f["meta"]["channels"] == list(reference.columns)
    assert f["meta"]["raw_names"]["imu_roll_rad"].startswith("ATTITUDE.")
    assert f["created_by"].startswith("operator-")
    assert [e["kind"] for e in f["events"]] == [e.kind.value for e in reference.events]
    assert _counts() == (before[0] + 1, before[1] + len(reference.columns))

    # the series: the same store and codec as a run's, read back value for value
    r = client.get(f"{URL}/{f['id']}/timeseries", params={"channels": "imu_roll_rad,baro_alt_m"}, headers=viewer)
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["flight_id"] == f["id"] and body["method"] == "full" and body["n_total"] == 1001
    assert set(body["channels"]) == {"imu_roll_rad", "baro_alt_m"}
    for ch in ("imu_roll_rad", "baro_alt_m"):
        np.testing.assert_array_equal(body["channels"][ch]["values"], reference.columns[ch])
        np.testing.assert_array_equal(body["channels"][ch]["t_s"], reference.columns["t_s"])
    r = client.get(
        f"{URL}/{f['id']}/timeseries",
        params={"channels": "imu_roll_rad", "max_points": 100, "t0": 5, "t1": 15},
        headers=viewer,
    )
    dec = r.json()["channels"]["imu_roll_rad"]
    assert r.json()["n_total"] == 501 and len(dec["t_s"]) == 100 and min(dec["t_s"]) >= 5 and max(dec["t_s"]) <= 15
    r = client.get(f"{URL}/{f['id']}/timeseries", params={"channels": "roll_rad"}, headers=viewer)
    assert r.status_code == 422 and r.json()["field"] == "channels" and "roll_rad" in r.json()["message"]
    r = client.get(f"{URL}/{f['id']}/timeseries", params={"t0": 5, "t1": 1}, headers=viewer)
    assert r.status_code == 422 and r.json()["field"] == "t1"

    # list and search: small items, by name (its wildcards literal), hash prefix and format
    r = client.get(URL, params={"q": "field test"}, headers=viewer)
    page = r.json()
    assert r.status_code == 200 and [i["id"] for i in page["items"]] == [f["id"]] and page["total"] == 1
    item = page["items"][0]
    assert {"meta", "events", "channels"}.isdisjoint(item) and item["n_channels"] == len(reference.columns)
    assert client.get(URL, params={"q": "field_test"}, headers=viewer).json()["total"] == 0
    assert client.get(URL, params={"q": "FIELD TEST"}, headers=viewer).json()["total"] == 1
    assert client.get(URL, params={"q": f["sha256"][:12]}, headers=viewer).json()["total"] == 1
    assert client.get(URL, params={"q": "field", "source_format": "ulog"}, headers=viewer).json()["total"] == 0
    assert client.get(URL, params={"q": "field", "source_format": "tlog"}, headers=viewer).json()["total"] == 1
    r = client.get(URL, params={"source_format": "png"}, headers=viewer)
    assert r.status_code == 422 and r.json()["field"] == "source_format"
    assert client.get(f"{URL}/{f['id']}", headers=viewer).json()["meta"] == f["meta"]

    # the same file again is refused, naming the flight it is already
    r = _upload(client, operator, logs["tlog"])
    assert r.status_code == 409 and f"flight {f['id']}" in r.json()["message"], r.text
    assert _counts() == (before[0] + 1, before[1] + len(reference.columns))

    # deletion: operators only, series with it
    assert client.delete(f"{URL}/{f['id']}", headers=viewer).status_code == 403
    assert client.delete(f"{URL}/{f['id']}", headers=operator).status_code == 204
    assert client.get(f"{URL}/{f['id']}", headers=viewer).status_code == 404
    assert client.get(f"{URL}/{f['id']}/timeseries", headers=viewer).status_code == 404
    assert client.delete(f"{URL}/{f['id']}", headers=operator).status_code == 404
    assert _counts() == before
    actions = [e["action"] for e in client.get("/api/v1/audit", params={"limit": 50}, headers=admin).json()["items"]]
    assert "flight.upload" in actions and "flight.delete" in actions


def test_a_csv_needs_its_mapping_and_is_read_with_it(
    client: Any, operator: dict[str, str], logs: dict[str, Path]
) -> None:
    before = _counts()
    r = _upload(client, operator, logs["csv"])
    assert r.status_code == 422 and r.json()["field"] == "file" and "mapping" in r.json()["message"], r.text
    assert _counts() == before
    r = _upload(client, operator, logs["csv"], mapping=logs["mapping"])
    assert r.status_code == 201, r.text
    f = r.json()
    assert f["source_format"] == "csv" and f["name"] == "run" and f["n_samples"] == 1001
    reference = import_flight(logs["csv"], mapping_path=logs["mapping"])
    body = client.get(f"{URL}/{f['id']}/timeseries", params={"channels": "imu_pitch_rad"}, headers=operator).json()
    np.testing.assert_array_equal(body["channels"]["imu_pitch_rad"]["values"], reference.columns["imu_pitch_rad"])
    assert client.delete(f"{URL}/{f['id']}", headers=operator).status_code == 204


@pytest.mark.parametrize(
    ("fmt", "truncated", "missing"),
    [
        ("ulog", "truncated", "ULog without attitude: no vehicle_attitude topic"),
        ("dataflash", "truncated", "DataFlash log without attitude"),
        ("parquet", "not a readable parquet file", "lacks the mapped columns: imu_yaw_rad"),
    ],
    ids=list(FORMATS),
)
def test_ulog_dataflash_and_parquet_are_uploaded_and_their_bad_files_refused(
    client: Any, operator: dict[str, str], logs: dict[str, Path], fmt: str, truncated: str, missing: str
) -> None:
    """A log of each format as its writer made it is stored with the importer's channels and values; cut inside
    its last message, or lacking attitude, it is one 422 naming `file` and what is missing, and nothing is
    stored."""
    extra: dict[str, Any] = {"mapping": logs["parquet_mapping"]} if fmt == "parquet" else {}
    before = _counts()
    for case, message in (("_cut", truncated), ("_noatt", missing)):
        r = _upload(client, operator, logs[fmt + case], **extra)
        assert r.status_code == 422, (case, r.text)
        assert r.json()["field"] == "file" and message in r.json()["message"], (case, r.json())
        assert _counts() == before
    r = _upload(client, operator, logs[fmt], **extra)
    assert r.status_code == 201, r.text
    f = r.json()
    reference = import_flight(logs[fmt], mapping_path=extra.get("mapping"))
    assert f["source_format"] == fmt and f["n_samples"] == reference.meta.n_samples == 1001
    detail = client.get(f"{URL}/{f['id']}", headers=operator).json()
    assert detail["meta"]["channels"] == reference.meta.channels and f["n_channels"] == len(reference.columns)
    assert detail["meta"]["raw_names"] == reference.meta.raw_names
    names = ",".join(c for c in reference.columns if c != "t_s")
    body = client.get(f"{URL}/{f['id']}/timeseries", params={"channels": names}, headers=operator).json()
    assert set(body["channels"]) == set(reference.columns) - {"t_s"}
    for c, series in body["channels"].items():
        np.testing.assert_array_equal(series["values"], reference.columns[c], err_msg=c)
    assert client.delete(f"{URL}/{f['id']}", headers=operator).status_code == 204
    assert _counts() == before


@pytest.mark.parametrize(
    ("case", "message"),
    [
        ("empty", "empty file"),
        ("truncated", "truncated tlog"),
        ("png", "unknown log format"),
        ("no_attitude", "without attitude (ATTITUDE): no imu_roll_rad, imu_pitch_rad, imu_yaw_rad"),
    ],
)
def test_a_bad_file_is_one_clear_422_and_nothing_is_stored(
    client: Any, operator: dict[str, str], logs: dict[str, Path], case: str, message: str
) -> None:
    before = _counts()
    r = _upload(client, operator, logs[case])
    assert r.status_code == 422, r.text
    body = r.json()
    assert body["field"] == "file" and message in body["message"], body
    assert "Traceback" not in r.text
    assert _counts() == before


def test_an_upload_over_the_limit_is_413_naming_the_limit(
    client: Any, operator: dict[str, str], logs: dict[str, Path], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("UAVSIM_MAX_FLIGHT_UPLOAD_BYTES", "100000")
    get_settings.cache_clear()
    try:
        before = _counts()
        assert logs["tlog"].stat().st_size > 100_000
        r = _upload(client, operator, logs["tlog"])
        assert r.status_code == 413, r.text
        assert r.json()["field"] == "body"
        assert "100,000 bytes" in r.json()["message"] and "UAVSIM_MAX_FLIGHT_UPLOAD_BYTES" in r.json()["message"]

        def chunks() -> Iterator[bytes]:  # no Content-Length: counted as it arrives
            data = logs["tlog"].read_bytes()
            yield b'--b\r\nContent-Disposition: form-data; name="file"; filename="x.tlog"\r\n\r\n'
            for i in range(0, len(data), 16_384):
                yield data[i : i + 16_384]
            yield b"\r\n--b--\r\n"

        r = client.post(URL, content=chunks(), headers={**operator, "Content-Type": "multipart/form-data; boundary=b"})
        assert r.status_code == 413 and "UAVSIM_MAX_FLIGHT_UPLOAD_BYTES" in r.json()["message"], r.text
        assert _counts() == before
        # the limit is the flights route's alone: other routes keep theirs
        r = client.post("/api/v1/auth/tokens", json={"name": "x" * 70_000}, headers=operator)
        assert r.status_code == 413 and "65,536 bytes" in r.json()["message"]
    finally:
        get_settings.cache_clear()


def test_a_failure_while_storing_the_series_leaves_no_row(client: Any, logs: dict[str, Path]) -> None:
    """The row and its series go in one transaction: a channel that cannot be encoded after the row was
    written rolls the row back with it."""
    record = import_flight(logs["tlog"])
    record.columns["imu_roll_rad"] = np.array(["not", "numbers"], dtype=object)
    before = _counts()
    with pytest.raises(ValueError, match="cannot be stored"), session_scope() as s:
        service.store_flight(session=s, record=record, user=None)
        raise AssertionError("store_flight should have refused the column")
    assert _counts() == before


def test_a_flight_is_compared_with_the_run_it_was_logged_from_and_with_another_flight(
    client: Any, operator: dict[str, str], viewer: dict[str, str], tmp_path: Path
) -> None:
    from support.services import SMALL_SPEC

    from backend.runs import service as runs_service
    from backend.runs.models import Run

    result = run_flight(RunSpec(id="cmp", mission=MissionSpec(name="tiny", max_duration_s=20.0), seed=12))
    cid = client.post("/api/v1/campaigns", json=SMALL_SPEC, headers=operator).json()["id"]
    runs = client.get("/api/v1/runs", params={"campaign_id": cid}, headers=operator).json()["items"]
    run_id, bare_run_id = runs[0]["id"], runs[1]["id"]
    with session_scope() as s:
        run = s.get(Run, run_id)
        assert run is not None
        runs_service.store_result(session=s, run=run, result=result)
    write_tlog(result.columns, tmp_path / "whole.tlog")
    late = {k: np.asarray(v)[100:] for k, v in result.columns.items()}  # the log starts 2 s into the run
    late["t_s"] = late["t_s"] - late["t_s"][0]
    write_tlog(late, tmp_path / "late.tlog")
    whole = _upload(client, operator, tmp_path / "whole.tlog").json()
    later = _upload(client, operator, tmp_path / "late.tlog").json()
    url = f"{URL}/{whole['id']}/compare"

    # against its own run: what the tlog carried comes back within its encoding's resolution
    r = client.get(url, params={"run_id": run_id}, headers=viewer)
    assert r.status_code == 200, r.text
    c = r.json()
    assert c["alignment"] == "none" and c["lag_s"] == 0.0 and c["a"].startswith(f"flight {whole['id']}")
    by = {m["channel"]: m for m in c["channels"]}
    assert {"imu_roll_rad", "imu_pitch_rad", "baro_alt_m"} <= set(by)
    for ch in ("imu_roll_rad", "imu_pitch_rad"):
        assert by[ch]["rmse"] < 1e-5 and by[ch]["correlation"] > 0.9999 and by[ch]["theil_u"] < 1e-4, by[ch]
    # with itself: exactly nothing between them
    same = client.get(url, params={"flight_id": whole["id"], "channels": "imu_roll_rad"}, headers=viewer).json()
    assert same["channels"] == [
        {"channel": "imu_roll_rad", "n": 1001, "rmse": 0.0, "max_abs_error": 0.0, "correlation": 1.0, "theil_u": 0.0}
    ]
    # a log that starts later: found by cross-correlation of the pitch rate, whose peak is sharp (B's time = A's
    # time + lag); then the pitch agrees
    r = client.get(url, params={"flight_id": later["id"], "align_channel": "imu_q_radps"}, headers=viewer)
    assert r.status_code == 200, r.text
    assert r.json()["alignment"] == "xcorr" and abs(r.json()["lag_s"] + 2.0) <= 0.02, r.json()["lag_s"]
    pitch = next(m for m in r.json()["channels"] if m["channel"] == "imu_pitch_rad")
    assert pitch["rmse"] < 1e-3
    unaligned = client.get(url, params={"flight_id": later["id"], "channels": "imu_pitch_rad"}, headers=viewer)
    assert unaligned.json()["channels"][0]["rmse"] > 100 * pitch["rmse"]

    # refusals name what is wrong
    for params, status, field in (
        ({}, 422, "run_id"),
        ({"run_id": run_id, "flight_id": later["id"]}, 422, "run_id"),
        ({"run_id": run_id, "channels": "roll_rad"}, 422, "channels"),
        ({"run_id": run_id, "align_event": "phase:hover"}, 422, "align_event"),
        ({"run_id": run_id, "align_channel": "t_s"}, 422, "align_channel"),
        ({"run_id": 999_999}, 404, "id"),
        ({"run_id": bare_run_id}, 409, "run_id"),
        ({"flight_id": 999_999}, 404, "flight_id"),
    ):
        r = client.get(url, params=params, headers=viewer)
        assert r.status_code == status and r.json()["field"] == field, (params, r.text)

    # the validation report of the same comparison: the page, its PDF, and the compare route's refusals
    params = {"flight_id": later["id"], "align_channel": "imu_q_radps", "channels": "imu_pitch_rad,imu_q_radps"}
    r = client.get(f"{url}/report", params=params, headers=operator)
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/html"), r.text
    page = r.text
    assert f"<title>Validation report: flight {whole['id']} (whole) vs flight {later['id']} (late)</title>" in page
    assert "xcorr: by the lag maximising" in page and "sha256 " + whole["sha256"] in page
    assert "<tr><td>imu_pitch_rad</td>" in page and "<tr><td>imu_q_radps</td>" in page
    assert page.count("src='data:image/png;base64,") == 2 and "https://" not in page and "@media print" in page
    r = client.get(f"{url}/report", params={"run_id": run_id, "format": "pdf"}, headers=operator)
    assert r.status_code == 200 and r.headers["content-type"] == "application/pdf" and r.content[:5] == b"%PDF-"
    assert "attachment" in r.headers["content-disposition"]
    # as the UI links it: a download token for the report's path, no header
    tok = client.post("/api/v1/auth/download-token", json={"path": f"{url}/report"}, headers=viewer).json()["token"]
    r = client.get(f"{url}/report", params={"run_id": run_id, "dl": tok})
    assert r.status_code == 200 and "<h2>Agreement per channel</h2>" in r.text, r.text[:300]
    for params, status, field in (
        ({"run_id": run_id, "format": "json"}, 422, "format"),
        ({"run_id": run_id, "align_event": "phase:hover"}, 422, "align_event"),
        ({"run_id": bare_run_id}, 409, "run_id"),
        ({}, 422, "run_id"),
    ):
        r = client.get(f"{url}/report", params=params, headers=operator)
        assert r.status_code == status and r.json()["field"] == field, (params, r.text)
    for f in (whole, later):
        assert client.delete(f"{URL}/{f['id']}", headers=operator).status_code == 204
