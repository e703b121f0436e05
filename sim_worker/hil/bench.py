"""Benches: a worker wired to a flight computer (link, protocol, channel map, pacing), and campaigns on it.

A `BenchSpec` (YAML, see `examples/hil-virtual.yaml`) names the bench, its link and the execution rates
its runs use; the backend feeds the bench from the `hil.<name>` queue. `run_bench_campaign` flies a
campaign run by run on one bench (a bench has one flight computer: runs are sequential), each run's
Parquet with its MAVLink `.tlog` beside it, MAVLink out to the ground stations listed.
"""

import subprocess
import sys
import time
from collections.abc import Callable, Iterable
from functools import partial
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from sim_worker.campaign.expand import PlannedRun, expand_campaign
from sim_worker.campaign.output import prepare, relative, run_file, write_summary
from sim_worker.campaign.report import CampaignReport, summary_of
from sim_worker.engine.parquet import write_run_parquet
from sim_worker.engine.result import RunResult
from sim_worker.engine.run import run_flight
from sim_worker.hil.ardupilot_spec import ArduPilotSpec
from sim_worker.hil.channels import ChannelMap
from sim_worker.hil.mavout import MavlinkOut
from sim_worker.hil.transport import parse_endpoint
from sim_worker.pipeline import Fly, RunRecord, Store, run_pipeline
from sim_worker.specs.campaign import CampaignSpec
from sim_worker.specs.results import RunSummary
from sim_worker.specs.run import ExecutionSpec, RunSpec

RESEND_PERIOD_S = 1.1  # ArduPilot resends an unanswered frame after this (hil/ardupilot.py)
DEFAULT_LINK_TIMEOUT_S = 3.0
HIL_EXECUTION = ExecutionSpec(fdm_rate_hz=250.0, fc_rate_hz=250.0, record_rate_hz=50.0, pacing="fast")


PX4_LINK_TIMEOUT_S = 0.5
PX4_LINK_TIMEOUT_MAX_S = 1.0


class LinkSpec(BaseModel):
    """How the worker reaches the bench's flight computer."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    protocol: Literal["px4", "ardupilot_json"] = "px4"
    endpoint: str = Field(
        default="tcp:0.0.0.0:4560",
        description="px4: tcp:HOST:PORT (listen), udp:HOST:PORT, serial:DEVICE:BAUD; ardupilot_json: udp:HOST:9002",
    )
    channel_map: ChannelMap = Field(default_factory=ChannelMap)
    link_timeout_s: Annotated[float, Field(gt=0.0, le=30.0)] | None = Field(
        default=None,
        description="silence that loses the link: px4 <= 1 s (default 0.5), ardupilot_json > 1.1 s (default 3)",
    )
    connect_timeout_s: Annotated[float, Field(gt=0.0, le=3600.0)] = 30.0
    ardupilot: ArduPilotSpec = Field(default_factory=ArduPilotSpec, description="ardupilot_json: SITL's set-up")

    @field_validator("endpoint")
    @classmethod
    def _endpoint(cls, v: str) -> str:
        parse_endpoint(v)
        return v

    @model_validator(mode="after")
    def _per_protocol(self) -> "LinkSpec":
        t = self.link_timeout_s
        if self.protocol == "px4" and t is not None and t > PX4_LINK_TIMEOUT_MAX_S:
            raise ValueError(f"link_timeout_s must be <= {PX4_LINK_TIMEOUT_MAX_S:g} s on a px4 link")
        if self.protocol == "ardupilot_json":
            if t is not None and t <= RESEND_PERIOD_S:
                raise ValueError(
                    f"link_timeout_s must exceed ArduPilot's {RESEND_PERIOD_S:g} s resend period on ardupilot_json"
                )
            self.ardupilot.check()
        return self

    @property
    def timeout_s(self) -> float:
        """The effective link timeout."""
        if self.link_timeout_s is not None:
            return self.link_timeout_s
        return DEFAULT_LINK_TIMEOUT_S if self.protocol == "ardupilot_json" else PX4_LINK_TIMEOUT_S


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
    """A BenchSpec from YAML/JSON (ArduPilot parameter files resolved relative to the bench file)."""
    from sim_worker.campaign.load import read_spec_file

    spec = BenchSpec.model_validate(read_spec_file(str(path)))
    ap = spec.link.ardupilot
    if ap.defaults:
        base = Path(path).resolve().parent
        ap.defaults = [str((base / d).resolve()) for d in ap.defaults]
    return spec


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
                link_timeout_s=ls.timeout_s,
                connect_timeout_s=ls.connect_timeout_s,
            )
        else:
            from sim_worker.hil.ardupilot import ArduPilotJsonServer

            self.server = ArduPilotJsonServer(
                ls.endpoint,
                channel_map=ls.channel_map,
                link_timeout_s=ls.timeout_s,
                connect_timeout_s=ls.connect_timeout_s,
                ardupilot=ls.ardupilot,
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


def link_refusals(runs: Iterable[RunSpec], link: LinkSpec) -> list[str]:
    """Why faults of these runs cannot act through the bench's link (docs/faults.md, per link); [] if all can."""
    from sim_worker.faults.catalog import link_refusal

    out: list[str] = []
    for run in runs:
        for f in run.faults:
            why = link_refusal(f, link.protocol, sim_params=link.ardupilot.mavlink is not None)
            if why is not None and why not in out:
                out.append(why)
    return out


