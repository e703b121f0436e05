"""`uavsim`: the platform's command line (thin: the logic lives in sim_worker.campaign and .analysis).

Exit codes: 0 ok; 1 a run errored (or an internal error); 2 bad input (spec, option, usage);
3 `--fail-on CLASS` threshold reached. Errors are ONE line on stderr: `error: <where>: <message>`.
"""

import json
import sys
from enum import StrEnum
from pathlib import Path
from typing import Annotated, Any, NoReturn

import typer
from rich.console import Console

EXIT_OK = 0
EXIT_RUN_ERROR = 1
EXIT_BAD_INPUT = 2
EXIT_FAIL_ON = 3

out = Console()
err = Console(stderr=True)


class UavsimApp(typer.Typer):
    """A Typer app whose errors, usage errors included, are one line on stderr and never a traceback."""

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        kwargs.setdefault("standalone_mode", False)
        try:
            rv = super().__call__(*args, **kwargs)
        except KeyboardInterrupt:
            _line("interrupted")
            sys.exit(130)
        except Exception as exc:  # the CLI boundary: never a traceback
            sys.exit(_exception_exit(exc))
        sys.exit(rv if isinstance(rv, int) else EXIT_OK)


def _exception_exit(exc: Exception) -> int:
    """Report an exception escaping a command as one line; its exit code."""
    if type(exc).__name__ == "Abort":
        _line("interrupted")
        return 130
    fmt = getattr(exc, "format_message", None)
    if callable(fmt):  # click's (Typer-vendored) ClickException / UsageError
        ctx = getattr(exc, "ctx", None)
        code = int(getattr(exc, "exit_code", EXIT_BAD_INPUT) or EXIT_BAD_INPUT)
        message = str(fmt()).strip()
        if message:  # empty for "no arguments: help printed"
            _line(f"{ctx.command_path}: {message} (see --help)" if ctx is not None else message)
        return EXIT_BAD_INPUT if code in (1, 2) else code
    _line(f"internal: {type(exc).__name__}: {exc}")
    return EXIT_RUN_ERROR


def _line(message: str) -> None:
    text = " ".join(str(message).split())  # one line, whatever the message held
    print(f"error: {text}", file=sys.stderr, flush=True)


def _fail(message: str, code: int = EXIT_BAD_INPUT) -> NoReturn:
    _line(message)
    raise typer.Exit(code)


app = UavsimApp(
    name="uavsim",
    help="UAV fault-injection simulation platform: fault catalog, campaigns, model checks.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    add_completion=False,
)
campaign_app = typer.Typer(help="Expand and run fault campaigns.", no_args_is_help=True)
validate_app = typer.Typer(help="Model credibility checks (docs/domain.md §2).", no_args_is_help=True)
app.add_typer(campaign_app, name="campaign")
app.add_typer(validate_app, name="validate")
from sim_worker.cli.hil import fcc_cmd, hil_app  # noqa: E402  (hardware in the loop, docs/hil.md)

app.command("fcc")(fcc_cmd)
app.add_typer(hil_app, name="hil")
from sim_worker.cli.diagnose import diagnose_app  # noqa: E402  (damage analysis, docs/diagnosis.md)

app.add_typer(diagnose_app, name="diagnose")
from sim_worker.cli.dataset import dataset_app  # noqa: E402  (labelled data sets, docs/datasets.md)
from sim_worker.cli.report import report_cmd  # noqa: E402  (campaign reports, docs/reports.md)

campaign_app.command("report")(report_cmd)

app.add_typer(dataset_app, name="dataset")
from sim_worker.cli.flights import compare_cmd, fit_cmd, flights_app, replay_cmd  # noqa: E402  (flight logs, docs/flights.md)

app.add_typer(flights_app, name="flights")
validate_app.command("compare")(compare_cmd)
validate_app.command("replay")(replay_cmd)
validate_app.command("fit")(fit_cmd)


class FailOn(StrEnum):
    """Outcome classes usable with --fail-on (error is always a failure, exit 1)."""

    degraded = "degraded"
    mission_failed = "mission_failed"
    lost_control = "lost_control"
    error = "error"


MaxRuns = Annotated[
    int | None,
    typer.Option(
        "--max-runs",
        min=1,
        envvar="UAVSIM_MAX_CAMPAIGN_RUNS",
        help="refuse a campaign that expands into more runs (default 10000)",
        show_default=False,
    ),
]


def _load(spec_path: str, max_runs: int | None = None) -> Any:
    from sim_worker.campaign.load import MAX_RUNS_PER_CAMPAIGN, SpecError, load_campaign

    try:
        return load_campaign(spec_path, max_runs=max_runs or MAX_RUNS_PER_CAMPAIGN)
    except SpecError as exc:
        _fail(exc.line())


