"""Rich tables for the CLI. Presentation only: the data comes from campaign/ and analysis/."""

import math
from typing import Any

from rich.table import Table

from sim_worker.campaign.expand import PlannedRun
from sim_worker.campaign.report import CampaignReport, matrix_phases
from sim_worker.specs.common import Outcome

OUTCOME_STYLE: dict[str, str] = {
    Outcome.nominal.value: "green",
    Outcome.degraded.value: "yellow",
    Outcome.mission_failed.value: "dark_orange",
    Outcome.lost_control.value: "bold red",
    Outcome.error.value: "bold magenta",
}


def _fmt_value(v: Any) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def catalog_table(entries: list[dict[str, Any]]) -> Table:
    """`uavsim faults`: one row per catalog entry."""
    table = Table(title="Fault catalog", show_lines=False)
    table.add_column("id", style="bold")
    table.add_column("where")
    table.add_column("default channels")
    table.add_column("parameters (default [min, max] unit)")
    table.add_column("reference injection")
    for e in entries:
        params = []
        for p in e.get("params", []):
            if p.get("choices"):
                rng = "|".join(p["choices"])
                params.append(f"{p['name']}={p['default']} ({rng})")
            else:
                lo = "" if p.get("min") is None else _fmt_value(p["min"])
                hi = "" if p.get("max") is None else _fmt_value(p["max"])
                unit = f" {p['unit']}" if p.get("unit") and p["unit"] != "1" else ""
                params.append(f"{p['name']}={_fmt_value(p['default'])} [{lo}, {hi}]{unit}")
        where = e.get("location", "")
        if e.get("sensor"):
            where = f"{where}:{e['sensor']}"
        table.add_row(
            e["id"],
            where,
            ",".join(e.get("channels", {}).get("default", [])),
            "\n".join(params) or "-",
            e.get("reference", ""),
        )
    return table


def plan_table(plan: list[PlannedRun], title: str) -> Table:
    """`uavsim campaign expand`: one row per planned run."""
    table = Table(title=title)
    for col in ("#", "id", "fault", "channel", "phase", "onset", "params", "seed", "baseline"):
        table.add_column(col)
    for i, p in enumerate(plan):
        f = p.fault
        if f is None:
            table.add_row(str(i), p.id, "-", "-", "-", "-", "-", str(p.run.seed), "-")
            continue
        if f.get("onset_time_s") is not None:
            onset = f"t={f['onset_time_s']:.2f} s"
        else:
            onset = f"+{f['onset_offset_s']:.2f} s"
        shown = f.get("sweep") or f.get("params") or {}
        params = ", ".join(f"{k}={_fmt_value(v)}" for k, v in shown.items())
        table.add_row(
            str(i),
            p.id,
            str(f["id"]),
            str(f["channel"]),
            str(p.phase),
            onset,
            params,
            str(p.run.seed),
            p.baseline_id or "-",
        )
    return table


def matrix_table(report: CampaignReport) -> Table:
    """The fault x phase -> worst outcome matrix; a cell with several runs shows how many hit the worst."""
    phases = matrix_phases(report.matrix)
    table = Table(title=f"Campaign {report.spec.name}: fault x phase -> effect (worst of the cell)")
    table.add_column("fault", style="bold")
    for ph in phases:
        table.add_column(ph)
    for fid, row in report.matrix.items():
        cells = []
        for ph in phases:
            worst = row.get(ph)
            if worst is None:
                cells.append("")
                continue
            counts = report.matrix_counts[fid][ph]
            n = sum(counts.values())
            text = f"[{OUTCOME_STYLE.get(worst, '')}]{worst}[/]"
            if n > 1:
                text += f" {counts.get(worst, 0)}/{n}"
            cells.append(text)
        table.add_row(fid, *cells)
    return table


def counts_line(report: CampaignReport) -> str:
    """`12 runs in 34.5 s on 2 workers: nominal 3, degraded 5, ...`."""
    parts = [f"{k} {v}" for k, v in report.counts.items() if v]
    return (
        f"{len(report.runs)} runs in {report.wall_time_s:.1f} s on {report.workers} "
        f"worker{'s' if report.workers > 1 else ''}: " + ", ".join(parts)
    )


def metrics_table(title: str, rows: list[tuple[str, str, str]]) -> Table:
    """A `quantity | this model | reference` table for `uavsim validate`."""
    table = Table(title=title)
    table.add_column("quantity")
    table.add_column("this model", justify="right")
    table.add_column("reference", justify="right")
    for r in rows:
        table.add_row(*r)
    return table


def trim_tables(report: dict[str, Any]) -> list[Table]:
    """`uavsim validate trim`: one column per trim point, then its open-loop hold check."""
    points = report.get("points")
    if not isinstance(points, list) or not points:
        return [_kv_table("trim", report)]
    table = Table(title="Trim in level flight, then controls frozen (open-loop hold)")
    table.add_column("quantity")
    for p in points:
        trim = p.get("trim", {})
        table.add_column(
            f"{trim.get('alt_msl_m', 0):g} m / {trim.get('airspeed_mps', 0):g} m/s", justify="right"
        )

    def row(label: str, get: Any) -> None:
        cells = []
        for p in points:
            try:
                cells.append(get(p))
            except (KeyError, TypeError, ValueError):
                cells.append("-")
        table.add_row(label, *cells)

    deg = 180.0 / math.pi
    row("converged", lambda p: "yes" if p["trim"]["converged"] else "NO")
    row("alpha", lambda p: f"{p['trim']['alpha_rad'] * deg:.2f} deg")
    row("pitch", lambda p: f"{p['trim']['pitch_rad'] * deg:.2f} deg")
    row("elevator", lambda p: f"{p['trim']['elevator_rad'] * deg:.2f} deg")
    row("throttle", lambda p: f"{p['trim']['throttle_norm']:.3f}")
    row("residual u/w dot", lambda p: f"{p['trim']['udot_mps2']:.1e} / {p['trim']['wdot_mps2']:.1e} m/s²")
    row("hold duration", lambda p: f"{p['duration_s']:g} s")
    row("altitude drift", lambda p: f"{p['alt_drift_m']:+.2f} m")
    row("altitude range", lambda p: f"{p['alt_range_m'][0]:.2f} .. {p['alt_range_m'][1]:.2f} m")
    row("airspeed drift", lambda p: f"{p['airspeed_drift_mps']:+.3f} m/s")
    row("roll at end", lambda p: f"{p['roll_end_deg']:+.2f} deg")
    return [table]


def _kv_table(title: str, data: dict[str, Any]) -> Table:
    t = Table(title=title)
    t.add_column("quantity")
    t.add_column("value", justify="right")
    for k, v in data.items():
        t.add_row(str(k), _fmt_value(v) if not isinstance(v, dict | list) else str(v))
    return t


def critical_results(critical: dict[str, Any]) -> list[str]:
    """`uavsim campaign run` with a critical search: one line per fault x phase x boundary (fits a log)."""
    out = []
    for c in critical.get("cells", []):
        for b in c["boundaries"]:
            out.append(f"{c['fault']} {c['phase']}: {b['message']}")
    return out


def critical_line(critical: dict[str, Any]) -> str:
    """The search's run count against the equivalent grids'."""
    return (
        f"critical search: {critical['total_runs']} runs ({critical['runs']} probe runs + "
        f"{critical['baseline_runs']} baselines); the grids of the same resolution: {critical['grid_total_runs']}"
    )
