"""`uavsim serve --api-workers N` (production: PostgreSQL + Redis): N processes serve the API, the duties (first
admin, sweep, 3D viewer) run once in the supervisor, and every process agrees on the 3D viewer's views
(docs/deploy.md "API processes")."""

import subprocess
from pathlib import Path

import httpx
import pytest
from support.net import free_port
from support.serve import UAVSIM, Service
from support.services import ADMIN_PASSWORD

SPEC = {
    "name": "two-api",
    "mission": "short",
    "seed": 4,
    "phases": ["level"],
    "faults": [{"id": "imu.bias"}],
    "execution": {"record_rate_hz": 25},
}


def _children(pid: int) -> list[int]:
    """Direct children of `pid` that run Python code spawned by multiprocessing (uvicorn's worker processes)."""
    out = []
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit():
            continue
        try:
            ppid = int((proc / "stat").read_text().rsplit(")", 1)[1].split()[1])
            cmd = (proc / "cmdline").read_bytes().replace(b"\0", b" ")
        except OSError:
            continue
        if ppid == pid and b"multiprocessing.spawn" in cmd and b"resource_tracker" not in cmd:
            out.append(int(proc.name))
    return out


def _cpu_ticks(pid: int) -> int:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return int(fields[11]) + int(fields[12])  # utime + stime


def test_two_api_processes_serve_one_platform(tmp_path: Path) -> None:
    port = free_port()
    svc = Service("postgresql", tmp_path, serve_args=("--api-workers", "2"), env={"UAVSIM_VISER_PORT": str(port)})
    try:
        workers = _children(svc.serve.pid)
        assert len(workers) == 2, (workers, svc.logs())
        before = {p: _cpu_ticks(p) for p in workers}
        # fresh connections: the kernel hands them to either process; every process answers the same
        seen_viewer: set[object] = set()
        c = svc.http.post("/api/v1/campaigns", json=SPEC, params={"start": "true"}, headers=svc.admin)
        assert c.status_code == 201, c.text
        done = svc.wait_campaign(c.json()["id"], timeout=240)
        assert done["status"] == "completed", done
        rid = svc.http.get("/api/v1/runs", params={"campaign_id": done["id"]}, headers=svc.admin).json()["items"][0][
            "id"
        ]
        view = httpx.post(f"{svc.base}/api/v1/viewer/runs/{rid}", headers=svc.admin).json()
        assert view["run_id"] == rid
        vid = view["view_id"]
        for i in range(150):
            with httpx.Client(base_url=svc.base, headers=svc.admin) as fresh:
                if i == 75:  # the replay cursor moved through whichever process
                    assert fresh.put(f"/api/v1/viewer/views/{vid}/cursor", json={"t_s": 3.5}).status_code == 200
                st = fresh.get(f"/api/v1/viewer/views/{vid}").json()
                seen_viewer.add((st["running"], st["run_id"], st["t_s"]))
                assert fresh.get("/api/v1/users").status_code == 200
        # the supervisor's viewer's views, opened and moved from whichever process
        assert seen_viewer == {(True, rid, None), (True, rid, 3.5)}
        page = httpx.get(f"{svc.base}/api/v1/viewer/3d/", headers=svc.admin)
        assert page.status_code == 200 and "viser" in page.text.lower()
        grew = [p for p in workers if _cpu_ticks(p) > before[p]]
        assert sorted(grew) == sorted(workers), "both API processes served requests"
        users = svc.http.get("/api/v1/users", headers=svc.admin).json()
        items = users["items"] if isinstance(users, dict) else users
        assert [u["username"] for u in items].count("admin") == 1  # the first admin created once
    finally:
        svc.close()


@pytest.mark.parametrize("db", ["sqlite"])
def test_several_api_processes_on_the_embedded_default_are_refused(tmp_path: Path, db: str) -> None:
    env = {"UAVSIM_DATABASE_URL": f"{db}:///{tmp_path}/x.db", "UAVSIM_REDIS_URL": "", "UAVSIM_DATA_DIR": str(tmp_path)}
    import os

    r = subprocess.run(
        [UAVSIM, "serve", "--api-workers", "2", "--workers", "0"],
        env={**{k: v for k, v in os.environ.items() if not k.startswith("UAVSIM_")}, **env},
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 2
    assert "--api-workers" in r.stderr and "PostgreSQL and Redis" in r.stderr
    assert "Traceback" not in r.stderr
    assert not (tmp_path / "x.db").exists()  # refused before anything was set up
    assert ADMIN_PASSWORD  # the harness's admin password is what the other test signs in with
