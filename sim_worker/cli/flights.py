"""`uavsim flights import` and `uavsim validate compare|replay|fit` (docs/flights.md §7).

Errors are one line on stderr naming what is wrong (the file, the missing topic, the mapping field); exit
code 2 for bad input.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

if TYPE_CHECKING:
    from sim_worker.flights.store import Record
    from sim_worker.reports.validation import Side

flights_app = typer.Typer(help="Real flight logs: import ULog, DataFlash, tlog, CSV/Parquet.", no_args_is_help=True)


def _bad(message: str) -> typer.Exit:
    print(f"error: {' '.join(str(message).split())}", file=sys.stderr, flush=True)
    return typer.Exit(2)


@flights_app.command("import")
def import_cmd(
    file: Annotated[Path, typer.Argument(help="the log (.ulg, .bin, .tlog, .csv, .parquet; sniffed from content)")],
    mapping: Annotated[Path | None, typer.Option("--mapping", "-m", help="column mapping file (YAML/JSON)")] = None,
    out: Annotated[Path | None, typer.Option("--out", "-o", help="output dir (default: flights/<name>)")] = None,
    name: Annotated[str | None, typer.Option("--name", help="the flight's name (default: the file's stem)")] = None,
    max_samples: Annotated[int, typer.Option("--max-samples", min=2, max=20_000_000, help="refuse longer")] = 2_000_000,
    as_json: Annotated[bool, typer.Option("--json", help="print the flight's meta as JSON")] = False,
) -> None:
    """Import one flight log into a flight record dir (flight.parquet + flight.json)."""
    from sim_worker.flights.record import FlightImportError, import_flight
    from sim_worker.flights.store import write_flight

    try:
        flight = import_flight(file, mapping_path=mapping, name=name, max_samples=max_samples)
    except FlightImportError as exc:
        raise _bad(f"{file}: {exc}") from exc
    target = out or Path("flights") / flight.meta.name
    path = write_flight(flight, target)
    m = flight.meta
    if as_json:
        print(json.dumps({"record": str(path), **m.model_dump(mode="json")}, indent=2))
        return
    print(
        f"{m.name}: {m.source_format}, {m.n_samples} samples at {m.rate_hz:g} Hz ({m.duration_s:.1f} s), "
        f"{len(m.channels) - 1} channels, {len(flight.events)} events -> {path}"
    )
    for w in m.warnings:
        print(f"  warning: {w}")


def compare_cmd(
    a: Annotated[Path, typer.Argument(help="reference: a run's Parquet or a flight dir")],
    b: Annotated[Path, typer.Argument(help="compared: a run's Parquet or a flight dir")],
    align_event: Annotated[
        str | None, typer.Option("--align-event", help="align on an event in both, e.g. level or mode:inertial")
    ] = None,
    align_channel: Annotated[
        str | None, typer.Option("--align-channel", help="align by cross-correlating this channel")
    ] = None,
    channels: Annotated[str | None, typer.Option("--channels", help="comma-separated channels to compare")] = None,
    max_lag_s: Annotated[float, typer.Option("--max-lag", min=0.0, max=3600.0, help="cross-correlation window")] = 60.0,
    as_json: Annotated[bool, typer.Option("--json", help="print the comparison as JSON")] = False,
    report: Annotated[
        Path | None, typer.Option("--report", help="write the validation report (.html, or .pdf)")
    ] = None,
) -> None:
    """Compare two records: alignment, then per channel RMSE, max error, correlation, Theil's U."""
    from sim_worker.flights.compare import compare
    from sim_worker.flights.record import FlightImportError
    from sim_worker.flights.store import load_record

    if align_event and align_channel:
        raise _bad("--align-event and --align-channel: give one")
    fmt = _report_format(report, allow_json=False) if report is not None else None
    try:
        ra, rb = load_record(a), load_record(b)
        c = compare(
            ra.columns,
            rb.columns,
            a_name=ra.name,
            b_name=rb.name,
            a_events=ra.events,
            b_events=rb.events,
            channels=[x.strip() for x in channels.split(",") if x.strip()] if channels else None,
            align_event=align_event,
            align_channel=align_channel,
            max_lag_s=max_lag_s,
        )
    except (FlightImportError, ValueError) as exc:
        raise _bad(str(exc)) from exc
    if report is not None and fmt is not None:
        from sim_worker.reports.validation import compare_report

        report.write_bytes(compare_report(ra.columns, rb.columns, c, a=_side(a, ra), b=_side(b, rb), fmt=fmt))
    if as_json:
        print(c.model_dump_json(indent=2))
        return
    print(f"{c.a} vs {c.b}: alignment {c.alignment}, lag {c.lag_s:+.3f} s, overlap {c.overlap_s:.1f} s")
    print(f"  {'channel':<24}{'RMSE':>12}{'max |err|':>12}{'r':>8}{'Theil U':>9}")
    for m in c.channels:
        r = "-" if m.correlation is None else f"{m.correlation:.3f}"
        u = "-" if m.theil_u is None else f"{m.theil_u:.3f}"
        print(f"  {m.channel:<24}{m.rmse:>12.4g}{m.max_abs_error:>12.4g}{r:>8}{u:>9}")
    if report is not None:
        print(f"validation report written to {report}")


