"""An uploaded log (and mapping file) copied to a temporary folder in chunks, its format sniffed from the
first bytes before the rest is written."""

import re
from pathlib import Path

from fastapi import UploadFile
from starlette.concurrency import run_in_threadpool

from backend.core.errors import BadRequest
from backend.flights.service import SUFFIX
from sim_worker.flights.record import FlightImportError, sniff_format

CHUNK = 1 << 20
HEAD = 256  # what the sniffer reads
MAPPING_SUFFIXES = (".yaml", ".yml", ".json", ".toml")


async def _copy(upload: UploadFile, dest: Path, first: bytes) -> int:
    """Write `first` and the rest of `upload` to `dest`, one chunk at a time; the bytes written."""
    size = 0
    with open(dest, "wb") as f:
        chunk = first
        while chunk:
            await run_in_threadpool(f.write, chunk)
            size += len(chunk)
            chunk = await upload.read(CHUNK)
    return size


async def save_log(upload: UploadFile, folder: Path) -> tuple[Path, str]:
    """The log in `folder` under the suffix of its sniffed format, and that format (422 `file` when it is
    empty or none the importer reads)."""
    first = await upload.read(CHUNK)
    try:
        fmt = sniff_format(first[:HEAD])
    except FlightImportError as exc:
        raise BadRequest("file", str(exc)) from exc
    path = folder / f"log{SUFFIX[fmt]}"
    await _copy(upload, path, first)
    return path, fmt


async def save_mapping(upload: UploadFile, folder: Path) -> Path:
    """The mapping file in `folder`, keeping a known suffix of its name (the importer reads it by content)."""
    suffix = Path(upload.filename or "").suffix.lower()
    path = folder / f"mapping{suffix if suffix in MAPPING_SUFFIXES else '.yaml'}"
    first = await upload.read(CHUNK)
    if not first:
        raise BadRequest("mapping", "empty mapping file")
    await _copy(upload, path, first)
    return path


def default_name(filename: str | None) -> str:
    """A flight's name from the uploaded file's name: its stem, without control characters."""
    stem = Path((filename or "").replace("\\", "/")).stem
    clean = re.sub(r"[\x00-\x1f\x7f]+", "", stem).strip()[:200]
    return clean or "flight"
