"""The bench of a HIL worker (`uavsim worker --bench BENCH.yaml`): opened once per worker process.

The worker runs Celery's solo pool (one process, concurrency 1), so the bench's listener, the task and the
heartbeat thread share one process: runs fly through the bench's `FlightComputerLink` (`Bench.link`) on the
same run pipeline as software runs (`BenchHost.fly` is their `fly` step), and the heartbeat reports the
link state.

Link state: `connected` (a flight computer is attached), `listening` (waiting for one; before the first run
a TCP peer is accepted when the run starts), `lost` (the last run lost its flight computer and none has
connected since; the next run waits `connect_timeout_s` for a new one).
"""

import contextlib
import logging
import subprocess
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

from backend.core.config import get_settings
from sim_worker.engine.result import RunResult
from sim_worker.engine.run import run_flight
from sim_worker.hil.bench import Bench, BenchSpec, load_bench, spawn_virtual_fc
from sim_worker.hil.mavout import MavlinkOut
from sim_worker.hil.transport import parse_endpoint
from sim_worker.specs.results import EndReason
from sim_worker.specs.run import RunSpec
from sim_worker.specs.telemetry import TelemetryFrame

log = logging.getLogger("uavsim.worker")


class BenchHost:
    """A worker's bench: the listener, MAVLink out, the optional spawned `uavsim fcc`, the link state."""

    def __init__(self, spec: BenchSpec, *, spawn_fcc: bool = False) -> None:
        self.spec = spec
        self.bench = Bench(spec)
        self.pub = MavlinkOut(spec.mavlink_out, bind=spec.mavlink_out_bind) if spec.mavlink_out else None
        self.spawn_fcc = spawn_fcc
        self.proc: subprocess.Popen[bytes] | None = None
        self.lost = False
        self.lock = threading.Lock()
        self._ensure_fcc()

    @property
    def name(self) -> str:
        """The bench name (queue `hil.<name>`)."""
        return self.spec.name

    def link_state(self) -> str:
        """connected | listening | lost."""
        if bool(self.bench.state().get("connected")):
            return "connected"
        return "lost" if self.lost else "listening"

    def mavlink_out(self) -> str | None:
        """Where a ground station watches: the bound MAVLink-out port and the targets served."""
        if self.pub is None:
            return None
        host = parse_endpoint(self.spec.mavlink_out_bind).host
        targets = ",".join(self.spec.mavlink_out)
        return f"udp:{host}:{self.pub.port} -> {targets}"

    def info(self) -> dict[str, Any]:
        """What the worker registers: bench, protocol, endpoint, link state, MAVLink out."""
        ls = self.spec.link
        endpoint = ls.endpoint
        if ":" in endpoint and endpoint.split(":", 1)[0] in ("tcp", "udp"):
            endpoint = endpoint.rsplit(":", 1)[0] + f":{self.bench.port}"  # the bound port (e.g. for port 0)
        return {
            "bench": self.name,
            "protocol": ls.protocol,
            "endpoint": endpoint,
            "link_state": self.link_state(),
            "mavlink_out": self.mavlink_out(),
        }

    def _ensure_fcc(self) -> None:
        if self.spawn_fcc and (self.proc is None or self.proc.poll() is not None):
            if self.proc is not None:
                log.warning("bench %s: uavsim fcc exited (%s); restarting it", self.name, self.proc.returncode)
            self.proc = spawn_virtual_fc(self.bench.port)

    def fly(
        self,
        spec: RunSpec,
        *,
        tlog_path: Path,
        on_frame: Callable[[TelemetryFrame], None] | None,
        **kwargs: Any,
    ) -> RunResult:
        """Fly one run through the bench: its execution settings, its link, MAVLink out beside the live feed.

        The result's spec is the run as the bench flew it.
        """
        with self.lock:
            self._ensure_fcc()  # the bench reconnects before its next run
            flown = self.bench.run_spec(spec)
            pub = self.pub

            def frame(f: TelemetryFrame) -> None:
                if on_frame is not None:
                    on_frame(f)
                if pub is not None:
                    pub.on_frame(f)

            if pub is not None:
                pub.start_run(spec.id, spec=flown)
            ended = "error"
            try:
                result = run_flight(flown, link=self.bench.link(flown, tlog_path=tlog_path), on_frame=frame, **kwargs)
                ended = str(result.end_reason)
            except Exception:
                self.lost = not bool(self.bench.state().get("connected"))
                raise
            finally:
                if pub is not None:
                    with contextlib.suppress(OSError):
                        pub.end_run(ended)  # disarmed, standing by until the next run
            self.lost = result.end_reason is EndReason.link_lost
            return result

    def close(self) -> None:
        """Stop the spawned flight computer, MAVLink out and the listener."""
        if self.proc is not None and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
        if self.pub is not None:
            self.pub.close()
        self.bench.close()


_host: BenchHost | None = None


def open_bench(path: str | Path, *, spawn_fcc: bool = False) -> BenchHost:
    """Open this process's bench from its BenchSpec file (idempotent)."""
    global _host
    if _host is None:
        _host = BenchHost(load_bench(path), spawn_fcc=spawn_fcc)
    return _host


def current() -> BenchHost | None:
    """This process's bench, opening it from the settings (`UAVSIM_WORKER_BENCH_FILE`) on first use."""
    if _host is None:
        settings = get_settings()
        if settings.WORKER_BENCH_FILE:
            return open_bench(settings.WORKER_BENCH_FILE, spawn_fcc=settings.WORKER_SPAWN_FCC)
    return _host


def close_bench() -> None:
    """Close this process's bench."""
    global _host
    if _host is not None:
        _host.close()
        _host = None
