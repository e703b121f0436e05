"""Scale on PostgreSQL (issue 14): campaigns of 35, 350, 3,500 and 10,000 stored runs, and how the API's campaign
routes grow with them. Figures printed, not asserted: database size per campaign size, and the median latency of
GET /campaigns, /runs?campaign_id= (first and last page), the campaign report as JSON (the fault x phase matrix
with every cell's figures and first runs) and the diagnosis scores, as a ratio to the 35-run campaign's. The report
and the diagnosis are also timed as built (the document cache cleared), which is what the first request after a
run of the campaign changed costs, and the diagnosis's very first request, which scores every run.

The rows are synthetic but shaped as the worker stores them: one real flight (fault run, assessed and analysed by
the pipeline) gives the metrics, analysis, events, run spec and series channels; the runs cycle through the
expanded plan of examples/random.yaml (real fault dicts and phases), outcomes spread over every class. Each run
stores the real 71 channels, but of the flight's first SERIES_S seconds only (a whole 5.4-min run is 1.3 MB: the
10,000-run campaign would be 13 GB, too much to write within the bench's time); the full-size figure is printed as
an extrapolation. Bulk inserts: runs by executemany, series and events copied server-side (INSERT ... SELECT)."""

import statistics
import time
from collections.abc import Callable
from datetime import timedelta
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from fastapi.testclient import TestClient
from sqlalchemy import func, insert, select, text
from support.flights import fly
from support.services import ADMIN_PASSWORD, configure, login
from support.timing import wall_times_s

from backend.campaigns.cache import document_cache
from backend.campaigns.models import Campaign
from backend.campaigns.service import CELL_RUNS
from backend.core.db import get_engine, session_scope, utcnow
from backend.main import create_app
from backend.runs.models import METRIC_COLUMNS, Run, RunEvent, RunSeries
from backend.timeseries import codec
from backend.timeseries import service as ts
from sim_worker.campaign.expand import expand_campaign
from sim_worker.campaign.load import load_campaign
from sim_worker.pipeline import analyse, assess
from sim_worker.specs.common import Outcome

pytestmark = pytest.mark.bench
SIZES = (35, 350, 3_500, 10_000)
SERIES_S = 2.0  # seconds of the real flight each synthetic run stores
REPEAT = 7
SPEC = Path(__file__).resolve().parents[2] / "examples" / "random.yaml"
OUTCOMES = [o.value for o in Outcome]


class Template:
    """What one real flight gives every synthetic run."""

    def __init__(self) -> None:
        spec = load_campaign(SPEC, max_runs=100_000)
        self.spec = spec.model_dump(mode="json")
        self.plan = expand_campaign(spec)
        self.reps = spec.repetitions
        flown = fly("gps.spoofing")
        outcome, metrics = assess(run=flown, baseline=None)
        analysis = analyse(run=flown, baseline=None, outcome=outcome, metrics=metrics)
        self.metrics = metrics.model_dump(mode="json")
        self.analysis = analysis.model_dump(mode="json") if analysis is not None else None
        self.events = [e.model_dump(mode="json") for e in flown.events]
        self.end_reason = flown.end_reason.value
        self.extra = dict(flown.extra) or None
        n = int(np.searchsorted(flown.columns["t_s"], SERIES_S))
        self.columns = {k: np.asarray(v)[:n] for k, v in flown.columns.items()}
        self.full_samples = int(flown.columns["t_s"].size)
        self.full_bytes = sum(
            len(codec.plan_encode(k, np.asarray(v), lossless=False)[1]) for k, v in flown.columns.items()
        )
        self.samples = n


