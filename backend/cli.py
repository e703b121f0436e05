"""The `uavsim` command: the simulation core's CLI plus `serve`, `worker`, `users create`, `campaign submit`.

Point the `uavsim` entry point at `backend.cli:app`.
"""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Annotated, Any

import typer

from backend.campaigns.models import FinalCampaignStatus
from sim_worker import compiled
from sim_worker.cli.main import (
    EXIT_BAD_INPUT,
    EXIT_FAIL_ON,
    EXIT_OK,
    EXIT_RUN_ERROR,
    FailOn,
    app,
    campaign_app,
)
from sim_worker.specs.common import OUTCOME_SEVERITY, Outcome

users_app = typer.Typer(help="Manage platform users.", no_args_is_help=True)
app.add_typer(users_app, name="users")

EXIT_SERVER = 4  # the server refused the request or could not be reached
FINAL = {s.value for s in FinalCampaignStatus}


def _err(message: str, code: int) -> typer.Exit:
    print(f"error: {' '.join(message.split())}", file=sys.stderr, flush=True)
    return typer.Exit(code)


def _reset() -> None:
    from backend.core.db import reset_caches

    reset_caches()


def _declare_embedded_queue(queue: str) -> None:
    """Create the embedded broker's queue row before the worker pool and the API race to: kombu's SQLAlchemy
    transport handles a lost race (UNIQUE kombu_queue.name) with neither a retry nor a rollback."""
    from backend.taskqueue.celery_app import make_celery

    with make_celery().connection_for_write() as conn:
        conn.default_channel.queue_declare(queue=queue)


def _celery_argv(
    *, queue: str, concurrency: int, name: str, loglevel: str = "WARNING", pool: str = "prefork"
) -> list[str]:
    return [
        "worker",
        "-Q",
        queue,
        "--concurrency",
        str(concurrency),
        "--pool",
        pool,
        "-n",
        name,
        "--loglevel",
        loglevel,
        "--without-gossip",
        "--without-mingle",
    ]


def _exit_on_sigterm(signum: int, frame: Any) -> None:
    raise SystemExit(128 + signum)


@app.command("serve")
def serve(
    host: Annotated[str, typer.Option(help="address to listen on")] = "127.0.0.1",
    port: Annotated[int, typer.Option(help="port to listen on")] = 8000,
    workers: Annotated[int, typer.Option("--workers", "-j", help="local worker processes (0: none)")] = -1,
    migrate: Annotated[bool, typer.Option(help="migrate the database at start")] = True,
    api_workers: Annotated[
        int,
        typer.Option("--api-workers", min=1, max=64, help="API processes (more than 1 needs PostgreSQL and Redis)"),
    ] = 1,
) -> None:
    """API + UI + a local worker pool. Embedded default: SQLite and no Redis (UAVSIM_DATABASE_URL)."""
    import uvicorn

    from backend.core.config import get_settings
    from backend.core.migrate import upgrade
    from backend.duties import start_duties

    settings = get_settings()
    if api_workers > 1 and (settings.embedded or settings.DATABASE_URL.startswith("sqlite")):
        # the embedded live hub and the SQLite broker live in one process (docs/deploy.md "API processes")
        raise typer.BadParameter(
            "more than 1 needs PostgreSQL and Redis (UAVSIM_DATABASE_URL, UAVSIM_REDIS_URL)",
            param_hint="'--api-workers'",
        )
    Path(settings.DATA_DIR).mkdir(parents=True, exist_ok=True)
    if migrate:
        upgrade(settings.DATABASE_URL)
    shown = "127.0.0.1" if host in ("0.0.0.0", "::") else host
    os.environ.setdefault("UAVSIM_API_URL", f"http://{shown}:{port}")
    _reset()
    n = workers if workers >= 0 else max(1, (os.cpu_count() or 2))
    child: subprocess.Popen[bytes] | None = None
    if n > 0:
        if settings.broker_url.startswith("sqla+"):
            _declare_embedded_queue("sitl")
        argv = _celery_argv(queue="sitl", concurrency=n, name=f"local-{os.getpid()}@%h")
        child = subprocess.Popen(
            [sys.executable, "-m", "celery", "-A", "backend.taskqueue.celery_app:celery_app", *argv],
            env={**os.environ},
        )
    mode = "embedded (SQLite broker, no Redis)" if settings.embedded else f"Redis {settings.REDIS_URL}"
    print(
        f"uavsim: serving on http://{shown}:{port}  (database {settings.DATABASE_URL}; {mode}; {n} workers; "
        f"{api_workers} API processes; run engine {compiled.describe()})"
    )
    if not settings.ADMIN_PASSWORD:
        print("uavsim: no UAVSIM_ADMIN_PASSWORD set; create a user with `uavsim users create`")
    # uvicorn re-raises a captured SIGTERM after its graceful shutdown; with the default handler that kills
    # this process on the spot and orphans the local worker pool, so turn it into SystemExit to reach `finally`
    signal.signal(signal.SIGTERM, _exit_on_sigterm)
    duties = None
    try:
        if api_workers == 1:
            uvicorn.run("backend.main:app", host=host, port=port, log_level="warning")
        else:
            # the duties run once, here; the worker processes (spawned, so they read this environment) serve
            duties = start_duties(viewer_from_redis=True)
            os.environ["UAVSIM_API_PRIMARY"] = "false"
            if not duties.viewer:
                os.environ["UAVSIM_VISER_PORT"] = "0"
            uvicorn.run("backend.main:app", host=host, port=port, log_level="warning", workers=api_workers)
    finally:
        if duties is not None:
            duties.stop()
        if child is not None:
            child.terminate()
            try:
                child.wait(timeout=20)
            except subprocess.TimeoutExpired:
                child.kill()


