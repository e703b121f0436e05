"""`uavsim diagnose`: judge a run, train a diagnoser, evaluate one on a campaign (docs/diagnosis.md §6).

Errors are one line on stderr naming what is wrong (a missing file, a model file that is not a diagnoser);
exit code 2 for bad input.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated

import typer

diagnose_app = typer.Typer(help="Damage analysis: judge runs, train and evaluate diagnosers.", no_args_is_help=True)

ModelOption = Annotated[
    Path | None, typer.Option("--model", "-m", help="diagnoser file (.skops); default: the one shipped")
]


def _bad(message: str) -> typer.Exit:
    print(f"error: {' '.join(message.split())}", file=sys.stderr, flush=True)
    return typer.Exit(2)


def _diagnoser(path: Path | None):  # type: ignore[no-untyped-def]
    from sim_worker.diagnosis.model import DiagnoserFileError
    from sim_worker.diagnosis.shipped import default_diagnoser, load_diagnoser

    try:
        return default_diagnoser() if path is None else load_diagnoser(path)
    except DiagnoserFileError as exc:
        raise _bad(f"--model: {exc}") from exc


@diagnose_app.command("run")
def run_cmd(
    run: Annotated[Path, typer.Argument(help="a run's Parquet file (runs/<id>.parquet of a campaign)")],
    model: ModelOption = None,
    as_json: Annotated[bool, typer.Option("--json", help="print the judgement as JSON")] = False,
    no_positions: Annotated[
        bool, typer.Option("--no-positions", help="judge as a bench that does not measure servo positions")
    ] = False,
) -> None:
    """Judge one run from its observables: detected?, component, mode, channel, evidence, prediction."""
    from sim_worker.diagnosis.judge import diagnose
    from sim_worker.diagnosis.observables import from_run
    from sim_worker.engine.parquet import read_run_parquet

    if not run.is_file():
        raise _bad(f"{run}: no such file")
    try:
        result = read_run_parquet(run)
    except Exception as exc:
        raise _bad(f"{run}: not a run file ({type(exc).__name__}: {exc})") from exc
    dg = _diagnoser(model)
    dx = diagnose(from_run(result, servo_positions_measured=not no_positions), dg)
    if as_json:
        print(dx.model_dump_json(indent=2))
        return
    print(f"{run.name}: {dx.summary}")
    if dx.detected:
        print(f"  detected at {dx.detection_time_s:.2f} s: {dx.component} / {dx.mode} / {dx.channel}")
        for c in dx.candidates:
            print(f"  candidate {c.mode} on {c.channel or '-'}: {c.score:.0%}")
        if dx.prediction is not None:
            p = dx.prediction
            reach = "reachable" if p.target_reachable else "not reachable"
            print(
                f"  impact predicted at {p.impact_time_s:.0f} s, {p.miss_distance_m:.0f} m from the target "
                f"({reach}; glide range {p.glide_range_m / 1000:.1f} km)"
            )
        if dx.trend is not None:
            tr = dx.trend
            print(
                f"  {tr.quantity} grows {tr.rate_per_s:.3g} {tr.unit}/s; limit {tr.limit:.3g} in {tr.time_to_limit_s} s"
            )


@diagnose_app.command("train")
def train_cmd(
    campaigns: Annotated[list[Path], typer.Argument(help="campaign output folders (summary.json + runs/)")],
    out: Annotated[Path, typer.Option("--out", "-o", help="diagnoser file to write (.skops)")],
    name: Annotated[str, typer.Option(help="the diagnoser's name")] = "uavsim-default",
) -> None:
    """Calibrate on the campaigns' baselines and train the classifier on their fault runs."""
    from sim_worker.diagnosis.train import train

    for c in campaigns:
        if not (c / "summary.json").is_file():
            raise _bad(f"{c}: not a campaign output folder (no summary.json)")
    try:
        dg = train(campaigns, name=name)
    except ValueError as exc:
        raise _bad(str(exc)) from exc
    dg.save(out)
    meta = dg.meta
    print(
        f"{out}: {dg.name}: calibrated on {meta['baselines']} baselines ({meta['calibration_hours']:.2f} h), "
        f"trained on {meta['examples']} examples from {meta['fault_runs']} fault runs"
    )


@diagnose_app.command("evaluate")
def evaluate_cmd(
    campaign: Annotated[Path, typer.Argument(help="a campaign output folder the diagnoser was not trained on")],
    model: ModelOption = None,
    as_json: Annotated[bool, typer.Option("--json", help="print the figures as JSON")] = False,
) -> None:
    """Accuracy over runs with a signature, detection delays, false alarms, confusion matrix."""
    from sim_worker.diagnosis.evaluate import evaluate

    if not (campaign / "summary.json").is_file():
        raise _bad(f"{campaign}: not a campaign output folder (no summary.json)")
    dg = _diagnoser(model)
    figures = evaluate(campaign, dg)
    if as_json:
        print(json.dumps(figures, indent=2, default=float))
        return
    d = figures["detection_delay_s"]
    print(
        f"{campaign}: {figures['with_signature']} runs with a signature ({figures['without_signature']} without): "
        f"component {figures['component_accuracy']:.1%}, mode {figures['mode_accuracy']:.1%}, "
        f"channel {figures['channel_accuracy']:.1%}; delay p50 {d['p50']:.2f} s p90 {d['p90']:.2f} s; "
        f"{figures['false_alarms']} false alarms in {figures['fault_free_hours']:.2f} fault-free hours"
    )


@diagnose_app.command("features")
def features_cmd(
    as_json: Annotated[bool, typer.Option("--json", help="print name -> meaning as JSON")] = False,
) -> None:
    """The segment features the judgement is made from, with their meaning and unit."""
    from sim_worker.diagnosis.features import FEATURE_DOC

    if as_json:
        print(json.dumps(FEATURE_DOC, indent=2))
        return
    width = max(len(n) for n in FEATURE_DOC)
    for name, text in FEATURE_DOC.items():
        print(f"{name:<{width}}  {text}")
