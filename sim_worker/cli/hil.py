"""`uavsim fcc` (the virtual flight computer) and `uavsim hil ...` (benches: HIL campaigns, ArduPilot JSON).

Imports stay inside the commands so `uavsim --help` does not pay for pymavlink.
"""

import json
import sys
from pathlib import Path
from typing import Annotated, Any

import typer

hil_app = typer.Typer(help="Hardware in the loop: benches, HIL campaigns, MAVLink out.", no_args_is_help=True)


def _fail(message: str, code: int = 2) -> None:
    print(f"error: {' '.join(message.split())}", file=sys.stderr, flush=True)
    raise typer.Exit(code)


def _mission(text: str) -> Any:
    """A BUILTIN_MISSIONS name, inline JSON, or a YAML/JSON file of a MissionSpec."""
    from sim_worker.specs.mission import BUILTIN_MISSIONS, MissionSpec

    if text in BUILTIN_MISSIONS:
        return BUILTIN_MISSIONS[text]
    try:
        if text.lstrip().startswith("{"):
            return MissionSpec.model_validate_json(text)
        from sim_worker.campaign.load import read_spec_file

        return MissionSpec.model_validate(read_spec_file(text))
    except Exception as exc:
        _fail(f"--mission {text}: not a mission name ({', '.join(BUILTIN_MISSIONS)}), JSON or file: {exc}")
    raise AssertionError  # unreachable


def fcc_cmd(
    connect: Annotated[
        str, typer.Option("--connect", help="simulator endpoint: tcp:HOST:PORT, udp:HOST:PORT, serial:DEV:BAUD")
    ] = "tcp:127.0.0.1:4560",
    mission: Annotated[
        str, typer.Option(help="mission when the simulator sends none (name, JSON or file)")
    ] = "reference",
    rate_hz: Annotated[float, typer.Option(help="tick rate when the simulator sends none")] = 50.0,
    channel_map: Annotated[
        Path | None, typer.Option("--channel-map", help="YAML/JSON ChannelMap (default: controls 0-4)")
    ] = None,
    once: Annotated[bool, typer.Option(help="exit when the simulator disconnects")] = False,
    runs: Annotated[int | None, typer.Option(help="exit after this many runs")] = None,
    connect_timeout_s: Annotated[float, typer.Option(help="give up connecting after this long")] = 30.0,
    quiet: Annotated[bool, typer.Option("--quiet", "-q")] = False,
) -> None:
    """The built-in flight computer as a separate process on the PX4 simulator MAVLink API (lockstep)."""
    from sim_worker.hil.vfc import serve

    cmap = None
    if channel_map is not None:
        from sim_worker.campaign.load import read_spec_file
        from sim_worker.hil.channels import ChannelMap

        cmap = ChannelMap.model_validate(read_spec_file(str(channel_map)))

    def log(msg: str) -> None:
        if not quiet:
            print(f"fcc: {msg}", file=sys.stderr, flush=True)

    try:
        n = serve(
            connect,
            mission=_mission(mission),
            rate_hz=rate_hz,
            channel_map=cmap,
            once=once,
            max_runs=runs,
            connect_timeout_s=connect_timeout_s,
            log=log,
        )
    except (OSError, ValueError) as exc:
        _fail(f"fcc --connect {connect}: {exc}", 1)
    log(f"{n} run(s) flown")


@hil_app.command("campaign")
def hil_campaign(
    spec: Annotated[str, typer.Argument(help="campaign spec (YAML/JSON)")],
    bench: Annotated[Path, typer.Option(help="bench spec (BenchSpec YAML)")],
    out: Annotated[Path, typer.Option("--out", "-o", help="output directory")],
    spawn_fcc: Annotated[
        bool, typer.Option(help="start `uavsim fcc` as the bench's flight computer (virtual bench)")
    ] = False,
) -> None:
    """Fly a campaign run by run through a bench (flight computer in the loop); writes summary.json."""
    from sim_worker.campaign.load import SpecError, load_campaign
    from sim_worker.hil.bench import load_bench, run_bench_campaign

    try:
        campaign = load_campaign(spec)
        bench_spec = load_bench(bench)
    except (SpecError, ValueError, OSError) as exc:
        _fail(str(exc.line() if isinstance(exc, SpecError) else exc))
    try:
        summary = run_bench_campaign(
            campaign, bench_spec, out_dir=out, spawn_fcc=spawn_fcc, log=lambda m: print(m, file=sys.stderr)
        )
    except (ValueError, OSError) as exc:  # a fault the link cannot carry, the bench's port in use, ...
        _fail(str(exc))
    brief = {k: summary[k] for k in ("n_runs", "counts", "matrix", "wall_time_s")}
    brief["overrun_runs"] = [r["id"] for r in summary["bench"]["runs"] if r["overrun_flag"]]
    brief["summary"] = str(out / "summary.json")
    print(json.dumps(brief, indent=2))
    if summary["counts"].get("error"):
        raise typer.Exit(1)  # a run errored (link lost, no flight computer, ...)
