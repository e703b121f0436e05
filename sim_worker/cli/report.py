"""`uavsim campaign report`: a campaign folder's report as HTML or PDF, its tables as CSV (docs/reports.md)."""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path
from typing import Annotated, Any

import typer


def _bad(message: str) -> typer.Exit:
    print(f"error: {' '.join(message.split())}", file=sys.stderr, flush=True)
    return typer.Exit(2)


def report_cmd(
    campaign: Annotated[Path, typer.Argument(help="a campaign output folder (summary.json + runs/)")],
    out: Annotated[Path, typer.Option("--out", "-o", help="the report file: .html or .pdf")],
    csv_dir: Annotated[Path | None, typer.Option("--csv", help="also write the tables as CSV into this folder")] = None,
    run_id: Annotated[
        str | None, typer.Option("--run", help="the damage report of this one run instead (its id in summary.json)")
    ] = None,
) -> None:
    """Fault x phase matrix with 95 % intervals over repetitions, metric distributions, sensitivity curves,
    critical amplitudes (when searched), the diagnosis's confusion matrix and a summary per fault."""
    from sim_worker.campaign.statistics import campaign_statistics
    from sim_worker.reports.campaign import campaign_report, write_csv

    if out.suffix.lower() not in (".html", ".pdf"):
        raise _bad(f"--out: {out} must end in .html or .pdf")
    path = campaign / "summary.json"
    if not path.is_file():
        raise _bad(f"{campaign}: no summary.json (not a campaign output folder)")
    try:
        summary = json.loads(path.read_text())
        rows = list(summary["runs"])
    except (ValueError, KeyError, TypeError) as exc:
        raise _bad(f"{path}: not a campaign summary ({type(exc).__name__}: {exc})") from exc
    t0 = time.perf_counter()
    if run_id is not None:
        _run_report(campaign, rows, run_id, out)
        print(f"{out}: {out.stat().st_size / 1e3:.0f} kB in {time.perf_counter() - t0:.1f} s")
        return
    fmt = out.suffix.lower().lstrip(".")
    critical = summary.get("critical")  # the critical-amplitude searches, when the campaign had any
    spec = summary.get("campaign", {})
    out.write_bytes(campaign_report(rows, spec=spec, name=campaign.name, source=str(path), fmt=fmt, critical=critical))
    if csv_dir is not None:
        write_csv(campaign_statistics(rows), csv_dir, critical)
    print(f"{out}: {out.stat().st_size / 1e3:.0f} kB in {time.perf_counter() - t0:.1f} s")


def _run_report(campaign: Path, rows: list[dict[str, Any]], run_id: str, out: Path) -> None:
    from sim_worker.engine.parquet import read_run_parquet
    from sim_worker.reports.run import run_report

    by_id = {r["id"]: r for r in rows}
    row = by_id.get(run_id)
    if row is None:
        raise _bad(f"--run: {run_id!r} is not a run of {campaign}")
    if not row.get("timeseries"):
        raise _bad(f"--run: {run_id} has no time series ({row.get('error') or 'not flown'})")
    run = read_run_parquet(campaign / row["timeseries"])
    base_row = by_id.get(row.get("baseline_id") or "")
    baseline = read_run_parquet(campaign / base_row["timeseries"]) if base_row and base_row.get("timeseries") else None
    out.write_bytes(run_report(row, run, baseline, fmt=out.suffix.lower().lstrip(".")))
