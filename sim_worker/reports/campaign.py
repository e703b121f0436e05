"""The campaign report as HTML and PDF, and its tables as CSV (docs/reports.md).

Rendered from `CampaignStatistics` (sim_worker/campaign/statistics.py) and, where the runs were analysed, the
diagnosis scores (`sim_worker.diagnosis.evaluate.aggregate`). Figures are drawn with matplotlib (Agg, no
display); the PDF is laid out with fpdf2. Both are pure Python: a worker or the CLI makes them, no browser.
"""

import base64
import csv
import html
import io
import math
from pathlib import Path
from typing import Any

from fpdf import FPDF

from sim_worker.campaign.critical_table import critical_lines, critical_table
from sim_worker.campaign.statistics import OUTCOMES, CampaignStatistics, campaign_statistics, diagnosis_scores
from sim_worker.reports.common import latin as _latin
from sim_worker.reports.common import plt
from sim_worker.reports.common import png as _png

OUTCOME_COLOURS = {
    "nominal": "#2e7d32",
    "degraded": "#f9a825",
    "mission_failed": "#ef6c00",
    "lost_control": "#c62828",
    "error": "#6d4c41",
}


def matrix_figure(st: CampaignStatistics) -> bytes:
    """Stacked class shares per cell: faults down (catalog order), phases across (mission order)."""
    rows, cols = len(st.faults), len(st.phases)
    fig, ax = plt.subplots(figsize=(1.6 + 1.3 * cols, 0.9 + 0.42 * rows))
    for i, f in enumerate(st.faults):
        for j, p in enumerate(st.phases):
            cell = st.cells.get((f, p))
            if cell is None:
                continue
            x = float(j)
            for o in OUTCOMES:
                share = cell.shares[o.value].fraction
                if share > 0:
                    ax.barh(i, share * 0.9, left=x, height=0.7, color=OUTCOME_COLOURS[o.value])
                    x += share * 0.9
            ax.text(j + 0.45, i, f"n={cell.n}", ha="center", va="center", fontsize=7, color="white")
    ax.set_yticks(range(rows), st.faults, fontsize=8)
    ax.set_xticks([j + 0.45 for j in range(cols)], st.phases, fontsize=8)
    ax.invert_yaxis()
    ax.set_xlim(-0.05, cols)
    handles = [plt.Rectangle((0, 0), 1, 1, color=OUTCOME_COLOURS[o.value]) for o in OUTCOMES]
    ax.legend(handles, [o.value for o in OUTCOMES], fontsize=7, ncol=5, loc="upper center", bbox_to_anchor=(0.5, -0.08))
    ax.set_title("Outcome classes per fault x phase (share of the cell's runs)", fontsize=9)
    return _png(fig)


def curve_figure(st: CampaignStatistics) -> bytes | None:
    """Sensitivity curves: share of runs worse than nominal and median miss distance vs amplitude."""
    if not st.curves:
        return None
    n = len(st.curves)
    fig, axes = plt.subplots(n, 1, figsize=(6.5, 2.1 * n), squeeze=False)
    for ax, c in zip(axes[:, 0], st.curves, strict=True):
        ax.plot(c.amplitude, c.worse_than_nominal, "o-", color="#c62828", label="worse than nominal")
        ax.set_ylim(-0.05, 1.05)
        ax.set_ylabel("share", fontsize=8)
        ax.set_xlabel(c.param, fontsize=8)
        ax.set_title(f"{c.fault}, onset in {c.phase}", fontsize=9)
        ax2 = ax.twinx()
        ax2.plot(c.amplitude, c.median.get("miss_distance_m", []), "s--", color="#1565c0", label="median miss (m)")
        ax2.set_ylabel("miss, m", fontsize=8)
        ax.legend(loc="upper left", fontsize=7)
        ax2.legend(loc="lower right", fontsize=7)
    fig.tight_layout()
    return _png(fig)


def confusion_figure(scores: dict[str, Any]) -> bytes | None:
    """The diagnosis's mode confusion matrix (flown mode down, judged mode across)."""
    conf: dict[str, dict[str, int]] = scores.get("confusion_mode") or {}
    if not conf:
        return None
    truth = sorted(conf)
    judged = sorted({j for row in conf.values() for j in row} | set(truth))
    fig, ax = plt.subplots(figsize=(1.5 + 0.42 * len(judged), 1.0 + 0.36 * len(truth)))
    grid = [[conf[t].get(j, 0) for j in judged] for t in truth]
    ax.imshow(grid, cmap="Blues", aspect="auto")
    for i, row in enumerate(grid):
        for j, v in enumerate(row):
            if v:
                ax.text(j, i, str(v), ha="center", va="center", fontsize=7)
    ax.set_yticks(range(len(truth)), truth, fontsize=7)
    ax.set_xticks(range(len(judged)), judged, fontsize=7, rotation=60, ha="right")
    ax.set_ylabel("flown")
    ax.set_xlabel("judged")
    ax.set_title("Diagnosis: mode confusion", fontsize=9)
    return _png(fig)


