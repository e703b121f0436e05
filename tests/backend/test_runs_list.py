"""The runs list (filter, sort, pages) and the map's tile settings, on SQLite and PostgreSQL."""

import sqlite3
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from support.services import SMALL_SPEC, fake_columns

from backend.core.config import get_settings
from backend.core.db import session_scope
from backend.runs import service as run_service
from backend.runs.models import Run
from sim_worker.engine.result import RunResult
from sim_worker.specs.results import EndReason
from sim_worker.specs.run import RunSpec

# 1 baseline + 3 faults x 1 phase, 2 repetitions each: 8 runs
SPEC: dict[str, Any] = {
    **SMALL_SPEC,
    "name": "list",
    "repetitions": 2,
    "faults": [{"id": "servo.stuck"}, {"id": "gps.spoofing"}, {"id": "imu.bias"}],
}
OUTCOMES = ["nominal", "lost_control", "degraded", None, "mission_failed", "nominal", None, "degraded"]


def _campaign(client: Any, operator: dict[str, str]) -> tuple[int, list[int]]:
    """A campaign of 8 runs with outcomes, wall times and statuses set by hand (no flying needed to sort)."""
    r = client.post("/api/v1/campaigns", json=SPEC, headers=operator)
    assert r.status_code == 201, r.text
    cid = r.json()["id"]
    with session_scope() as s:
        runs = list(s.query(Run).filter(Run.campaign_id == cid).order_by(Run.id))
        assert len(runs) == len(OUTCOMES)
        for i, (run, outcome) in enumerate(zip(runs, OUTCOMES, strict=True)):
            run.outcome = outcome
            run.status = "completed" if outcome else "pending"
            run.wall_time_s = None if outcome is None else float((i * 7) % 5)
        ids = [run.id for run in runs]
    return cid, ids


def _get(client: Any, headers: dict[str, str], **params: Any) -> dict[str, Any]:
    r = client.get("/api/v1/runs", params=params, headers=headers)
    assert r.status_code == 200, r.text
    return r.json()


def test_filters(client: Any, operator: dict[str, str], viewer: dict[str, str]) -> None:
    cid, ids = _campaign(client, operator)
    page = _get(client, viewer, campaign_id=cid, limit=1000)
    assert page["total"] == 8 and [x["id"] for x in page["items"]] == ids
    done = _get(client, viewer, campaign_id=cid, status="completed")
    assert done["total"] == 6 and all(x["status"] == "completed" for x in done["items"])
    assert _get(client, viewer, campaign_id=cid, status="pending")["total"] == 2
    assert _get(client, viewer, campaign_id=cid, outcome="nominal")["total"] == 2
    # exact id, part of an id in any case, the baseline
    assert _get(client, viewer, campaign_id=cid, fault_id="gps.spoofing")["total"] == 2
    assert _get(client, viewer, campaign_id=cid, fault_id="gps")["total"] == 0
    assert {x["fault_id"] for x in _get(client, viewer, campaign_id=cid, fault_q="GPS.")["items"]} == {"gps.spoofing"}
    assert _get(client, viewer, campaign_id=cid, fault_q="s")["total"] == 6  # servo.stuck, gps.spoofing, imu.bias
    assert _get(client, viewer, campaign_id=cid, fault_id="baseline")["total"] == 2
    # LIKE wildcards are taken literally: `_` and `%` match no fault id here
    assert _get(client, viewer, campaign_id=cid, fault_q="_")["total"] == 0
    assert _get(client, viewer, campaign_id=cid, fault_q="%")["total"] == 0


def test_sort_and_pages(client: Any, operator: dict[str, str], viewer: dict[str, str]) -> None:
    cid, ids = _campaign(client, operator)
    rank = {"nominal": 0, "degraded": 1, "mission_failed": 2, "lost_control": 3}
    by_outcome = [x["outcome"] for x in _get(client, viewer, campaign_id=cid, sort="outcome")["items"]]
    # severity order, best first; runs without an outcome last in both directions
    assert by_outcome == ["nominal", "nominal", "degraded", "degraded", "mission_failed", "lost_control", None, None]
    down = [x["outcome"] for x in _get(client, viewer, campaign_id=cid, sort="outcome", order="desc")["items"]]
    assert down[:6] == sorted(by_outcome[:6], key=lambda o: -rank[o]) and down[6:] == [None, None]
    walls = [x["wall_time_s"] for x in _get(client, viewer, campaign_id=cid, sort="wall_time_s", order="desc")["items"]]
    finite = [w for w in walls if w is not None]
    assert finite == sorted(finite, reverse=True) and walls[len(finite) :] == [None, None]
    faults = _get(client, viewer, campaign_id=cid, sort="fault_id")["items"]
    assert [x["fault_id"] for x in faults[:6]] == sorted(x["fault_id"] for x in faults[:6])
    # ties by id in the direction asked: a stable order, so pages neither repeat nor skip a run
    seen: list[int] = []
    for offset in range(0, 8, 3):
        page = _get(client, viewer, campaign_id=cid, sort="status", order="desc", offset=offset, limit=3)
        assert page["total"] == 8 and page["offset"] == offset and page["limit"] == 3
        seen += [x["id"] for x in page["items"]]
    assert sorted(seen) == ids and len(set(seen)) == 8
    assert [x["id"] for x in _get(client, viewer, campaign_id=cid, order="desc")["items"]] == ids[::-1]


