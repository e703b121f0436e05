"""Formats of the report and data-set downloads, and how the OpenAPI document describes their files."""

from enum import StrEnum


class ReportFormat(StrEnum):
    """A report as JSON (the figures the UI draws), a self-contained HTML page, a PDF, or its tables as CSV."""

    json = "json"
    html = "html"
    pdf = "pdf"
    csv = "csv"


class DatasetFormat(StrEnum):
    """The sample files of a labelled data set (docs/datasets.md)."""

    parquet = "parquet"
    hdf5 = "hdf5"


HTML = "text/html; charset=utf-8"
PDF = "application/pdf"
ZIP = "application/zip"

# the report routes' answers: the 200 lists only JSON, so the generated client keeps the report's type; the
# files (text/html, application/pdf, application/zip) are named in its description
REPORT_RESPONSES: dict[int | str, dict[str, object]] = {
    200: {
        "description": "format=json: the report's figures; html (text/html): a page with its figures inline; pdf "
        "(application/pdf): the same as a PDF; csv (application/zip, campaigns only): the tables as CSV files",
    },
    404: {"description": "no such run or campaign"},
    409: {"description": "nothing finished to report yet: `status`"},
    413: {"description": "the campaign has more runs than one report covers (UAVSIM_MAX_REPORT_RUNS)"},
}
DATASET_RESPONSES: dict[int | str, dict[str, object]] = {
    200: {"content": {ZIP: {}}, "description": "the data set's folder (docs/datasets.md) as a zip, streamed"},
    404: {"description": "no such campaign"},
    409: {"description": "no completed run with a time series yet: `status`"},
    413: {"description": "the campaign has more runs than one data set covers (UAVSIM_MAX_DATASET_RUNS)"},
}