def _fmt_share(s: Any) -> str:
    return f"{s.k}/{s.n} ({s.low:.0%}–{s.high:.0%})"


def cell_table(st: CampaignStatistics) -> tuple[list[str], list[list[str]]]:
    """One row per cell: classes with their 95 % Wilson intervals, and the miss distance's distribution."""
    head = ["fault", "phase", "runs", *[o.value for o in OUTCOMES], "miss median (p10–p90), m"]
    body = []
    for f in st.faults:
        for p in st.phases:
            c = st.cells.get((f, p))
            if c is None:
                continue
            miss = c.metrics.get("miss_distance_m")
            body.append(
                [
                    f,
                    p,
                    str(c.n),
                    *[_fmt_share(c.shares[o.value]) for o in OUTCOMES],
                    f"{miss.median:.0f} ({miss.p10:.0f}–{miss.p90:.0f})" if miss else "–",
                ]
            )
    return head, body


def critical_figure(critical: dict[str, Any]) -> bytes | None:
    """Per searched cell: each probe's share of runs reaching each boundary, with the brackets shaded."""
    cells = critical.get("cells", [])
    if not cells:
        return None
    fig, axes = plt.subplots(len(cells), 1, figsize=(6.5, 1.9 * len(cells)), squeeze=False)
    for ax, c in zip(axes[:, 0], cells, strict=True):
        for b in c["boundaries"]:
            colour = OUTCOME_COLOURS[b["boundary"]]
            xs = [sh["amplitude"] for sh in b["shares"] if sh["n"]]
            ys = [sh["k"] / sh["n"] for sh in b["shares"] if sh["n"]]
            ax.plot(xs, ys, "o-", color=colour, label=f"reaches {b['boundary']}", ms=4)
            if b["bracket_low"] is not None:
                ax.axvspan(b["bracket_low"], b["bracket_high"], color=colour, alpha=0.25)
        ax.axhline(c["fraction"], color="grey", lw=0.8, ls=":")
        ax.set_ylim(-0.05, 1.05)
        ax.set_ylabel("share", fontsize=8)
        ax.set_xlabel(f"{c['param']} ({c['unit']})" if c["unit"] else c["param"], fontsize=8)
        ax.set_title(f"{c['fault']}, onset in {c['phase']}: {len(c['probes'])} probes", fontsize=9)
        ax.legend(fontsize=7, loc="center right")
    fig.tight_layout()
    return _png(fig)


def write_csv(st: CampaignStatistics, out_dir: Path, critical: dict[str, Any] | None = None) -> list[Path]:
    """The report's tables as CSV: cells (fractions and intervals, metric distributions) and curves."""
    out_dir.mkdir(parents=True, exist_ok=True)
    cells = out_dir / "cells.csv"
    with cells.open("w", newline="") as fh:
        w = csv.writer(fh)
        head = ["fault", "phase", "runs"]
        for o in OUTCOMES:
            head += [f"{o.value}_k", f"{o.value}_fraction", f"{o.value}_low95", f"{o.value}_high95"]
        metric_names = sorted({m for c in st.cells.values() for m in c.metrics})
        for m in metric_names:
            head += [f"{m}_median", f"{m}_p10", f"{m}_p90", f"{m}_mean"]
        w.writerow(head)
        for f in st.faults:
            for p in st.phases:
                c = st.cells.get((f, p))
                if c is None:
                    continue
                row: list[Any] = [f, p, c.n]
                for o in OUTCOMES:
                    s = c.shares[o.value]
                    row += [s.k, f"{s.fraction:.6g}", f"{s.low:.6g}", f"{s.high:.6g}"]
                for m in metric_names:
                    d = c.metrics.get(m)
                    row += [f"{v:.6g}" for v in (d.median, d.p10, d.p90, d.mean)] if d else ["", "", "", ""]
                w.writerow(row)
    curves = out_dir / "curves.csv"
    with curves.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["fault", "param", "phase", "amplitude", "runs", "worse_than_nominal", "miss_median_m"])
        for cv in st.curves:
            for i, a in enumerate(cv.amplitude):
                miss = cv.median.get("miss_distance_m", [math.nan] * len(cv.amplitude))[i]
                w.writerow([cv.fault, cv.param, cv.phase, a, cv.n[i], cv.worse_than_nominal[i], miss])
    if not critical:
        return [cells, curves]
    crit = out_dir / "critical.csv"
    with crit.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(
            ["fault", "channels", "phase", "param", "unit", "boundary", "status", "direction", "estimate",
             "bracket_low", "bracket_high", "probes", "runs", "grid_points", "grid_runs", "contradictions"]
        )  # fmt: skip
        for c in critical.get("cells", []):
            for b in c["boundaries"]:
                w.writerow(
                    [c["fault"], " ".join(c["channels"]), c["phase"], c["param"], c["unit"], b["boundary"],
                     b["status"], b["direction"] or "", b["estimate"] if b["status"] == "found" else "",
                     "" if b["bracket_low"] is None else b["bracket_low"],
                     "" if b["bracket_high"] is None else b["bracket_high"], len(c["probes"]), c["runs"],
                     c["grid_points"], c["grid_runs"], " ".join(f"{a:.6g}" for a in b["contradictions"])]
                )  # fmt: skip
    return [cells, curves, crit]