@app.command("worker")
def worker(
    queue: Annotated[str, typer.Option(help="queue to consume: sitl or hil.<bench>")] = "sitl",
    concurrency: Annotated[int, typer.Option("--concurrency", "-c", min=1, help="runs in parallel")] = 1,
    name: Annotated[str | None, typer.Option(help="worker name (default: <queue>-<pid>@host)")] = None,
    loglevel: Annotated[str, typer.Option(help="Celery log level")] = "INFO",
    bench: Annotated[
        str | None,
        typer.Option(help="a BenchSpec file: fly runs of queue hil.<bench name> through this bench's link"),
    ] = None,
    spawn_fcc: Annotated[
        bool, typer.Option("--spawn-fcc", help="with --bench: start (and restart before each run) `uavsim fcc`")
    ] = False,
) -> None:
    """A simulation worker consuming runs from the broker (Redis in production: UAVSIM_REDIS_URL).

    With --bench the worker is the bench's HIL worker: one process (Celery solo pool, concurrency 1)
    consuming only hil.<bench>, registered with its link and its link state.
    """
    pool = "prefork"
    if bench is not None:
        from sim_worker.campaign.load import SpecError
        from sim_worker.hil.bench import load_bench

        try:
            bspec = load_bench(bench)
        except (SpecError, ValueError, OSError) as exc:
            raise _err(f"--bench {bench}: {exc}", EXIT_BAD_INPUT) from None
        if queue not in ("sitl", bspec.queue):
            raise _err(f"--queue {queue}: bench {bspec.name!r} consumes {bspec.queue}", EXIT_BAD_INPUT)
        queue, concurrency, pool = bspec.queue, 1, "solo"
        os.environ["UAVSIM_WORKER_BENCH_FILE"] = str(Path(bench).resolve())
        os.environ["UAVSIM_WORKER_SPAWN_FCC"] = "true" if spawn_fcc else "false"
    elif spawn_fcc:
        raise _err("--spawn-fcc: needs --bench", EXIT_BAD_INPUT)
    if queue != "sitl" and not queue.startswith("hil."):
        raise _err(f"--queue: expected sitl or hil.<bench>, got {queue!r}", EXIT_BAD_INPUT)
    if queue.startswith("hil."):
        os.environ["UAVSIM_WORKER_KIND"] = "hil"
        os.environ["UAVSIM_WORKER_BENCH"] = queue[4:]
    _reset()
    from backend.taskqueue.celery_app import celery_app

    if bench is not None:
        from backend.taskqueue.bench import current

        try:
            current()  # open the listener now: a busy port is an error at start, not at the first run
        except OSError as exc:
            raise _err(f"--bench {bench}: {exc}", EXIT_BAD_INPUT) from None
    argv = _celery_argv(
        queue=queue, concurrency=concurrency, name=name or f"{queue}-{os.getpid()}@%h", loglevel=loglevel, pool=pool
    )
    print(f"uavsim: worker on {queue}, {concurrency} processes; run engine {compiled.describe()}", flush=True)
    celery_app.worker_main(argv)


@users_app.command("create")
def users_create(
    username: Annotated[str, typer.Argument(help="login name")],
    role: Annotated[str, typer.Option(help="admin, operator or viewer")] = "operator",
    password: Annotated[
        str | None, typer.Option(help="password (prompted when absent)", envvar="UAVSIM_NEW_PASSWORD")
    ] = None,
) -> None:
    """Create a user in the configured database."""
    from backend.auth import service
    from backend.auth.models import Role
    from backend.core.db import session_scope
    from backend.core.errors import APIError

    try:
        r = Role(role)
    except ValueError:
        raise _err(f"--role: expected admin, operator or viewer, got {role!r}", EXIT_BAD_INPUT) from None
    if password is None:
        password = typer.prompt("password", hide_input=True, confirmation_prompt=True)
    if len(password) < 8:
        raise _err("--password: at least 8 characters", EXIT_BAD_INPUT)
    try:
        with session_scope() as s:
            service.create_user(session=s, username=username, password=password, role=r)
    except APIError as exc:
        raise _err(f"{exc.field}: {exc.message}", EXIT_BAD_INPUT) from None
    print(f"created {r.value} {username}")