@pytest.mark.parametrize(
    ("query", "field"),
    [
        ("sort=colour", "sort"),
        ("order=up", "order"),
        ("fault_q=" + "x" * 101, "fault_q"),
        ("fault_q=a%00b", "fault_q"),
        ("fault_id=" + "x" * 101, "fault_id"),
        ("limit=1001", "limit"),
        ("offset=-1", "offset"),
        ("status=flying", "status"),
    ],
)
def test_bad_list_parameters_name_the_field(client: Any, viewer: dict[str, str], query: str, field: str) -> None:
    r = client.get(f"/api/v1/runs?{query}", headers=viewer)
    assert r.status_code == 422, r.text
    assert r.json()["field"] == field


def _mbtiles(path: Path) -> None:
    """A one-tile MBTiles file: zoom 1, XYZ tile (1, 0), i.e. TMS row 1."""
    con = sqlite3.connect(path)
    con.execute("CREATE TABLE metadata (name TEXT, value TEXT)")
    con.execute("CREATE TABLE tiles (zoom_level INTEGER, tile_column INTEGER, tile_row INTEGER, tile_data BLOB)")
    con.execute("INSERT INTO metadata VALUES ('format', 'png')")
    con.execute("INSERT INTO tiles VALUES (1, 1, 1, ?)", (b"\x89PNG-north-east",))
    con.execute("INSERT INTO tiles VALUES (1, 1, 0, ?)", (b"\x89PNG-south-east",))
    con.commit()
    con.close()


def test_map_config_and_mbtiles(
    client: Any, viewer: dict[str, str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    cfg = client.get("/api/v1/map/config", headers=viewer).json()
    assert cfg["tiles_source"] == "none" and cfg["tiles_url"] is None
    r = client.get("/api/v1/map/tiles/1/1/0", headers=viewer)
    assert r.status_code == 404 and r.json()["field"] == "tiles"

    monkeypatch.setenv("UAVSIM_MAP_TILES_URL", "http://tiles.local/{z}/{x}/{y}.png")
    monkeypatch.setenv("UAVSIM_MAP_TILES_ATTRIBUTION", "local survey")
    get_settings.cache_clear()
    cfg = client.get("/api/v1/map/config", headers=viewer).json()
    assert cfg == {
        "tiles_url": "http://tiles.local/{z}/{x}/{y}.png",
        "tiles_source": "url",
        "attribution": "local survey",
        "max_zoom": 19,
    }

    _mbtiles(tmp_path / "area.mbtiles")
    monkeypatch.setenv("UAVSIM_MAP_MBTILES", str(tmp_path / "area.mbtiles"))
    get_settings.cache_clear()
    cfg = client.get("/api/v1/map/config", headers=viewer).json()
    assert cfg["tiles_source"] == "mbtiles" and cfg["tiles_url"] == "/api/v1/map/tiles/{z}/{x}/{y}"
    r = client.get("/api/v1/map/tiles/1/1/0", headers=viewer)  # XYZ row 0 is the northern one: TMS row 1
    assert r.status_code == 200 and r.headers["content-type"] == "image/png" and r.content == b"\x89PNG-north-east"
    assert client.get("/api/v1/map/tiles/1/1/1", headers=viewer).content == b"\x89PNG-south-east"
    r = client.get("/api/v1/map/tiles/1/0/0", headers=viewer)
    assert r.status_code == 404 and r.json()["field"] == "tile"
    r = client.get("/api/v1/map/tiles/1/2/0", headers=viewer)  # no such tile at zoom 1
    assert r.status_code == 404 and r.json()["field"] == "x"
    r = client.get("/api/v1/map/tiles/25/0/0", headers=viewer)
    assert r.status_code == 422 and r.json()["field"] == "z"
    assert client.get("/api/v1/map/config").status_code == 401


def test_stride_decimation_shares_samples_across_channels(
    client: Any, operator: dict[str, str], viewer: dict[str, str]
) -> None:
    """`method=stride` picks the same samples of every channel (lat pairs with lon); LTTB picks per channel."""
    _, ids = _campaign(client, operator)
    cols = fake_columns(n=1003)
    with session_scope() as s:
        run = s.get(Run, ids[0])
        assert run is not None
        result = RunResult(spec=RunSpec.model_validate(run.spec), columns=cols, end_reason=EndReason.impact, events=[])
        run_service.store_result(session=s, run=run, result=result)
    url = f"/api/v1/runs/{ids[0]}/timeseries"
    q = {"channels": "alt_m,roll_rad", "max_points": 100}
    ch = client.get(url, params={**q, "method": "stride"}, headers=viewer).json()["channels"]
    t = ch["alt_m"]["t_s"]
    assert t == ch["roll_rad"]["t_s"] and len(t) <= 100
    assert t[0] == cols["t_s"][0] and t[-1] == cols["t_s"][-1]  # the flight's end is always kept
    assert np.allclose(np.diff(t)[:-1], 11 / 50.0)  # every ceil(1003 / 100) = 11th sample at 50 Hz
    assert ch["roll_rad"]["values"][5] == cols["roll_rad"][55]
    lttb = client.get(url, params=q, headers=viewer).json()["channels"]
    assert lttb["alt_m"]["t_s"] != lttb["roll_rad"]["t_s"]
    r = client.get(url, params={**q, "method": "every"}, headers=viewer)
    assert r.status_code == 422 and r.json()["field"] == "method"
