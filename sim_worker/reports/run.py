"""The damage report of one run as HTML and PDF (docs/reports.md): mission and fault, the outcome and its
metrics, the judgement and its evidence, the damage effect against the baseline and the airframe's limits,
figures of the state against the baseline, the event timeline, and how to reproduce the run.

Input: the run's `summary.json` row and its (and its baseline's) recorded series.
"""

import base64
import html
import io
import json
import math
from typing import Any

import numpy as np
from fpdf import FPDF

import sim_worker
from sim_worker.engine.result import RunResult
from sim_worker.reports.common import latin as _latin
from sim_worker.reports.common import plt
from sim_worker.reports.common import png as _png

FIGURES: tuple[tuple[str, tuple[tuple[str, str, float], ...]], ...] = (
    ("Altitude and airspeed", (("alt_agl_m", "height above ground, m", 1.0), ("airspeed_mps", "airspeed, m/s", 1.0))),
    ("Attitude", (("roll_rad", "roll, deg", 180 / math.pi), ("pitch_rad", "pitch, deg", 180 / math.pi))),
    (
        "Body rates",
        (
            ("p_radps", "p, deg/s", 180 / math.pi),
            ("q_radps", "q, deg/s", 180 / math.pi),
            ("r_radps", "r, deg/s", 180 / math.pi),
        ),
    ),
    (
        "Throttle and surfaces",
        (
            ("pos_throttle_norm", "throttle", 1.0),
            ("pos_front_left_aileron_rad", "left aileron, deg", 180 / math.pi),
            ("pos_left_ruddervator_rad", "left ruddervator, deg", 180 / math.pi),
        ),
    ),
)


def _marks(ax: Any, onset_s: float | None, detected_s: float | None) -> None:
    if onset_s is not None:
        ax.axvline(onset_s, color="#c62828", lw=1, ls="--", label="fault onset")
    if detected_s is not None:
        ax.axvline(detected_s, color="#6a1b9a", lw=1, ls=":", label="detected")


def state_figures(
    run: RunResult, baseline: RunResult | None, *, onset_s: float | None, detected_s: float | None
) -> list[tuple[str, bytes]]:
    """The run's state against its baseline's, with the onset and the detection marked; and the ground track."""
    out = []
    t = run.columns["t_s"]
    for title, signals in FIGURES:
        fig, axes = plt.subplots(len(signals), 1, figsize=(7.5, 1.7 * len(signals)), sharex=True, squeeze=False)
        for ax, (col, label, scale) in zip(axes[:, 0], signals, strict=True):
            if baseline is not None and col in baseline.columns:
                ax.plot(baseline.columns["t_s"], baseline.columns[col] * scale, color="#9e9e9e", lw=1, label="baseline")
            if col in run.columns:
                ax.plot(t, run.columns[col] * scale, color="#1565c0", lw=1, label="run")
            _marks(ax, onset_s, detected_s)
            ax.set_ylabel(label, fontsize=7)
            ax.tick_params(labelsize=7)
        axes[0, 0].legend(fontsize=6, loc="best")
        axes[-1, 0].set_xlabel("t, s", fontsize=7)
        axes[0, 0].set_title(title, fontsize=9)
        out.append((title, _png(fig)))
    fig, ax = plt.subplots(figsize=(6.0, 4.0))
    if baseline is not None:
        ax.plot(baseline.columns["east_m"], baseline.columns["north_m"], color="#9e9e9e", lw=1, label="baseline")
    ax.plot(run.columns["east_m"], run.columns["north_m"], color="#1565c0", lw=1, label="run")
    m = run.spec.mission
    ax.plot([m.target_east_m], [m.target_north_m], "x", color="#c62828", ms=10, label="target")
    if onset_s is not None:
        k = min(int(np.searchsorted(t, onset_s)), t.size - 1)
        ax.plot([run.columns["east_m"][k]], [run.columns["north_m"][k]], "o", color="#c62828", label="onset")
    ax.set_xlabel("east, m", fontsize=7)
    ax.set_ylabel("north, m", fontsize=7)
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(fontsize=6)
    ax.set_title("Ground track", fontsize=9)
    out.append(("Ground track", _png(fig)))
    return out


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.3g}" if abs(v) < 1e4 else f"{v:.0f}"
    return "-" if v is None else str(v)


