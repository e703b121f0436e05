"""The critical-amplitude results (`CriticalReport` as JSON) as table rows and sentences: the campaign report
and the CLI show the same (docs/campaigns.md)."""

from typing import Any


def _g(x: Any) -> str:
    return "–" if x is None else f"{x:.6g}"


def critical_table(critical: dict[str, Any]) -> tuple[list[str], list[list[str]]]:
    """One row per searched fault x phase x boundary: the critical amplitude with its bracket, runs vs the grid."""
    head = ["fault", "phase", "parameter", "reaches", "critical", "bracket", "status", "probes", "runs", "grid runs"]
    body = []
    for c in critical.get("cells", []):
        for b in c["boundaries"]:
            bracket = "–" if b["bracket_low"] is None else f"{_g(b['bracket_low'])}–{_g(b['bracket_high'])}"
            status = b["status"] + (" (non-monotone)" if b["contradictions"] else "")
            body.append(
                [
                    f"{c['fault']} [{','.join(c['channels'])}]",
                    c["phase"],
                    f"{c['param']} ({c['unit']})" if c["unit"] else c["param"],
                    b["boundary"],
                    _g(b["estimate"]) if b["status"] == "found" else "–",
                    bracket,
                    status,
                    str(len(c["probes"])),
                    str(c["runs"]),
                    str(c["grid_runs"]),
                ]
            )
    return head, body


def critical_lines(critical: dict[str, Any]) -> list[str]:
    """The search's cost against the equivalent grids, and what a crossing means."""
    runs, grid, base = critical["runs"], critical["grid_runs"], critical["baseline_runs"]
    cells = critical.get("cells", [])
    reps = cells[0]["repetitions"] if cells else 0
    saved = 1.0 - critical["total_runs"] / critical["grid_total_runs"] if critical["grid_total_runs"] else 0.0
    return [
        f"{runs} fault runs + {base} baselines = {critical['total_runs']} runs; a grid of the same resolution "
        f"(spacing = tolerance) flies {grid} + {base} = {critical['grid_total_runs']} "
        f"({saved:.0%} fewer by bisection).",
        f"Each probe flies {reps} repetition(s); it has crossed when at least "
        f"{cells[0]['fraction'] if cells else 0.5:.0%} of them reach the class or worse. "
        "The bracket holds the change; 'critical' is its midpoint.",
    ]
