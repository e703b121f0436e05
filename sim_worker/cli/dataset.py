"""`uavsim dataset export`: a campaign's runs as a labelled fault data set (docs/datasets.md).

Errors are one line on stderr naming the option or file; exit code 2 for bad input.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Annotated

import typer

dataset_app = typer.Typer(help="Labelled fault data sets for detection research.", no_args_is_help=True)


@dataset_app.command("export")
def export_cmd(
    campaign: Annotated[Path, typer.Argument(help="a campaign output folder (summary.json + runs/)")],
    out: Annotated[Path, typer.Option("--out", "-o", help="the data set folder to write")],
    fmt: Annotated[str, typer.Option("--format", help="parquet or hdf5")] = "parquet",
    window_s: Annotated[
        float | None, typer.Option("--window-s", help="also cut fixed windows of this length, with labels")
    ] = None,
    no_positions: Annotated[
        bool, typer.Option("--no-positions", help="leave out servo positions (a bench that does not measure them)")
    ] = False,
    overwrite: Annotated[bool, typer.Option("--overwrite", help="replace --out if it exists")] = False,
) -> None:
    """Write per-run observables with per-sample labels, run metadata, windows, seed splits and a data card."""
    from sim_worker.datasets.export import DatasetError, export_dataset

    t0 = time.perf_counter()
    try:
        s = export_dataset(
            campaign, out, fmt=fmt, window_s=window_s, servo_positions_measured=not no_positions,  # type: ignore[arg-type]
            overwrite=overwrite,
        )
    except DatasetError as exc:
        print(f"error: {' '.join(str(exc).split())}", file=sys.stderr, flush=True)
        raise typer.Exit(2) from exc
    dt = time.perf_counter() - t0
    splits = ", ".join(f"{k} {v}" for k, v in s.splits.items())
    print(
        f"{s.out}: {s.runs} runs ({splits}), {s.samples} samples, {s.windows} windows, "
        f"{s.bytes / 1e6:.1f} MB in {dt:.1f} s ({s.samples / dt:.0f} samples/s); sha256 {s.content_sha256[:16]}"
    )
