"""`uavsim campaign report`: a campaign folder's report as HTML or PDF, its tables as CSV (docs/reports.md)."""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path
from typing import Annotated

import typer


def _bad(message: str) -> typer.Exit:
    print(f"error: {' '.join(message.split())}", file=sys.stderr, flush=True)
    return typer.Exit(2)


def report_cmd(
    campaign: Annotated[Path, typer.Argument(help="a campaign output folder (summary.json + runs/)")],
    out: Annotated[Path, typer.Option("--out", "-o", help="the report file: .html or .pdf")],
    csv_dir: Annotated[Path | None, typer.Option("--csv", help="also write the tables as CSV into this folder")] = None,
) -> None:
    """Fault x phase matrix with 95 % intervals over repetitions, metric distributions, sensitivity curves,
    the diagnosis's confusion matrix and a summary per fault."""
    from sim_worker.campaign.statistics import campaign_statistics, diagnosis_scores
    from sim_worker.reports.campaign import render_html, render_pdf, write_csv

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
    st = campaign_statistics(rows)
    scores = diagnosis_scores(rows)
    spec = summary.get("campaign", {})
    title = f"Campaign report: {spec.get('name', campaign.name)}"
    meta = [
        f"{st.runs} runs ({st.baselines} baselines), mission {spec.get('mission')}, seed {spec.get('seed')}, "
        f"{spec.get('repetitions', 1)} repetition(s)",
        f"faults (catalog order): {', '.join(st.faults)}; phases (mission order): {', '.join(st.phases)}",
        f"source: {path}",
    ]
    if out.suffix.lower() == ".html":
        out.write_text(render_html(st, title=title, meta=meta, scores=scores))
    else:
        out.write_bytes(render_pdf(st, title=title, meta=meta, scores=scores))
    if csv_dir is not None:
        write_csv(st, csv_dir)
    print(f"{out}: {out.stat().st_size / 1e3:.0f} kB in {time.perf_counter() - t0:.1f} s")