def _figures(
    st: CampaignStatistics, scores: dict[str, Any] | None, critical: dict[str, Any] | None = None
) -> list[tuple[str, bytes]]:
    figs = [("Fault x phase matrix", matrix_figure(st))]
    curve = curve_figure(st)
    if curve is not None:
        figs.append(("Sensitivity curves", curve))
    crit = critical_figure(critical) if critical else None
    if crit is not None:
        figs.append(("Critical-amplitude probes", crit))
    conf = confusion_figure(scores) if scores else None
    if conf is not None:
        figs.append(("Diagnosis confusion matrix", conf))
    return figs


def _score_lines(scores: dict[str, Any] | None) -> list[str]:
    if not scores:
        return []
    d = scores.get("detection_delay_s") or {}

    def pct(x: Any) -> str:
        return f"{x:.1%}" if isinstance(x, int | float) else "–"

    return [
        f"Runs with a signature: {scores.get('with_signature')} (without: {scores.get('without_signature')})",
        f"Component / mode / channel accuracy: {pct(scores.get('component_accuracy'))} / "
        f"{pct(scores.get('mode_accuracy'))} / {pct(scores.get('channel_accuracy'))}",
        f"Detection delay p50 / p90: {d.get('p50')} / {d.get('p90')} s",
        f"False alarms: {scores.get('false_alarms')} in {scores.get('fault_free_hours', 0):.2f} fault-free hours",
    ]


def render_html(
    st: CampaignStatistics,
    *,
    title: str,
    meta: list[str],
    scores: dict[str, Any] | None,
    critical: dict[str, Any] | None = None,
) -> str:
    """A self-contained HTML page (figures inline)."""
    e = html.escape
    head, body = cell_table(st)
    parts = [
        "<!doctype html><html><head><meta charset='utf-8'>",
        f"<title>{e(title)}</title>",
        "<style>body{font-family:sans-serif;max-width:1100px;margin:auto}table{border-collapse:collapse;"
        "font-size:12px}td,th{border:1px solid #ccc;padding:2px 6px}th{background:#eee}</style></head><body>",
        f"<h1>{e(title)}</h1>",
        "<ul>" + "".join(f"<li>{e(m)}</li>" for m in meta) + "</ul>",
        "<h2>Summary per fault</h2>",
        *[f"<p>{e(s)}</p>" for s in st.summaries.values()],
        "<h2>Cells (classes with 95 % Wilson intervals)</h2><table><tr>",
        "".join(f"<th>{e(h)}</th>" for h in head) + "</tr>",
        *["<tr>" + "".join(f"<td>{e(c)}</td>" for c in row) + "</tr>" for row in body],
        "</table>",
    ]
    if critical:
        chead, cbody = critical_table(critical)
        parts += [
            "<h2>Critical amplitudes</h2>",
            *[f"<p>{e(x)}</p>" for x in critical_lines(critical)],
            "<table><tr>" + "".join(f"<th>{e(h)}</th>" for h in chead) + "</tr>",
            *["<tr>" + "".join(f"<td>{e(c)}</td>" for c in row) + "</tr>" for row in cbody],
            "</table>",
        ]
    lines = _score_lines(scores)
    if lines:
        parts += ["<h2>Diagnosis</h2><ul>", *[f"<li>{e(x)}</li>" for x in lines], "</ul>"]
    for name, png in _figures(st, scores, critical):
        parts.append(
            f"<h2>{e(name)}</h2><img alt='{e(name)}' src='data:image/png;base64,{base64.b64encode(png).decode()}'>"
        )
    parts.append("</body></html>")
    return "\n".join(parts)


