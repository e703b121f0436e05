"""What the report and data-set routes (on the runs and campaigns routers) share: the file response."""

from fastapi.responses import Response

from backend.reports.schemas import HTML, PDF, ZIP, ReportFormat

_MEDIA = {ReportFormat.html: HTML, ReportFormat.pdf: PDF, ReportFormat.csv: ZIP}
_SUFFIX = {ReportFormat.html: "html", ReportFormat.pdf: "pdf", ReportFormat.csv: "zip"}


def report_response(body: bytes, *, fmt: ReportFormat, name: str) -> Response:
    """A rendered report: HTML opens in the browser (inline), PDF and the CSV zip are saved (attachment)."""
    disposition = "inline" if fmt is ReportFormat.html else "attachment"
    return Response(
        body,
        media_type=_MEDIA[fmt],
        headers={"Content-Disposition": f'{disposition}; filename="{name}.{_SUFFIX[fmt]}"'},
    )