# --------------------------------------------------------------------------------------- faults


@app.command("faults")
def faults_cmd(
    as_json: Annotated[bool, typer.Option("--json", help="print the catalog as JSON")] = False,
) -> None:
    """The fault catalog: ids, channels, parameters with units, defaults and ranges."""
    from sim_worker.faults.catalog import catalog_json

    entries = catalog_json()
    if as_json:
        print(json.dumps(entries, indent=2))
        return
    from sim_worker.cli.render import catalog_table

    out.print(catalog_table(entries))


# --------------------------------------------------------------------------------------- campaign


@campaign_app.command("validate")
def campaign_validate(
    spec: Annotated[str, typer.Argument(help="campaign spec, YAML or JSON")], max_runs: MaxRuns = None
) -> None:
    """Check a campaign spec (contract and catalog); prints the number of runs it expands to (at most, with a
    critical-amplitude search)."""
    from sim_worker.campaign.expand import count_runs

    cs = _load(spec, max_runs)
    searching = bool(cs.searched_lines())
    print(f"ok: {spec}: {'at most ' if searching else ''}{count_runs(cs)} runs")


@campaign_app.command("expand")
def campaign_expand(
    spec: Annotated[str, typer.Argument(help="campaign spec, YAML or JSON")],
    as_json: Annotated[bool, typer.Option("--json", help="print the planned runs as JSON")] = False,
    max_runs: MaxRuns = None,
) -> None:
    """Expand a campaign into its runs (faults x phases x magnitudes x repetitions + baselines)."""
    from sim_worker.campaign.expand import expand_campaign
    from sim_worker.campaign.load import SpecError

    cs = _load(spec, max_runs)
    try:
        plan = expand_campaign(cs)
    except (SpecError, ValueError) as exc:
        _fail(f"{spec}: {exc}")
    if as_json:
        print(json.dumps({"count": len(plan), "runs": [p.model_dump(mode="json") for p in plan]}, indent=2))
        return
    from sim_worker.cli.render import plan_table

    n_base = sum(1 for p in plan if p.is_baseline)
    out.print(plan_table(plan, f"{cs.name}: {len(plan)} runs ({n_base} baselines)"))
    print(f"{len(plan)} runs ({n_base} baselines, {len(plan) - n_base} fault runs)")
    searched = cs.searched_lines()
    if searched:
        from sim_worker.campaign.expand import count_runs

        print(
            f"+ critical-amplitude search on line(s) {', '.join(map(str, searched))}: probes are planned while "
            f"flying (the campaign flies at most {count_runs(cs)} runs)"
        )


@campaign_app.command("run")
def campaign_run(
    spec: Annotated[str, typer.Argument(help="campaign spec, YAML or JSON")],
    out_dir: Annotated[
        Path, typer.Option("--out", "-o", help="output folder (summary.json, runs/*.parquet)")
    ],
    workers: Annotated[
        int | None, typer.Option("--workers", "-j", min=1, help="worker processes (default: all cores)")
    ] = None,
    fail_on: Annotated[
        FailOn | None,
        typer.Option(
            "--fail-on", help="exit 3 if any run's outcome is this class or worse", case_sensitive=False
        ),
    ] = None,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="no progress bar, no matrix")] = False,
    max_runs: MaxRuns = None,
) -> None:
    """Run a campaign locally on all cores; write DIR/summary.json and DIR/runs/<id>.parquet (and DIR/critical.json
    for lines with a critical-amplitude search)."""
    from sim_worker.campaign.runner import run_campaign
    from sim_worker.specs.common import Outcome

    cs = _load(spec, max_runs)
    if out_dir.exists() and not out_dir.is_dir():
        _fail(f"--out: {out_dir} exists and is not a folder")
    try:
        report = run_campaign(spec=cs, out_dir=out_dir, workers=workers, progress=not quiet)
    except OSError as exc:
        _fail(f"--out: {exc}")
    if not quiet:
        from sim_worker.cli.render import counts_line, matrix_table

        out.print(matrix_table(report))
        out.print(counts_line(report))
        baselines = [r for r in report.runs if r.fault is None]
        if baselines:
            out.print("baselines: " + ", ".join(f"{r.id} {r.outcome.value}" for r in baselines))
        if report.critical is not None:
            from sim_worker.cli.render import critical_line, critical_results

            for line in critical_results(report.critical):
                print(line)
            print(critical_line(report.critical))
        out.print(f"summary: {out_dir / 'summary.json'}")
    else:
        from sim_worker.cli.render import counts_line, critical_line

        print(counts_line(report))
        if report.critical is not None:
            print(critical_line(report.critical))
    for r in report.runs:
        if r.error:
            first = (r.error.splitlines() or [""])[0]
            print(f"run {r.id}: error: {first}", file=sys.stderr)
    threshold = Outcome(fail_on.value) if fail_on is not None else None
    code = report.exit_code(threshold)
    if code == EXIT_FAIL_ON and threshold is not None:
        hit = report.runs_at_or_worse(threshold)
        print(
            f"fail-on {threshold.value}: {len(hit)} run(s) at or worse: " + ", ".join(r.id for r in hit[:10]),
            file=sys.stderr,
        )
    raise typer.Exit(code)