def _api_error(r: Any) -> str:
    try:
        return str(r.json().get("detail"))
    except Exception:
        return f"HTTP {r.status_code}"


@campaign_app.command("submit")
def campaign_submit(
    spec: Annotated[str, typer.Argument(help="campaign spec, YAML or JSON")],
    server: Annotated[str, typer.Option(help="platform address", envvar="UAVSIM_SERVER")] = "http://127.0.0.1:8000",
    token: Annotated[str | None, typer.Option(help="API token or JWT", envvar="UAVSIM_TOKEN")] = None,
    username: Annotated[str | None, typer.Option(help="log in instead of a token")] = None,
    password: Annotated[str | None, typer.Option(envvar="UAVSIM_PASSWORD")] = None,
    queue: Annotated[str, typer.Option(help="sitl or hil.<bench>")] = "sitl",
    wait: Annotated[bool, typer.Option("--wait", help="wait for the campaign to finish")] = False,
    fail_on: Annotated[FailOn | None, typer.Option("--fail-on", help="exit 3 when a run is this bad or worse")] = None,
    timeout: Annotated[float, typer.Option(help="give up waiting after this many seconds")] = 3600.0,
    quiet: Annotated[bool, typer.Option("--quiet", "-q")] = False,
) -> None:
    """Submit a campaign to a platform over REST and start it; with --wait, follow it to the end."""
    import httpx

    from sim_worker.campaign.load import SpecError, campaign_from_data, read_spec_file

    try:
        data = read_spec_file(spec)
        campaign_from_data(data)
    except SpecError as exc:
        raise _err(exc.with_source(spec).line() if not exc.source else exc.line(), EXIT_BAD_INPUT) from None
    client = httpx.Client(base_url=server.rstrip("/"), timeout=30.0)
    try:
        if token is None and username:
            r = client.post("/api/v1/auth/token", data={"username": username, "password": password or ""})
            if r.status_code != 200:
                raise _err(f"login: {_api_error(r)}", EXIT_SERVER)
            token = r.json()["access_token"]
        headers = {"Authorization": f"Bearer {token}"} if token else {}
        r = client.post("/api/v1/campaigns", json=data, params={"queue": queue, "start": "true"}, headers=headers)
        if r.status_code != 201:
            code = EXIT_BAD_INPUT if r.status_code == 422 else EXIT_SERVER
            raise _err(f"{spec}: {_api_error(r)}", code)
        c = r.json()
        cid = c["id"]
        if not quiet:
            print(f"campaign {cid} submitted ({c['n_runs']} runs): {server.rstrip('/')}/api/v1/campaigns/{cid}")
        if not wait:
            raise typer.Exit(EXIT_OK)
        c = _follow(client, headers, cid, timeout=timeout, quiet=quiet)
        report = client.get(f"/api/v1/campaigns/{cid}/report", headers=headers).json()
    except httpx.HTTPError as exc:
        raise _err(f"--server {server}: {exc}", EXIT_SERVER) from None
    if not quiet:
        print(json.dumps({"status": c["status"], "matrix": report.get("matrix", {})}, indent=2))
    if c["status"] not in FINAL:
        raise _err(f"campaign {cid} still {c['status']} after {timeout:g} s", EXIT_RUN_ERROR)
    outcomes: dict[str, int] = c["progress"].get("outcomes", {})
    if c["status"] != "completed" or outcomes.get("error"):
        raise _err(f"campaign {cid} {c['status']}", EXIT_RUN_ERROR)
    if fail_on is not None:
        limit = OUTCOME_SEVERITY[Outcome(fail_on.value)]
        severity = {o.value: n for o, n in OUTCOME_SEVERITY.items()}
        bad = {o: n for o, n in outcomes.items() if severity.get(o, -1) >= limit}
        if bad:
            raise _err(f"--fail-on {fail_on.value}: {bad}", EXIT_FAIL_ON)
    raise typer.Exit(EXIT_OK)


def _follow(client: Any, headers: dict[str, str], cid: int, *, timeout: float, quiet: bool) -> dict[str, Any]:
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    deadline = time.monotonic() + timeout
    with Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        disable=quiet,
        transient=False,
    ) as bar:
        task = bar.add_task(f"campaign {cid}", total=None)
        while True:
            c: dict[str, Any] = client.get(f"/api/v1/campaigns/{cid}", headers=headers).json()
            p = c["progress"]
            bar.update(task, total=p["total"], completed=p["done"], description=f"campaign {cid} {c['status']}")
            if c["status"] in FINAL or time.monotonic() > deadline:
                return c
            time.sleep(1.0)


__all__ = ["EXIT_FAIL_ON", "EXIT_OK", "EXIT_RUN_ERROR", "EXIT_SERVER", "app"]


if __name__ == "__main__":
    app()
