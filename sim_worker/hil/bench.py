"""Benches: a worker wired to a flight computer (link, protocol, channel map, pacing), and campaigns on it.

A `BenchSpec` (YAML, see `examples/hil-virtual.yaml`) names the bench, its link and the execution rates
its runs use; the backend feeds the bench from the `hil.<name>` queue. `run_bench_campaign` flies a
campaign run by run on one bench (a bench has one flight computer: runs are sequential), each run's
Parquet with its MAVLink `.tlog` beside it, MAVLink out to the ground stations listed.
"""

import json
import os
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator

from sim_worker.hil.channels import ChannelMap
from sim_worker.hil.transport import parse_endpoint
from sim_worker.specs.run import ExecutionSpec, RunSpec

HIL_EXECUTION = ExecutionSpec(fdm_rate_hz=250.0, fc_rate_hz=250.0, record_rate_hz=50.0, pacing="fast")


class LinkSpec(BaseModel):
    """How the worker reaches the bench's flight computer."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    protocol: Literal["px4", "ardupilot_json"] = "px4"
    endpoint: str = Field(
        default="tcp:0.0.0.0:4560",
        description="px4: tcp:HOST:PORT (listen), udp:HOST:PORT, serial:DEVICE:BAUD; ardupilot_json: udp:HOST:9002",
    )
    channel_map: ChannelMap = Field(default_factory=ChannelMap)
    link_timeout_s: Annotated[float, Field(gt=0.0, le=1.0)] = 0.5
    connect_timeout_s: Annotated[float, Field(gt=0.0, le=3600.0)] = 30.0
    ardupilot_mavlink: str | None = Field(
        default=None, description="ArduPilot's MAVLink port (e.g. tcp:127.0.0.1:5760) for SIM_* GPS parameters"
    )

    @field_validator("endpoint", "ardupilot_mavlink")
    @classmethod
    def _endpoint(cls, v: str | None) -> str | None:
        if v is not None:
            parse_endpoint(v)
        return v


class BenchSpec(BaseModel):
    """One bench: a worker, its link and its run settings."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    name: Annotated[str, Field(pattern=r"^[a-z0-9][a-z0-9_-]{0,62}$")]
    description: Annotated[str, Field(max_length=10_000)] = ""
    link: LinkSpec = Field(default_factory=LinkSpec)
    execution: ExecutionSpec = Field(default_factory=lambda: HIL_EXECUTION.model_copy())
    mavlink_out: list[str] = Field(default_factory=lambda: ["udp:127.0.0.1:14550"], max_length=16)
    mavlink_out_bind: str = "udp:0.0.0.0:14551"
    tlog: bool = True

    @field_validator("mavlink_out")
    @classmethod
    def _targets(cls, v: list[str]) -> list[str]:
        for t in v:
            parse_endpoint(t)
        return v

    @property
    def queue(self) -> str:
        """The queue the backend feeds this bench from."""
        return f"hil.{self.name}"


def load_bench(path: str | Path) -> BenchSpec:
    """A BenchSpec from YAML/JSON."""
    from sim_worker.campaign.load import read_spec_file

    return BenchSpec.model_validate(read_spec_file(str(path)))


class Bench:
    """An opened bench: the listener stays up between runs; one link per run."""

    def __init__(self, spec: BenchSpec) -> None:
        self.spec = spec
        ls = spec.link
        self.server: Any
        if ls.protocol == "px4":
            from sim_worker.hil.px4 import Px4SimServer

            self.server = Px4SimServer(
                ls.endpoint,
                channel_map=ls.channel_map,
                link_timeout_s=ls.link_timeout_s,
                connect_timeout_s=ls.connect_timeout_s,
            )
        else:
            from sim_worker.hil.ardupilot import ArduPilotJsonServer

            self.server = ArduPilotJsonServer(
                ls.endpoint,
                channel_map=ls.channel_map,
                link_timeout_s=ls.link_timeout_s,
                connect_timeout_s=ls.connect_timeout_s,
                mavlink=ls.ardupilot_mavlink,
            )

    @property
    def port(self) -> int:
        """The bound port."""
        return int(self.server.port)

    def state(self) -> dict[str, Any]:
        """Link state for the backend/UI."""
        return {
            "bench": self.spec.name,
            "protocol": self.spec.link.protocol,
            "endpoint": self.spec.link.endpoint,
            "connected": bool(self.server.connected),
        }

    def run_spec(self, spec: RunSpec) -> RunSpec:
        """The run as this bench flies it (its execution rates and pacing)."""
        return spec.model_copy(update={"execution": self.spec.execution})

    def link(self, spec: RunSpec, *, tlog_path: str | Path | None = None) -> Any:
        """The FlightComputerLink of one run."""
        return self.server.link(spec, tlog_path=tlog_path if self.spec.tlog else None)

    def close(self) -> None:
        """Stop listening."""
        self.server.close()


