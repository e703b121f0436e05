"""50 API clients against the production set-up (`uavsim serve` on PostgreSQL + Redis, one `uavsim worker`), with one
and with two API processes (`--api-workers`),
printed as ratios against one client on the same server in the same run (issue 11, "load bench").

Each client loops over what a browser or a script asks for: the campaign list, a campaign's detail, report
and runs, a run's detail and a decimated series. Latency is measured per request from the client side.
"""

import asyncio
import time
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest
from support.serve import Service

SPEC: dict[str, Any] = {
    "name": "load",
    "mission": "short",
    "seed": 5,
    "phases": ["level"],
    "onset_offset_s": 5.0,
    "faults": [{"id": "servo.damage"}, {"id": "imu.bias"}],
    "execution": {"record_rate_hz": 25},
}
DURATION_S = 15.0


async def _client(http: httpx.AsyncClient, paths: list[str], until: float, out: list[Any]) -> None:
    async with http:
        i = 0
        while time.monotonic() < until:
            path = paths[i % len(paths)]
            i += 1
            t0 = time.perf_counter()
            try:
                r = await http.get(path)
                ok = r.status_code == 200
            except httpx.HTTPError:
                ok = False
            out.append((time.perf_counter() - t0, ok, path.split("?")[0]))


def _load(
    base: str, headers: dict[str, str], paths: list[str], clients: int
) -> tuple[np.ndarray, int, dict[str, float]]:
    out: list[Any] = []

    async def main() -> None:
        # every client made before the clock starts: making one loads a TLS context (tens of ms of the load
        # generator's CPU), and 50 made while the first requests were in flight put seconds on those requests
        https = [httpx.AsyncClient(base_url=base, headers=headers, timeout=30) for _ in range(clients)]
        until = time.monotonic() + DURATION_S
        # each client starts at another place in the mix, so the mix is spread across clients at every moment
        await asyncio.gather(
            *(
                _client(http, paths[k % len(paths) :] + paths[: k % len(paths)], until, out)
                for k, http in enumerate(https)
            )
        )

    asyncio.run(main())
    lat = np.array([x for x, _, _ in out])
    by_path = {p: float(np.median([x for x, _, q in out if q == p])) * 1e3 for p in {q for _, _, q in out}}
    return lat, sum(1 for _, ok, _ in out if not ok), by_path


def _measure(tmp: Path, api_workers: int) -> dict[str, Any]:
    """Fly a small campaign, then load its routes from 1 and from 50 clients."""
    svc = Service("postgresql", tmp, serve_args=("--api-workers", str(api_workers)))
    try:
        c = svc.http.post("/api/v1/campaigns", json=SPEC, params={"start": "true"}, headers=svc.admin).json()
        done = svc.wait_campaign(c["id"], timeout=300)
        assert done["status"] == "completed", done
        runs = svc.http.get("/api/v1/runs", params={"campaign_id": c["id"]}, headers=svc.admin).json()["items"]
        rid = runs[-1]["id"]
        paths = [
            "/api/v1/campaigns",
            f"/api/v1/campaigns/{c['id']}",
            f"/api/v1/campaigns/{c['id']}/report",
            f"/api/v1/runs?campaign_id={c['id']}",
            f"/api/v1/runs/{rid}",
            f"/api/v1/runs/{rid}/timeseries?channels=alt_m,roll_rad,pitch_rad,airspeed_mps&max_points=1000",
        ]
        one, one_err, _ = _load(svc.base, svc.admin, paths, 1)
        many, many_err, by_path = _load(svc.base, svc.admin, paths, 50)
    finally:
        svc.close()
    assert len(one) > 10 and len(many) > 10
    return {"one": one, "one_err": one_err, "many": many, "many_err": many_err, "by_path": by_path}


@pytest.mark.bench
def test_fifty_clients_against_one(tmp_path: Path) -> None:
    for api_workers in (1, 2):
        (tmp := tmp_path / f"api{api_workers}").mkdir()
        m = _measure(tmp, api_workers)
        one, many, many_err = m["one"], m["many"], m["many_err"]
        p50_1, p99_1 = np.percentile(one * 1e3, [50, 99])
        p50_n, p99_n = np.percentile(many * 1e3, [50, 99])
        print(
            f"\nAPI load, {DURATION_S:.0f} s each, {api_workers} API process(es) on PostgreSQL + Redis: "
            f"1 client {len(one) / DURATION_S:.0f} req/s, p50 {p50_1:.1f} ms, p99 {p99_1:.1f} ms, "
            f"{m['one_err']} errors; 50 clients {len(many) / DURATION_S:.0f} req/s, p50 {p50_n:.1f} ms, "
            f"p99 {p99_n:.1f} ms, {many_err} errors ({many_err / len(many):.2%}); p99 50/1 {p99_n / p99_1:.1f}x, "
            f"throughput 50/1 {len(many) / len(one):.2f}x (target p99 <= 500 ms); p50 per route at 50 clients: "
            + ", ".join(f"{p} {ms:.0f} ms" for p, ms in sorted(m["by_path"].items(), key=lambda kv: -kv[1]))
        )
        assert many_err == 0