def _report_format(path: Path, *, allow_json: bool) -> str:
    """The report's format from its suffix (.html/.htm, .pdf; .json for a fit's raw result)."""
    suffix = path.suffix.lower()
    fmt = {".html": "html", ".htm": "html", ".pdf": "pdf", **({".json": "json"} if allow_json else {})}.get(suffix)
    if fmt is None:
        raise _bad(f"--report {path}: name a .html or .pdf file{' (or .json)' if allow_json else ''}")
    return fmt


def _side(path: Path, rec: Record) -> Side:
    """How a validation report names a record: a run's spec and seed, a flight's source file."""
    from sim_worker.engine.parquet import read_run_parquet
    from sim_worker.flights.store import read_flight
    from sim_worker.reports.validation import Side

    items = [("kind", rec.kind), ("file", str(path))]
    if rec.kind == "run":
        spec = read_run_parquet(path).spec
        items += [("seed", str(spec.seed)), ("spec", spec.model_dump_json())]
    else:
        m = read_flight(path).meta
        items += [
            ("source", f"{m.source_format}, {m.size_bytes} bytes, sha256 {m.sha256}"),
            ("extent", f"{m.n_samples} samples at {m.rate_hz:g} Hz, {m.duration_s:.1f} s"),
            ("start", m.start_time_utc or "-"),
        ]
    return Side(name=rec.name, items=items)


def replay_cmd(
    record: Annotated[Path, typer.Argument(help="a flight dir (or a run's Parquet: replayed from its mission)")],
    channel_map: Annotated[
        Path | None, typer.Option("--channel-map", help="which recorded channel drives which control (YAML/JSON)")
    ] = None,
    aircraft: Annotated[str, typer.Option("--aircraft", help="the model (an aircraft under sim_worker/aircraft)")] = (
        "coyote"
    ),
    as_json: Annotated[bool, typer.Option("--json", help="print the departure as JSON")] = False,
) -> None:
    """Drive the model open loop with a record's commands; print how far its response departs over time."""
    from sim_worker.engine.parquet import read_run_parquet
    from sim_worker.flights.record import FlightImportError
    from sim_worker.flights.replay import load_channel_map, replay_flight, replay_run
    from sim_worker.flights.store import load_record

    try:
        cm = load_channel_map(channel_map)
        rec = load_record(record)
        if rec.kind == "run":
            run = read_run_parquet(record)
            ex = run.spec.execution
            res, _ = replay_run(
                run.columns, mission=run.spec.mission, aircraft=aircraft, fdm_rate_hz=ex.fdm_rate_hz,
                seed=run.spec.seed, channel_map=cm,
            )  # fmt: skip
        else:
            res, _ = replay_flight(rec.columns, aircraft=aircraft, channel_map=cm)
    except (FlightImportError, FileNotFoundError, ValueError) as exc:
        raise _bad(str(exc)) from exc
    if as_json:
        print(res.model_dump_json(indent=2))
        return
    print(f"{rec.name}: open-loop replay over {res.duration_s:.1f} s against its {res.reference}")
    cps = sorted({k for v in res.error_at_s.values() for k in v}, key=float)
    print(f"  {'channel':<18}" + "".join(f"{'|e| @' + k + ' s':>12}" for k in cps) + f"{'max |e|':>12}{'Theil U':>9}")
    for m in res.metrics:
        row = "".join(f"{res.error_at_s[m.channel].get(k, float('nan')):>12.4g}" for k in cps)
        u = "-" if m.theil_u is None else f"{m.theil_u:.3f}"
        print(f"  {m.channel:<18}{row}{res.max_abs_error[m.channel]:>12.4g}{u:>9}")