def sections(row: dict[str, Any], run: RunResult) -> list[tuple[str, list[list[str]]]]:
    """The report's tables: (title, rows; the first row is the header)."""
    f = row.get("fault") or {}
    m = run.spec.mission
    out: list[tuple[str, list[list[str]]]] = [
        (
            "Mission and fault",
            [
                ["item", "value"],
                ["run", row["id"]],
                [
                    "mission",
                    f"{m.name}: cruise {m.cruise_alt_agl_m:.0f} m AGL, target {m.target_north_m:.0f} m N / "
                    f"{m.target_east_m:.0f} m E, wind {m.wind_north_mps:.1f} N / {m.wind_east_mps:.1f} E m/s, "
                    f"turbulence {m.turbulence}",
                ],
                ["fault", f"{f.get('id', 'none (baseline)')} on {f.get('channel', '-')}"],
                ["parameters", json.dumps(f.get("params", {}), sort_keys=True)],
                ["onset", f"{f.get('onset_phase', '-')} + {_fmt(f.get('onset_offset_s'))} s"],
                ["outcome", str(row.get("outcome"))],
            ],
        ),
        ("Metrics", [["metric", "value"], *[[k, _fmt(v)] for k, v in (row.get("metrics") or {}).items()]]),
    ]
    dx = row.get("diagnosis")
    if dx:
        rows = [
            ["item", "value"],
            ["judgement", dx.get("summary", "")],
            ["component / mode / channel", f"{dx.get('component')} / {dx.get('mode')} / {dx.get('channel')}"],
            ["detected at", f"{_fmt(dx.get('detection_time_s'))} s"],
        ]
        for ev in dx.get("evidence", [])[:8]:
            ref = _fmt(ev.get("reference"))
            value = f"{_fmt(ev['value'])} {ev.get('unit', '')} (fault-free {ref}) {ev.get('text', '')}"
            rows.append([f"evidence: {ev['feature']}", value])
        out.append(("Judgement and evidence", rows))
    dmg = row.get("damage")
    if dmg:
        base = dmg.get("baseline_platform") or {}
        rows = [["figure", "run", "baseline", "limit", "exceeded"]]
        limits = {lim["name"]: lim for lim in dmg.get("limits", [])}
        names = {
            "peak_load_factor_g": "load factor, positive",
            "min_load_factor_g": "load factor, negative",
            "peak_dynamic_pressure_pa": "dynamic pressure",
            "peak_airspeed_mps": "airspeed",
            "stall_time_s": "time stalled",
        }
        for k, v in dmg["platform"].items():
            lim = limits.get(names.get(k, ""))
            rows.append(
                [
                    k,
                    _fmt(v),
                    _fmt(base.get(k)),
                    _fmt(lim["limit"]) if lim else "",
                    ("YES" if lim["exceeded"] else "no") if lim else "",
                ]
            )
        for k, v in dmg["mission"].items():
            rows.append([f"mission: {k}", _fmt(v), "", "", ""])
        out.append(("Damage effect", rows))
    out.append(
        (
            "Event timeline",
            [
                ["t, s", "kind", "name", "reason"],
                *[[f"{e['t_s']:.2f}", e["kind"], e["name"], e.get("reason", "")] for e in row.get("events", [])],
            ],
        )
    )
    out.append(
        (
            "Reproduce",
            [
                ["item", "value"],
                ["seed", str(run.spec.seed)],
                ["software", f"uavsim {sim_worker.__version__}"],
                ["command", "uavsim run spec.json --out run.parquet (spec.json: the RunSpec below)"],
                ["spec", run.spec.model_dump_json()],
            ],
        )
    )
    return out


def render_run_html(row: dict[str, Any], run: RunResult, figures: list[tuple[str, bytes]]) -> str:
    """A self-contained HTML page."""
    e = html.escape
    parts = [
        "<!doctype html><html><head><meta charset='utf-8'>",
        f"<title>Run report: {e(row['id'])}</title>",
        "<style>body{font-family:sans-serif;max-width:1000px;margin:auto}table{border-collapse:collapse;"
        "font-size:12px}td,th{border:1px solid #ccc;padding:2px 6px;vertical-align:top;word-break:break-word}"
        "th{background:#eee}</style></head><body>",
        f"<h1>Run report: {e(row['id'])}</h1>",
    ]
    for title, rows in sections(row, run):
        parts.append(f"<h2>{e(title)}</h2><table><tr>" + "".join(f"<th>{e(h)}</th>" for h in rows[0]) + "</tr>")
        parts += ["<tr>" + "".join(f"<td>{e(c)}</td>" for c in r) + "</tr>" for r in rows[1:]]
        parts.append("</table>")
    for title, png in figures:
        parts.append(
            f"<h2>{e(title)}</h2><img alt='{e(title)}' src='data:image/png;base64,{base64.b64encode(png).decode()}'>"
        )
    parts.append("</body></html>")
    return "\n".join(parts)


def run_report(row: dict[str, Any], run: RunResult, baseline: RunResult | None, *, fmt: str) -> bytes:
    """The run's damage report as `fmt` (html or pdf) bytes, from its summary row and series (CLI and service)."""
    onset = next((e["t_s"] for e in row.get("events", []) if e["kind"] == "fault_onset"), None)
    dx = row.get("diagnosis") or {}
    detected = dx.get("detection_time_s") if dx.get("detected") else None
    figures = state_figures(run, baseline, onset_s=onset, detected_s=detected)
    if fmt == "html":
        return render_run_html(row, run, figures).encode()
    return render_run_pdf(row, run, figures)


def render_run_pdf(row: dict[str, Any], run: RunResult, figures: list[tuple[str, bytes]]) -> bytes:
    """The same as a PDF (A4 portrait)."""
    pdf = FPDF(format="A4")
    pdf.set_auto_page_break(auto=True, margin=12)
    pdf.set_title(f"Run report: {row['id']}")
    pdf.set_creator("uavsim")
    pdf.add_page()
    pdf.set_font("Helvetica", "B", 14)
    pdf.multi_cell(0, 8, _latin(f"Run report: {row['id']}"), new_x="LMARGIN", new_y="NEXT")
    for title, rows in sections(row, run):
        pdf.ln(2)
        pdf.set_font("Helvetica", "B", 10)
        pdf.cell(0, 6, _latin(title), new_x="LMARGIN", new_y="NEXT")
        pdf.set_font("Helvetica", size=7)
        with pdf.table(text_align="LEFT") as table:
            for r in rows:
                tr = table.row()
                for c in r:
                    tr.cell(_latin(c if len(c) < 1500 else c[:1497] + "..."))
    for title, png in figures:
        pdf.add_page()
        pdf.set_font("Helvetica", "B", 10)
        pdf.cell(0, 6, _latin(title), new_x="LMARGIN", new_y="NEXT")
        pdf.image(io.BytesIO(png), w=pdf.epw)
    return bytes(pdf.output())