# --------------------------------------------------------------------------------------- single run


@app.command("run")
def run_cmd(
    spec: Annotated[str, typer.Argument(help="run spec (RunSpec), YAML or JSON")],
    out_file: Annotated[Path, typer.Option("--out", "-o", help="Parquet file for the time series")],
) -> None:
    """Fly one run spec and write its time series (Parquet); prints the events and end reason as JSON."""
    from sim_worker.campaign.load import SpecError, parse_model, read_spec_file
    from sim_worker.engine.parquet import write_run_parquet
    from sim_worker.specs.run import RunSpec

    try:
        data = read_spec_file(spec)
        if not isinstance(data, dict):
            raise SpecError("", "expected a mapping (a RunSpec) at the top level", source=spec)
        run_spec = parse_model(RunSpec, data)
    except SpecError as exc:
        _fail(exc.line() if exc.source else f"{spec}: {exc.line()}")
    from sim_worker.engine.run import run_flight

    try:
        result = run_flight(run_spec)
    except Exception as exc:
        _fail(f"run {run_spec.id}: {type(exc).__name__}: {exc}", EXIT_RUN_ERROR)
    out_file.parent.mkdir(parents=True, exist_ok=True)
    write_run_parquet(result, out_file)
    print(
        json.dumps(
            {
                "id": run_spec.id,
                "end_reason": result.end_reason,
                "end_time_s": result.end_time_s,
                "wall_time_s": result.wall_time_s,
                "samples": result.n_samples,
                "events": [e.model_dump(mode="json") for e in result.events],
                "timeseries": str(out_file),
            },
            indent=2,
        )
    )


# --------------------------------------------------------------------------------------- validate


def _missing(what: str, exc: ImportError) -> NoReturn:
    _fail(f"validate {what}: not available in this build ({exc})", EXIT_RUN_ERROR)


@validate_app.command("trim")
def validate_trim(
    as_json: Annotated[bool, typer.Option("--json", help="print the report as JSON")] = False,
) -> None:
    """Trim the aircraft in level flight (150 m / 45 m/s and 400 m / 40 m/s) and report."""
    try:
        from sim_worker.model.trim import validate_trim_report
    except ImportError as exc:
        _missing("trim", exc)
    report = validate_trim_report()
    if as_json:
        print(json.dumps(report, indent=2, default=str))
        return
    from sim_worker.cli.render import trim_tables

    for table in trim_tables(report):
        out.print(table)


@validate_app.command("step-response")
def validate_step_response(
    as_json: Annotated[bool, typer.Option("--json", help="print the figures as JSON")] = False,
) -> None:
    """Step on commanded altitude: overshoot, settling time, steady-state error beside the reference bench."""
    try:
        from sim_worker.engine.validate import step_response_run
    except ImportError as exc:
        _missing("step-response", exc)
    from sim_worker.analysis.step_response import REFERENCE_STEP, step_metrics_from

    metrics = step_metrics_from(step_response_run())
    figures = metrics.as_dict()
    if as_json:
        print(json.dumps({"model": figures, "reference": REFERENCE_STEP}, indent=2))
        return
    from sim_worker.cli.render import metrics_table

    def fmt(v: float | None, unit: str) -> str:
        return "not settled" if v is None else f"{v:.3f}{unit}"

    rows = [
        ("max overshoot", fmt(metrics.overshoot_pct, " %"), f"{REFERENCE_STEP['overshoot_pct']:.2f} %"),
        (
            "settling time (2 %)",
            fmt(metrics.settling_time_s, " s"),
            f"{REFERENCE_STEP['settling_time_s']:.3f} s",
        ),
        (
            "steady-state error",
            fmt(metrics.steady_state_error, " m"),
            f"{REFERENCE_STEP['steady_state_error']:g} m",
        ),
        ("rise time (10-90 %)", fmt(metrics.rise_time_s, " s"), "-"),
    ]
    out.print(metrics_table("Longitudinal step response (commanded altitude)", rows))


def main() -> None:
    """Entry point for `python -m sim_worker.cli`."""
    app(prog_name="uavsim")