def spawn_virtual_fc(port: int, host: str = "127.0.0.1") -> subprocess.Popen[bytes]:
    """Start `uavsim fcc` against a px4 bench on this machine."""
    cmd = [sys.executable, "-m", "sim_worker.cli", "fcc", "--connect", f"tcp:{host}:{port}", "-q"]
    return subprocess.Popen(cmd, stdout=subprocess.DEVNULL)


def _bench_fly(bench: Bench, pub: MavlinkOut | None, run_id: str, tlog: Path) -> Fly:
    """How a run flies on the bench: its execution rates, its link (with the tlog), MAVLink out beside it."""

    def fly(spec: RunSpec) -> RunResult:
        flown = bench.run_spec(spec)
        if pub is None:
            return run_flight(flown, link=bench.link(flown, tlog_path=tlog))
        pub.start_run(run_id, spec=flown, tlog_path=tlog.with_suffix(".out.tlog"))
        ended = "error"
        try:
            result = run_flight(flown, link=bench.link(flown, tlog_path=tlog), on_frame=pub.on_frame)
            ended = str(result.end_reason)
        finally:
            pub.end_run(ended)  # a clean disarm for the ground station whatever happened
        return result

    return fly


def _bench_store(out: Path, planned: PlannedRun, baselines: dict[str, RunResult]) -> Store:
    """Each run's Parquet in the campaign folder; a good baseline is kept in memory for its fault runs."""

    def store(record: RunRecord, result: RunResult | None) -> None:
        if result is None:
            return
        path = run_file(out, planned.id)
        write_run_parquet(result, path)
        record.timeseries = relative(out, path)
        if planned.is_baseline and record.error is None:
            baselines[planned.id] = result

    return store


def run_bench_campaign(
    campaign: CampaignSpec,
    bench_spec: BenchSpec,
    *,
    out_dir: str | Path,
    spawn_fcc: bool = False,
    log: Callable[[str], Any] | None = None,
) -> dict[str, Any]:
    """Fly every run of `campaign` on the bench through the run pipeline, baselines first; write
    runs/<id>.parquet (+ .tlog) and summary.json."""
    say = log or (lambda _m: None)
    out = Path(out_dir)
    searched = campaign.searched_lines()
    if searched:  # refused, not skipped: a bench flies its plan in order and has no search rounds yet
        raise ValueError(
            f"faults[{searched[0]}].critical: a critical-amplitude search is flown by `uavsim campaign run`, "
            "not on a bench yet"
        )
    planned = sorted(expand_campaign(campaign), key=lambda r: not r.is_baseline)
    refused = link_refusals((pr.run for pr in planned), bench_spec.link)
    if refused:
        raise ValueError(f"bench {bench_spec.name} ({bench_spec.link.protocol}): {refused[0]}")
    prepare(out, campaign, planned)
    wall0 = time.perf_counter()
    bench = Bench(bench_spec)
    pub = MavlinkOut(bench_spec.mavlink_out, bind=bench_spec.mavlink_out_bind) if bench_spec.mavlink_out else None
    proc = spawn_virtual_fc(bench.port) if spawn_fcc else None
    baselines: dict[str, RunResult] = {}
    summaries: list[RunSummary] = []
    bench_runs: list[dict[str, Any]] = []
    try:
        for pr in planned:
            if proc is not None and proc.poll() is not None:
                proc = spawn_virtual_fc(bench.port)  # the bench reconnects before its next run
            tlog = run_file(out, pr.id, ".tlog")
            bid = pr.baseline_id
            record = run_pipeline(
                pr.run,
                fly=_bench_fly(bench, pub, pr.id, tlog),
                baseline=partial(baselines.get, bid) if bid is not None else None,
                store=_bench_store(out, pr, baselines),
            )
            summary = summary_of(pr, record)
            summaries.append(summary)
            row: dict[str, Any] = {"id": pr.id, "wall_time_s": record.wall_time_s, "tlog": relative(out, tlog)}
            row.update(record.extra)
            row["overrun_flag"] = bool(record.extra.get("overruns", 0.0))
            bench_runs.append(row)
            error = f" ({record.error})" if record.error else ""
            say(f"{pr.id}: {summary.outcome.value}{error} in {record.wall_time_s:.1f} s")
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
    write_summary(out, doc)
    return doc
