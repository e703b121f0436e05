"""The run-analysis series request (issue 14: the default view in <= 20 ms and <= 500 kB): on a real flown run,
the default view's channels (DEFAULT_PANELS of frontend/src/lib/signals.ts, read from there) as the JSON form
and packed (`/timeseries/packed`, what the page reads), against every channel as JSON (the request the page made
before), measured in the same run: over the app (TestClient: sign-in, run lookup, streamed response) and the
document alone (`stream.series_body`). Figures printed, not timed assertions; packed values asserted equal to the
JSON form's."""

import re
import statistics
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from fastapi.testclient import TestClient
from support.flights import fly
from support.services import ADMIN_PASSWORD, configure, login

from backend.campaigns.models import Campaign
from backend.core.db import session_scope, utcnow
from backend.main import create_app
from backend.runs.models import Run
from backend.timeseries import service as ts
from backend.timeseries import stream

pytestmark = pytest.mark.bench
REPEAT = 15
SIGNALS_TS = Path(__file__).resolve().parents[2] / "frontend" / "src" / "lib" / "signals.ts"


def default_channels() -> list[str]:
    """The channels the run-analysis page plots when it opens (its DEFAULT_PANELS), in their order."""
    block = re.search(r"DEFAULT_PANELS[^=]*=\s*\[(.*?)\];", SIGNALS_TS.read_text(), re.S)
    assert block is not None, "DEFAULT_PANELS not found in signals.ts"
    return list(dict.fromkeys(re.findall(r'"([a-z0-9_]+)"', block.group(1))))


def _unpack(a: dict[str, Any]) -> np.ndarray:
    if a["dk"] is None:
        return np.array([np.nan if x is None else x for x in a["v"]], dtype=np.float64)
    return (np.cumsum(np.asarray(a["dk"], dtype=np.int64)).astype(np.float64) * a["mul"]) / a["div"]


def test_series_request_default_view(pg_url: str, monkeypatch: pytest.MonkeyPatch) -> None:
    configure(monkeypatch, pg_url)
    cols = fly("gps.spoofing").columns
    with session_scope() as s:
        c = Campaign(name="series-request-bench", spec={}, n_runs=1)
        s.add(c)
        s.flush()
        run = Run(campaign_id=c.id, key="r0", spec={})
        s.add(run)
        s.flush()
        rid = run.id
        ts.store_columns(session=s, run_id=rid, columns=cols)
    plotted = default_channels()
    assert set(plotted) <= set(cols) and len(plotted) >= 10
    with TestClient(create_app()) as client:
        auth = login(client, "admin", ADMIN_PASSWORD)

        def get(path: str, channels: list[str] | None) -> bytes:
            q: dict[str, Any] = {"max_points": 2000} | ({"channels": ",".join(channels)} if channels else {})
            r = client.get(f"/api/v1/runs/{rid}/{path}", params=q, headers=auth)
            assert r.status_code == 200, r.text
            return r.content

        cases = {
            f"all {len(cols) - 1} channels, JSON (before)": ("timeseries", None),
            f"default view ({len(plotted)} channels), JSON": ("timeseries", plotted),
            f"default view ({len(plotted)} channels), packed (the page now)": ("timeseries/packed", plotted),
        }
        sizes: dict[str, int] = {}
        times: dict[str, list[float]] = {what: [] for what in cases}
        body: dict[str, list[float]] = {what: [] for what in cases}  # the document alone, without the app
        for _ in range(REPEAT):  # interleaved: a load spike on the (shared) machine hits every case alike
            for what, (path, chans) in cases.items():
                t0 = time.perf_counter()
                sizes[what] = len(get(path, chans))
                times[what].append(time.perf_counter() - t0)
                t0 = time.perf_counter()
                names = chans or [n for n in cols if n != ts.TIME]
                doc = b"".join(
                    stream.series_body(
                        owner="run_id", owner_id=rid, names=names, t0=None, t1=None, max_points=2000,
                        method="lttb", packed=path.endswith("packed"),
                    )
                )  # fmt: skip
                body[what].append(time.perf_counter() - t0)
                assert len(doc) == sizes[what]
        # the same request once the run has finished: its document is kept whole (stream.KEPT_VALUES)
        with session_scope() as s:
            done = s.get(Run, rid)
            assert done is not None
            done.status, done.finished_at, done.n_samples = "completed", utcnow(), len(cols[ts.TIME])
        page = f"default view ({len(plotted)} channels), packed (the page now)"
        built = get("timeseries/packed", plotted)
        kept: list[float] = []
        for _ in range(REPEAT):
            t0 = time.perf_counter()
            assert get("timeseries/packed", plotted) == built
            kept.append(time.perf_counter() - t0)
        q = {"max_points": 2000, "channels": ",".join(plotted)}
        plain = client.get(f"/api/v1/runs/{rid}/timeseries", params=q, headers=auth).json()
        packed = client.get(f"/api/v1/runs/{rid}/timeseries/packed", params=q, headers=auth).json()
    assert list(packed["channels"]) == plotted
    for name in plotted:
        for part in ("t_s", "values"):
            want = np.array([np.nan if x is None else x for x in plain["channels"][name][part]], dtype=np.float64)
            assert np.array_equal(_unpack(packed["channels"][name][part]).view(np.int64), want.view(np.int64))
    base = next(iter(cases))
    print()
    med = {what: statistics.median(t) for what, t in times.items()}
    doc = {what: statistics.median(t) for what, t in body.items()}
    for what in cases:
        print(
            f"[bench] series request (max_points=2000), {what}: {sizes[what] / 1e3:.0f} kB, median "
            f"{med[what] * 1e3:.1f} ms over the app (best {min(times[what]) * 1e3:.1f}), the document alone "
            f"{doc[what] * 1e3:.1f} ms; {sizes[base] / sizes[what]:.1f}x fewer bytes, {med[base] / med[what]:.1f}x "
            f"faster ({doc[base] / doc[what]:.1f}x the document) than {base}"
        )
    print(
        f"[bench] series request, {page}, the run finished (kept whole, asked again): median "
        f"{statistics.median(kept) * 1e3:.1f} ms over the app, {med[page] / statistics.median(kept):.1f}x faster "
        f"than built ({med[page] * 1e3:.1f} ms)"
    )