def _rows(t: Template, campaign_id: int, n: int) -> list[dict[str, Any]]:
    """`n` completed runs cycling through the plan, repetition numbers running on, outcomes over every class."""
    now = utcnow()
    rows = []
    for i in range(n):
        p = t.plan[i % len(t.plan)]
        rep = (i // len(t.plan)) * t.reps + p.repetition
        metrics = dict(t.metrics)
        metrics["miss_distance_m"] = float(metrics.get("miss_distance_m") or 0.0) + (i % 97) * 0.5
        row: dict[str, Any] = {
            "campaign_id": campaign_id,
            "key": f"{p.id}-b{i // len(t.plan)}",
            "is_baseline": p.is_baseline,
            "fault_id": p.fault["id"] if p.fault else None,
            "fault": p.fault,
            "phase": p.phase,
            "repetition": rep,
            "seed": int(p.run.seed) + i,
            "spec": p.run.model_dump(mode="json"),
            "status": "completed",
            "attempt": 1,
            "task_id": f"task-{campaign_id}-{i}",
            "worker_name": f"worker-{i % 8}",
            "queued_at": now - timedelta(seconds=60),
            "started_at": now - timedelta(seconds=50),
            "alive_at": now - timedelta(seconds=1),
            "finished_at": now,
            "wall_time_s": 12.5,
            "end_reason": t.end_reason,
            "n_samples": t.samples,
            "outcome": Outcome.nominal.value if p.is_baseline else OUTCOMES[(i * 7 + rep) % len(OUTCOMES)],
            "metrics": metrics,
            "analysis": None if p.is_baseline else t.analysis,
            "extra": t.extra,
            "event_seq": len(t.events),
        }
        row.update({m: metrics.get(m) for m in METRIC_COLUMNS})
        rows.append(row)
    return rows


def build_campaign(t: Template, n: int) -> tuple[int, float]:
    """A completed `n`-run campaign stored as the worker stores one; its id and the build time."""
    t0 = time.perf_counter()
    with session_scope() as s:
        c = Campaign(name=f"scale-{n}", spec=t.spec, n_runs=n, status="completed", started_at=utcnow())
        s.add(c)
        s.flush()
        cid = c.id
        rows = _rows(t, cid, n)
        baselines = [r for r in rows if r["is_baseline"]]
        ids = s.scalars(insert(Run).returning(Run.id, sort_by_parameter_order=True), baselines).all()
        by_rep = {r["repetition"]: i for r, i in zip(baselines, ids, strict=True)}
        faulted = [r for r in rows if not r["is_baseline"]]
        for r in faulted:  # each fault run against its repetition's baseline, as the expansion links them
            r["baseline_run_id"] = by_rep.get(r["repetition"])
        s.execute(insert(Run), faulted)
        first = s.scalar(select(func.min(Run.id)).where(Run.campaign_id == cid, Run.is_baseline.is_(False)))
        ts.store_columns(session=s, run_id=first, columns=t.columns)
        s.execute(
            insert(RunEvent),
            [
                {
                    "run_id": first,
                    "seq": k,
                    "t_s": e["t_s"],
                    "kind": e["kind"],
                    "name": e["name"],
                    "reason": e["reason"],
                    "data": e["data"],
                }
                for k, e in enumerate(t.events)
            ],
        )
        for table, cols in (
            ("run_series", "channel, dtype, codec, n, vmin, vmax, data"),
            ("run_events", "seq, t_s, kind, name, reason, data"),
        ):
            picked = ", ".join("x." + k for k in cols.split(", "))
            s.execute(
                text(
                    f"INSERT INTO {table} (run_id, {cols}) SELECT r.id, {picked} FROM runs r CROSS JOIN {table} x "
                    "WHERE r.campaign_id = :c AND r.id <> :first AND x.run_id = :first"
                ),
                {"c": cid, "first": first},
            )
    # as autovacuum leaves a table that stopped growing: statistics and visibility map current
    with get_engine().connect().execution_options(isolation_level="AUTOCOMMIT") as conn:
        conn.execute(text("VACUUM ANALYZE runs, run_series, run_events"))
    return cid, time.perf_counter() - t0


def _median_ms(f: Callable[[], Any]) -> float:
    return statistics.median(wall_times_s(f, repeat=REPEAT)) * 1e3


def _sizes() -> dict[str, int]:
    with session_scope() as s:
        out = {
            name: int(s.scalar(text(f"SELECT pg_total_relation_size('{name}')")))
            for name in ("runs", "run_series", "run_events")
        }
        out["database"] = int(s.scalar(text("SELECT pg_database_size(current_database())")))
        out["series_data"] = int(s.scalar(select(func.sum(func.octet_length(RunSeries.data)))) or 0)
    return out


def test_campaign_routes_from_35_to_10000_runs(pg_url: str, monkeypatch: pytest.MonkeyPatch) -> None:
    configure(monkeypatch, pg_url)
    t0 = time.perf_counter()
    t = Template()
    print(f"\n[scale] template flight {time.perf_counter() - t0:.1f} s; {len(t.plan)} planned runs cycled")
    routes: dict[str, Callable[[int, int], str]] = {
        "GET /campaigns": lambda cid, n: "/api/v1/campaigns",
        "runs page 1": lambda cid, n: f"/api/v1/runs?campaign_id={cid}",
        "runs last page": lambda cid, n: f"/api/v1/runs?campaign_id={cid}&offset={max(n - 100, 0)}",
        "report (matrix)": lambda cid, n: f"/api/v1/campaigns/{cid}/report",
        "diagnosis": lambda cid, n: f"/api/v1/campaigns/{cid}/diagnosis",
    }
    # built per request, not served from the document cache (backend/campaigns/cache.py): what the first request
    # after a run of the campaign changed costs, measured REPEAT times with the cache cleared; the diagnosis then
    # scores from the runs' kept cases (runs/service.py), and its very first request, every run scored, once
    cold: dict[str, dict[int, float]] = {"report (matrix)": {}, "diagnosis": {}, "diagnosis, first": {}}
    curve: dict[str, dict[int, float]] = {r: {} for r in routes}
    report_kb: dict[int, float] = {}
    with TestClient(create_app()) as client:
        auth = login(client, "admin", ADMIN_PASSWORD)
        for n in SIZES:
            cid, build_s = build_campaign(t, n)
            before = _sizes()
            for name, url in routes.items():
                path = url(cid, n)
                document_cache().clear()
                t_first = time.perf_counter()
                r = client.get(path, headers=auth)
                t_first = time.perf_counter() - t_first
                assert r.status_code == 200, (path, r.text[:300])
                body = r.json()
                if name == "report (matrix)":  # every fault run is in one cell, once; each cell lists its first
                    report_kb[n] = len(r.content) / 1e3
                    cells = [c for row in body["cells"].values() for c in row.values()]
                    assert sum(c["n_runs"] for c in cells) + body["n_baselines"] == n
                    assert all(len(c["runs"]) == min(c["n_runs"], CELL_RUNS) for c in cells)
                    assert len(body["baselines"]) == min(body["n_baselines"], CELL_RUNS)
                if name == "diagnosis":
                    assert body["campaign_id"] == cid
                    cold["diagnosis, first"][n] = t_first * 1e3
                if name in cold:

                    def built(p: str = path) -> None:
                        document_cache().clear()
                        client.get(p, headers=auth)

                    cold[name][n] = _median_ms(built)
                elif name.startswith("runs"):
                    assert body["total"] == n and body["items"]
                curve[name][n] = _median_ms(lambda p=path: client.get(p, headers=auth))  # type: ignore[misc]
            per_run = before["series_data"] / max(sum(SIZES[: SIZES.index(n) + 1]), 1)
            print(
                f"[scale] {n:>6} runs built in {build_s:5.1f} s; database {before['database'] / 1e6:7.1f} MB "
                f"(runs {before['runs'] / 1e6:.1f}, run_series {before['run_series'] / 1e6:.1f}, run_events "
                f"{before['run_events'] / 1e6:.1f} MB); series {per_run / 1e3:.1f} kB per stored run "
                f"({SERIES_S:.0f} s of {t.full_samples / 50:.0f} s)"
            )
    print("[scale] median latency, ms (ratio to the 35-run campaign; issue goal <= 2x at 10,000)")
    print(f"[scale] {'route':<25}" + "".join(f"{n:>19}" for n in SIZES))
    rows = {**curve, **{f"{name}, built" if "," not in name else name: by_n for name, by_n in cold.items()}}
    for name, by_n in rows.items():
        base = by_n[SIZES[0]]
        print(f"[scale] {name:<25}" + "".join(f"{ms:>10.1f} ({ms / base:5.1f}x)" for ms in by_n.values()))
    print("[scale] report body, kB: " + ", ".join(f"{n} runs {kb:,.0f}" for n, kb in report_kb.items()))
    full = t.full_bytes  # a fault run's whole flight by the storage plan
    print(f"[scale] with whole-flight series ({full / 1e6:.2f} MB a run) 10,000 runs store {full * 1e4 / 1e9:.1f} GB")
    print(f"[scale] whole bench {time.perf_counter() - t0:.0f} s")
