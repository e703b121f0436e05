"""The validation report of a comparison (run vs flight, flight vs flight) and of a parameter fit, as a
self-contained HTML page (prints cleanly to PDF) or a PDF (docs/flights.md §10).

Compare: the two records (names, ids, spec, source), the platform version and the date, the alignment used,
the per-channel table (RMSE, max error, Pearson r, Theil's U) with what the numbers mean, and an overlay of
every compared channel (B moved onto A's time base by the alignment lag) with its error below.
Fit: the parameters before and after with their 95 % intervals, the replay's departure per channel before
and after, and the model's response before and after over the record.
"""

from __future__ import annotations

import base64
import html
import io
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime

import numpy as np
from fpdf import FPDF

import sim_worker
from sim_worker.flights.compare import ChannelMetrics, Comparison
from sim_worker.flights.fit import Z95, FitResult
from sim_worker.reports.common import latin, plt, png

MAX_PLOT_POINTS = 4000  # per line: a 30-minute log at 50 Hz is 90 000 samples, far more than a figure shows
Rows = list[list[str]]
Figures = list[tuple[str, bytes]]
Sections = list[tuple[str, Rows]]

MEANING: Rows = [
    ["figure", "what it says"],
    ["RMSE", "root-mean-square of B - A over the overlap, in the channel's unit: the typical error"],
    ["max |error|", "the largest single error over the overlap, in the channel's unit"],
    [
        "Pearson r",
        "correlation of the two curves' shapes, -1..1 (1: they move together; blank when one side is constant); "
        "it ignores offsets and scale",
    ],
    [
        "Theil's U",
        "RMSE / (rms(A) + rms(B)), 0..1: 0 a perfect match, 1 the worst; below about 0.3 is commonly read as good "
        "agreement in flight-simulation validation (Jategaonkar 2015, ch. 12)",
    ],
]


@dataclass
class Side:
    """One compared record, as the report names it: a title and item/value rows (ids, source, spec...)."""

    name: str
    items: list[tuple[str, str]] = field(default_factory=list)


def _fmt(v: float | None, digits: int = 4) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return f"{v:.{digits}g}"


def _r(v: float | None) -> str:
    """A correlation to four decimals (0.99995 reads 1.0000, never a bare 1)."""
    return "-" if v is None else f"{v:.4f}"


def _thin(*arrays: np.ndarray) -> list[np.ndarray]:
    step = max(1, math.ceil(arrays[0].size / MAX_PLOT_POINTS))
    return [a[::step] for a in arrays]