def fit_cmd(
    record: Annotated[Path, typer.Argument(help="a flight dir (or a run's Parquet: fitted against its true state)")],
    params: Annotated[
        str, typer.Option("--params", help="comma-separated: lift_slope, pitch_damping, elevator_power, ...")
    ] = "pitch_damping,elevator_power",
    channel_map: Annotated[
        Path | None, typer.Option("--channel-map", help="which recorded channel drives which control (YAML/JSON)")
    ] = None,
    channels: Annotated[
        str, typer.Option("--channels", help="model channels to fit (replay names)")
    ] = "p_radps,q_radps,r_radps,roll_rad,pitch_rad",
    out: Annotated[Path | None, typer.Option("--out", "-o", help="write the variant file (YAML, or .json)")] = None,
    name: Annotated[str | None, typer.Option("--name", help="the variant's name (letters, digits, _.-)")] = None,
    report: Annotated[
        Path | None,
        typer.Option("--report", help="write the before/after validation report (.html, .pdf; .json: the raw result)"),
    ] = None,
    max_nfev: Annotated[int, typer.Option("--max-nfev", min=1, max=500, help="replays at most")] = 30,
    as_json: Annotated[bool, typer.Option("--json", help="print the fit result as JSON")] = False,
) -> None:
    """Fit named coefficient scales to a record by open-loop replay; write a variant and a before/after report."""
    from sim_worker.engine.parquet import read_run_parquet
    from sim_worker.flights.fit import check_variant_name, fit_record, parse_params, report_text, variant_of
    from sim_worker.flights.record import FlightImportError
    from sim_worker.flights.replay import RESPONSE_OF, initial_mission, load_channel_map
    from sim_worker.flights.store import load_record
    from sim_worker.specs.variant import write_variant

    try:
        names = parse_params(params)
        if name is not None:
            check_variant_name(name)
        chans = [c.strip() for c in channels.split(",") if c.strip()]
        bad = [c for c in chans if c not in RESPONSE_OF]
        if not chans or bad:
            raise ValueError(f"--channels: {', '.join(bad) or '(none)'}: not one of {', '.join(RESPONSE_OF)}")
        cm = load_channel_map(channel_map)
        rec = load_record(record)
        fmt = _report_format(report, allow_json=True) if report is not None else None
        fly_kw: dict[str, Any]
        if rec.kind == "run":
            run = read_run_parquet(record)
            pairs, label = {c: c for c in RESPONSE_OF}, "truth"
            fly_kw = {"mission": run.spec.mission, "fdm_rate_hz": run.spec.execution.fdm_rate_hz, "seed": run.spec.seed}
        else:
            mission, state = initial_mission(rec.columns)
            pairs, label = dict(RESPONSE_OF), "observables"
            fly_kw = {"mission": mission, "initial_state": state}
        res = fit_record(
            rec.columns, reference=rec.columns, pairs=pairs, params=names, channels=chans, channel_map=cm,
            max_nfev=max_nfev, label=label, **fly_kw,
        )  # fmt: skip
        safe = "".join(ch if ch.isalnum() or ch in "_.-" else "_" for ch in rec.name)[:96] or "record"
        variant = variant_of(res, name=name or f"{safe}-fit")
    except (FlightImportError, FileNotFoundError, ValueError) as exc:
        raise _bad(str(exc)) from exc
    if out is not None:
        write_variant(variant, out)
    if report is not None and fmt == "json":
        report.write_text(res.model_dump_json(indent=2))
    elif report is not None and fmt is not None:
        from sim_worker.flights.replay import fly_open_loop
        from sim_worker.reports.validation import fit_report

        # the model's response before and after, for the report's figures: two more replays
        before = fly_open_loop(rec.columns, channel_map=cm, **fly_kw)
        after = fly_open_loop(rec.columns, channel_map=cm, scales=variant.scales, **fly_kw)
        t = rec.columns["t_s"] - rec.columns["t_s"][0]
        series = {pairs[c]: (t, rec.columns[pairs[c]], before[c], after[c]) for c in chans}
        report.write_bytes(fit_report(res, record=_side(record, rec), fmt=fmt, series=series))
    if as_json:
        print(res.model_dump_json(indent=2))
        return
    print(f"{rec.name}: {report_text(res)}")
    if out is not None:
        print(f"variant {variant.variant} written to {out}")
    if report is not None:
        print(f"report written to {report}")