def render_pdf(
    st: CampaignStatistics,
    *,
    title: str,
    meta: list[str],
    scores: dict[str, Any] | None,
    critical: dict[str, Any] | None = None,
) -> bytes:
    """The same content as a PDF (A4, landscape)."""
    pdf = FPDF(orientation="L", format="A4")
    pdf.set_auto_page_break(auto=True, margin=12)
    pdf.set_title(title)
    pdf.set_creator("uavsim")
    pdf.add_page()
    pdf.set_font("Helvetica", "B", 15)
    pdf.multi_cell(0, 8, _latin(title), new_x="LMARGIN", new_y="NEXT")
    pdf.set_font("Helvetica", size=9)
    for m in meta:
        pdf.multi_cell(0, 5, _latin(m), new_x="LMARGIN", new_y="NEXT")
    pdf.ln(2)
    pdf.set_font("Helvetica", "B", 11)
    pdf.cell(0, 7, "Summary per fault", new_x="LMARGIN", new_y="NEXT")
    pdf.set_font("Helvetica", size=8)
    for s in st.summaries.values():
        pdf.multi_cell(0, 4.5, _latin(s), new_x="LMARGIN", new_y="NEXT")
        pdf.ln(1)
    pdf.add_page()
    pdf.set_font("Helvetica", "B", 11)
    pdf.cell(0, 7, "Cells: outcome classes with 95 % Wilson intervals", new_x="LMARGIN", new_y="NEXT")
    head, body = cell_table(st)
    pdf.set_font("Helvetica", size=7)
    with pdf.table(col_widths=(34, 16, 10, 26, 26, 26, 26, 26, 34), text_align="LEFT") as table:
        for row in [head, *body]:
            r = table.row()
            for c in row:
                r.cell(_latin(c))
    if critical:
        pdf.add_page()
        pdf.set_font("Helvetica", "B", 11)
        pdf.cell(0, 7, "Critical amplitudes", new_x="LMARGIN", new_y="NEXT")
        pdf.set_font("Helvetica", size=8)
        for x in critical_lines(critical):
            pdf.multi_cell(0, 4.5, _latin(x), new_x="LMARGIN", new_y="NEXT")
        pdf.ln(1)
        chead, cbody = critical_table(critical)
        pdf.set_font("Helvetica", size=7)
        with pdf.table(col_widths=(44, 14, 32, 24, 20, 36, 34, 14, 12, 16), text_align="LEFT") as table:
            for row in [chead, *cbody]:
                r = table.row()
                for c in row:
                    r.cell(_latin(c))
    lines = _score_lines(scores)
    if lines:
        pdf.ln(3)
        pdf.set_font("Helvetica", "B", 11)
        pdf.cell(0, 7, "Diagnosis", new_x="LMARGIN", new_y="NEXT")
        pdf.set_font("Helvetica", size=9)
        for x in lines:
            pdf.multi_cell(0, 5, _latin(x), new_x="LMARGIN", new_y="NEXT")
    for name, png in _figures(st, scores, critical):
        pdf.add_page()
        pdf.set_font("Helvetica", "B", 11)
        pdf.cell(0, 7, _latin(name), new_x="LMARGIN", new_y="NEXT")
        pdf.image(io.BytesIO(png), w=min(270.0, pdf.epw), keep_aspect_ratio=True, h=pdf.eph - 12)
    return bytes(pdf.output())


def campaign_report(
    rows: list[dict[str, Any]],
    *,
    spec: dict[str, Any],
    name: str,
    source: str,
    fmt: str,
    critical: dict[str, Any] | None = None,
) -> bytes:
    """The campaign report as `fmt` (html or pdf) bytes from its summary rows and spec, with the critical-amplitude
    searches when it had any (CLI and service)."""
    st = campaign_statistics(rows)
    scores = diagnosis_scores(rows)
    title = f"Campaign report: {spec.get('name', name)}"
    mission = spec.get("mission")
    meta = [
        f"{st.runs} runs ({st.baselines} baselines), mission "
        f"{mission.get('name') if isinstance(mission, dict) else mission}, seed {spec.get('seed')}, "
        f"{spec.get('repetitions', 1)} repetition(s)",
        f"faults (catalog order): {', '.join(st.faults)}; phases (mission order): {', '.join(st.phases)}",
        f"source: {source}",
    ]
    if fmt == "html":
        return render_html(st, title=title, meta=meta, scores=scores, critical=critical).encode()
    return render_pdf(st, title=title, meta=meta, scores=scores, critical=critical)