def aligned(
    a_cols: Mapping[str, np.ndarray], b_cols: Mapping[str, np.ndarray], comparison: Comparison, channel: str
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A's time and values over the overlap, and B's values at those instants after the alignment lag (the core's
    `compare` does the same; headings compared by their wrapped difference)."""
    ta = np.asarray(a_cols["t_s"], dtype=np.float64)
    tb = np.asarray(b_cols["t_s"], dtype=np.float64)
    lag = comparison.lag_s
    lo, hi = max(ta[0], tb[0] - lag), min(ta[-1], tb[-1] - lag)
    sel = (ta >= lo - 1e-9) & (ta <= hi + 1e-9)
    t = ta[sel]
    x = np.asarray(a_cols[channel], dtype=np.float64)[sel]
    y = np.interp(t + lag, tb, np.asarray(b_cols[channel], dtype=np.float64))
    if channel == "imu_yaw_rad":
        y = x - np.remainder(x - y + math.pi, 2 * math.pi) + math.pi
    return t, x, y


def overlay_figures(
    a_cols: Mapping[str, np.ndarray], b_cols: Mapping[str, np.ndarray], comparison: Comparison
) -> list[tuple[str, bytes]]:
    """One figure per compared channel: A and the aligned B, and B - A below."""
    out = []
    for m in comparison.channels:
        t, x, y = _thin(*aligned(a_cols, b_cols, comparison, m.channel))
        fig, (ax, ae) = plt.subplots(
            2, 1, figsize=(7.5, 2.4), sharex=True, gridspec_kw={"height_ratios": [3, 1]}, squeeze=True
        )
        ax.plot(t, x, color="#424242", lw=1, label=f"A: {comparison.a}")
        ax.plot(t, y, color="#1565c0", lw=1, label=f"B: {comparison.b}")
        ax.set_ylabel(m.channel, fontsize=7)
        ax.legend(fontsize=6, loc="best")
        scores = f"RMSE {_fmt(m.rmse)}, r {_r(m.correlation)}, U {_fmt(m.theil_u, 3)}"
        ax.set_title(f"{m.channel}: {scores}", fontsize=8)
        ae.plot(t, y - x, color="#c62828", lw=0.8)
        ae.axhline(0.0, color="#9e9e9e", lw=0.6)
        ae.set_ylabel("B - A", fontsize=7)
        ae.set_xlabel(f"t (A's time base), s; B shifted by {comparison.lag_s:+.3f} s", fontsize=7)
        for a in (ax, ae):
            a.tick_params(labelsize=7)
        out.append((m.channel, png(fig)))
    return out


def _metric_rows(channels: Sequence[ChannelMetrics]) -> Rows:
    return [
        ["channel", "samples", "RMSE", "max |error|", "Pearson r", "Theil's U"],
        *[
            [m.channel, str(m.n), _fmt(m.rmse), _fmt(m.max_abs_error), _r(m.correlation), _fmt(m.theil_u, 3)]
            for m in channels
        ],
    ]


def _header_rows(sides: Sequence[tuple[str, Side]], generated_utc: datetime) -> Rows:
    rows: Rows = [["item", "value"]]
    for label, side in sides:
        rows.append([label, side.name])
        rows += [[f"{label}: {k}", v] for k, v in side.items]
    rows.append(["platform", f"uavsim {sim_worker.__version__}"])
    rows.append(["generated", generated_utc.strftime("%Y-%m-%d %H:%M:%S UTC")])
    return rows


def compare_sections(comparison: Comparison, *, a: Side, b: Side, generated_utc: datetime) -> list[tuple[str, Rows]]:
    """The compare report's tables: (title, rows; the first row is the header)."""
    how = {
        "event": "by a named event in both records",
        "xcorr": "by the lag maximising the cross-correlation of one channel",
        "none": "none (both records on their own time base)",
    }[comparison.alignment]
    return [
        ("Inputs", _header_rows((("A (reference)", a), ("B (compared)", b)), generated_utc)),
        (
            "Alignment",
            [
                ["item", "value"],
                ["method", f"{comparison.alignment}: {how}"],
                ["lag", f"{comparison.lag_s:+.3f} s (B's time = A's time + lag)"],
                ["overlap", f"{comparison.overlap_s:.2f} s compared on A's samples ({comparison.rate_hz:.4g} Hz)"],
            ],
        ),
        ("Agreement per channel", _metric_rows(comparison.channels)),
        ("What the numbers mean", MEANING),
    ]


def fit_sections(result: FitResult, *, record: Side, generated_utc: datetime) -> list[tuple[str, Rows]]:
    """The fit report's tables: inputs, parameters before/after, departure before/after per channel."""
    params: Rows = [["parameter", "before", "after", f"± {Z95:g} sigma", "95 % interval"]]
    for p in result.params:
        iv = result.intervals[p]
        params.append(
            [p, f"{result.start[p]:.4f}", f"{iv.value:.4f}", _fmt(Z95 * iv.sigma), f"{_fmt(iv.low)} .. {_fmt(iv.high)}"]
        )
    after = {m.channel: m for m in result.after.metrics}
    channels: Rows = [["channel", "RMSE before", "RMSE after", "max before", "max after", "U before", "U after"]]
    for m in result.before.metrics:
        n = after.get(m.channel)
        if n is None:
            continue
        channels.append(
            [
                m.channel,
                _fmt(m.rmse),
                _fmt(n.rmse),
                _fmt(m.max_abs_error),
                _fmt(n.max_abs_error),
                _fmt(m.theil_u, 3),
                _fmt(n.theil_u, 3),
            ]
        )
    return [
        ("Inputs", _header_rows((("record", record),), generated_utc)),
        (
            "Fit",
            [
                ["item", "value"],
                ["parameters", ", ".join(result.params)],
                ["fitted channels", ", ".join(result.channels)],
                ["residuals", f"{result.n_residuals} ({result.nfev} evaluations, {result.replays} replays)"],
                ["residual rms", f"before {_fmt(result.residual_rms_before)}, after {_fmt(result.residual_rms_after)}"],
                ["status", result.status],
                ["record sha256", result.record_sha256],
            ],
        ),
        ("Parameters before and after", params),
        (f"Open-loop departure from the record's {result.before.reference}, before and after", channels),
        ("What the numbers mean", MEANING),
    ]


def fit_figures(series: Mapping[str, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]) -> list[tuple[str, bytes]]:
    """Per channel (t, recorded, model before, model after): the three curves."""
    out = []
    for ch, (t, ref, before, after) in series.items():
        t, ref, before, after = _thin(t, ref, before, after)
        fig, ax = plt.subplots(figsize=(7.5, 1.9))
        ax.plot(t, ref, color="#424242", lw=1, label="recorded")
        ax.plot(t, before, color="#9e9e9e", lw=1, ls="--", label="model before")
        ax.plot(t, after, color="#1565c0", lw=1, label="model after")
        ax.set_ylabel(ch, fontsize=7)
        ax.set_xlabel("t, s", fontsize=7)
        ax.tick_params(labelsize=7)
        ax.legend(fontsize=6, loc="best")
        out.append((ch, png(fig)))
    return out


# print: A4 margins, a heading never the last thing on a page, a table row or a figure never split
_CSS = (
    "body{font-family:sans-serif;max-width:1000px;margin:auto;color:#111}"
    "table{border-collapse:collapse;font-size:12px;margin-bottom:8px}"
    "td,th{border:1px solid #ccc;padding:2px 6px;vertical-align:top;word-break:break-word;text-align:left}"
    "th{background:#eee}td:first-child,th:first-child{white-space:nowrap}"
    "figure{margin:6px 0}img{max-width:100%}figcaption{font-size:11px;color:#555}"
    "section{margin-bottom:10px}"
    "@page{size:A4;margin:12mm}"
    "@media print{body{max-width:none}h1,h2{break-after:avoid;page-break-after:avoid}"
    "tr,figure,img{break-inside:avoid;page-break-inside:avoid}"
    "section.head{break-inside:avoid}th{-webkit-print-color-adjust:exact;print-color-adjust:exact}}"
)


def render_html(title: str, sections: Sections, figures: Figures, figures_title: str) -> str:
    """A self-contained page: tables, then the figures inline (PNG data URIs; nothing fetched)."""
    e = html.escape
    parts = [
        "<!doctype html><html lang='en'><head><meta charset='utf-8'>",
        f"<title>{e(title)}</title><style>{_CSS}</style></head><body>",
    ]
    for i, (name, rows) in enumerate(sections):
        # the title and the first table are one block: a printed page never holds the title alone
        head = f"<h1>{e(title)}</h1>" if i == 0 else ""
        parts.append(f"<section class='{'head' if i == 0 else 'part'}'>{head}<h2>{e(name)}</h2><table><tr>")
        parts.append("".join(f"<th>{e(h)}</th>" for h in rows[0]) + "</tr>")
        parts += ["<tr>" + "".join(f"<td>{e(c)}</td>" for c in r) + "</tr>" for r in rows[1:]]
        parts.append("</table></section>")
    if figures:
        parts.append(f"<h2>{e(figures_title)}</h2>")
    for name, img in figures:
        b64 = base64.b64encode(img).decode()
        parts.append(
            f"<figure><img alt='{e(name)}' src='data:image/png;base64,{b64}'>"
            f"<figcaption>{e(name)}</figcaption></figure>"
        )
    parts.append("</body></html>")
    return "\n".join(parts)


def render_pdf(title: str, sections: Sections, figures: Figures, figures_title: str) -> bytes:
    """The same as a PDF (A4 portrait; figures two or three to a page)."""
    pdf = FPDF(format="A4")
    pdf.set_auto_page_break(auto=True, margin=12)
    pdf.set_title(latin(title))
    pdf.set_creator("uavsim")
    pdf.add_page()
    pdf.set_font("Helvetica", "B", 14)
    pdf.multi_cell(0, 8, latin(title), new_x="LMARGIN", new_y="NEXT")
    for name, rows in sections:
        if pdf.get_y() > pdf.h - 40:  # a heading near the bottom goes with its table to the next page
            pdf.add_page()
        pdf.ln(2)
        pdf.set_font("Helvetica", "B", 10)
        pdf.cell(0, 6, latin(name), new_x="LMARGIN", new_y="NEXT")
        pdf.set_font("Helvetica", size=7)
        with pdf.table(text_align="LEFT") as table:
            for r in rows:
                tr = table.row()
                for c in r:
                    tr.cell(latin(c if len(c) < 1500 else c[:1497] + "..."))
    for k, (_name, img) in enumerate(figures):
        if k == 0 or pdf.get_y() > pdf.h - 80:
            pdf.add_page()
            if k == 0:
                pdf.set_font("Helvetica", "B", 10)
                pdf.cell(0, 6, latin(figures_title), new_x="LMARGIN", new_y="NEXT")
        pdf.image(io.BytesIO(img), w=pdf.epw)
    return bytes(pdf.output())


def _render(title: str, sections: Sections, figures: Figures, what: str, fmt: str) -> bytes:
    if fmt == "html":
        return render_html(title, sections, figures, what).encode()
    if fmt == "pdf":
        return render_pdf(title, sections, figures, what)
    raise ValueError(f"format: {fmt!r} is not html or pdf")


def compare_report(
    a_cols: Mapping[str, np.ndarray],
    b_cols: Mapping[str, np.ndarray],
    comparison: Comparison,
    *,
    a: Side,
    b: Side,
    fmt: str,
    generated_utc: datetime | None = None,
) -> bytes:
    """The validation report of `comparison` (the columns it was computed from) as html or pdf bytes."""
    when = generated_utc or datetime.now(UTC)
    sections = compare_sections(comparison, a=a, b=b, generated_utc=when)
    figures = overlay_figures(a_cols, b_cols, comparison)
    title = f"Validation report: {comparison.a} vs {comparison.b}"
    return _render(title, sections, figures, "Overlays (A grey, B blue; error B - A below)", fmt)


def fit_report(
    result: FitResult,
    *,
    record: Side,
    fmt: str,
    series: Mapping[str, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] | None = None,
    generated_utc: datetime | None = None,
) -> bytes:
    """The before/after validation report of a fit as html or pdf bytes (`series`: per channel t, recorded,
    model before, model after, for the figures)."""
    when = generated_utc or datetime.now(UTC)
    sections = fit_sections(result, record=record, generated_utc=when)
    figures = fit_figures(series or {})
    title = f"Fit validation report: {record.name}"
    return _render(title, sections, figures, "Model response before and after the fit", fmt)