def spawn_virtual_fc(port: int, host: str = "127.0.0.1") -> subprocess.Popen[bytes]:
    """Start `uavsim fcc` against a px4 bench on this machine."""
    cmd = [sys.executable, "-m", "sim_worker.cli", "fcc", "--connect", f"tcp:{host}:{port}", "-q"]
    return subprocess.Popen(cmd, stdout=subprocess.DEVNULL)


def run_bench_campaign(
    campaign: Any,
    bench_spec: BenchSpec,
    *,
    out_dir: str | Path,
    spawn_fcc: bool = False,
    log: Callable[[str], Any] | None = None,
) -> dict[str, Any]:
    """Fly every run of `campaign` on the bench; write runs/<id>.parquet (+ .tlog) and summary.json."""
    from sim_worker.analysis.assess import assess_run
    from sim_worker.analysis.integrity import RunRefused
    from sim_worker.campaign.expand import expand_campaign
    from sim_worker.campaign.runner import RUNS_DIR, CampaignReport, write_run_parquet
    from sim_worker.engine.run import run_flight
    from sim_worker.hil.mavout import MavlinkOut
    from sim_worker.specs.common import Outcome
    from sim_worker.specs.results import Metrics, RunSummary

    say = log or (lambda _m: None)
    out = Path(out_dir)
    (out / RUNS_DIR).mkdir(parents=True, exist_ok=True)
    planned = sorted(expand_campaign(campaign), key=lambda r: not r.is_baseline)
    wall0 = time.perf_counter()
    bench = Bench(bench_spec)
    pub = MavlinkOut(bench_spec.mavlink_out, bind=bench_spec.mavlink_out_bind) if bench_spec.mavlink_out else None
    proc = spawn_virtual_fc(bench.port) if spawn_fcc else None
    baselines: dict[str, Any] = {}
    summaries: list[RunSummary] = []
    bench_runs: list[dict[str, Any]] = []
    try:
        for pr in planned:
            spec = bench.run_spec(pr.run)
            if proc is not None and proc.poll() is not None:
                proc = spawn_virtual_fc(bench.port)  # the bench reconnects before its next run
            t0 = time.perf_counter()
            tlog = out / RUNS_DIR / f"{pr.id}.tlog"
            error = None
            outcome, metrics = Outcome.error, Metrics()
            events: list[Any] = []
            extra: dict[str, Any] = {}
            try:
                if pub is not None:
                    pub.start_run(pr.id)
                res = run_flight(
                    spec, link=bench.link(spec, tlog_path=tlog), on_frame=pub.on_frame if pub else None
                )
                write_run_parquet(res, out / RUNS_DIR / f"{pr.id}.parquet")
                events = res.events
                extra = dict(res.extra)
                if pub is not None:
                    pub.text(f"run {pr.id} ended: {res.end_reason}")
                if res.end_reason == "link_lost":
                    error = f"flight-computer link lost at t={res.end_time_s:.2f} s"
                else:
                    if pr.is_baseline:
                        baselines[pr.id] = res
                    base = baselines.get(pr.baseline_id) if pr.baseline_id else None
                    outcome, metrics = assess_run(run=res, baseline=base, mission=spec.mission)
            except RunRefused as exc:  # flown, but not a flight outcome (analysis/integrity.py)
                error = exc.reason
            except Exception as exc:
                error = f"{type(exc).__name__}: {exc}"
            wall = time.perf_counter() - t0
            summaries.append(
                RunSummary(
                    id=pr.id,
                    fault=pr.fault,
                    phase=pr.phase,
                    seed=pr.run.seed,
                    repetition=pr.repetition,
                    baseline_id=pr.baseline_id,
                    outcome=outcome,
                    metrics=metrics,
                    events=events,
                    error=error,
                    wall_time_s=wall,
                    timeseries=f"{RUNS_DIR}/{pr.id}.parquet" if error is None else None,
                )
            )
            row = {"id": pr.id, "wall_time_s": wall, "tlog": f"{RUNS_DIR}/{tlog.name}", **extra}
            row["overrun_flag"] = bool(extra.get("overruns", 0.0))
            bench_runs.append(row)
            say(f"{pr.id}: {outcome.value}{' (' + error + ')' if error else ''} in {wall:.1f} s")
    finally:
        if proc is not None and proc.poll() is None:
            proc.terminate()
            proc.wait(timeout=10)
        if pub is not None:
            pub.close()
        bench.close()
    report = CampaignReport(spec=campaign, runs=summaries, out_dir=out, wall_time_s=time.perf_counter() - wall0)
    doc = report.to_json()
    doc["bench"] = {"spec": bench_spec.model_dump(mode="json"), "runs": bench_runs}
    tmp = out / "summary.json.tmp"
    tmp.write_text(json.dumps(doc, indent=2, default=str))
    os.replace(tmp, out / "summary.json")
    return doc

