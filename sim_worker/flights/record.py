"""A real flight as a record: the contract every reader returns and every consumer reads (docs/flights.md).

A `Flight` holds the observables of one log (names from `sim_worker.diagnosis.observables.OBSERVABLES`, SI
units, NED earth frame, FRD body frame) on ONE uniform time base `t_s` (seconds from the log's first used
sample), so it is stored and read exactly like a run's recorded columns. `FlightMeta` says where it came from
(format, hash, raw message.field behind each channel). A file that cannot give a complete record raises
`FlightImportError` with one message naming what is missing; nothing half-built is returned.

The format is sniffed from the content, never from the file name.
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from sim_worker.diagnosis.observables import OBSERVABLE_NAMES, OBSERVABLES
from sim_worker.flights import readers
from sim_worker.flights.raw import FlightImportError, RawLog
from sim_worker.specs.results import Event

__all__ = ["Flight", "FlightImportError", "FlightMeta", "RawLog", "assemble", "import_flight", "sniff_format"]

SourceFormat = Literal["ulog", "dataflash", "tlog", "csv", "parquet"]
SOURCE_FORMATS: tuple[str, ...] = ("ulog", "dataflash", "tlog", "csv", "parquet")

MAX_FILE_BYTES = 1 << 30  # 1 GiB: a few hours of a full-rate DataFlash log
MAX_SAMPLES = 2_000_000  # rows after resampling (11 h at 50 Hz); the engine's runs stop far below
MAX_RATE_HZ = 500.0
MIN_RATE_HZ = 1.0
# channels holding codes/counts: zero-order hold when resampling (interpolating a mode code is meaningless)
CODE_CHANNELS: frozenset[str] = frozenset({"phase", "mode", "gps_fix_type", "gps_satellites"})

ULOG_MAGIC = b"ULog\x01\x12\x35"
DATAFLASH_HEAD = b"\xa3\x95\x80"  # HEAD1 HEAD2 then the FMT message id (128)
PARQUET_MAGIC = b"PAR1"


class FlightMeta(BaseModel):
    """Where a flight record came from and what it holds."""

    model_config = ConfigDict(extra="forbid")
    name: Annotated[str, Field(min_length=1, max_length=200)]
    source_format: SourceFormat
    sha256: Annotated[str, Field(pattern=r"^[0-9a-f]{64}$")]
    size_bytes: Annotated[int, Field(ge=0)]
    duration_s: Annotated[float, Field(ge=0.0)]
    start_time_utc: str | None = None  # ISO 8601 where the log has a wall clock (GPS time, tlog stamps)
    n_samples: Annotated[int, Field(ge=1)]
    rate_hz: Annotated[float, Field(gt=0.0)]
    channels: list[str]  # observable names present (t_s first)
    raw_names: dict[str, str] = Field(default_factory=dict)  # observable -> "MESSAGE.field" it came from
    vehicle: dict[str, Any] = Field(default_factory=dict)  # autopilot / vehicle type / firmware, as logged
    warnings: list[str] = Field(default_factory=list)


@dataclass
class Flight:
    """One imported flight: meta, observable columns on a uniform time base (`t_s` first), events."""

    meta: FlightMeta
    columns: dict[str, np.ndarray]
    events: list[Event] = field(default_factory=list)

    @property
    def n_samples(self) -> int:
        """Number of rows."""
        return int(self.columns["t_s"].shape[0])


def sniff_format(head: bytes) -> SourceFormat:
    """The log format from the first bytes of a file (at least 64 if the file has them)."""
    if not head:
        raise FlightImportError("empty file")
    if head.startswith(ULOG_MAGIC):
        return "ulog"
    if head.startswith(DATAFLASH_HEAD):
        return "dataflash"
    if head.startswith(PARQUET_MAGIC):
        return "parquet"
    # tlog: an 8-byte big-endian µs timestamp, then a MAVLink v1 (0xFE) or v2 (0xFD) frame
    if len(head) >= 9 and head[8] in (0xFE, 0xFD):
        ts = int.from_bytes(head[:8], "big")
        if 0 <= ts < 2**62:
            return "tlog"
    try:
        text = head.decode("utf-8")
    except UnicodeDecodeError:
        text = ""
    first = text.splitlines()[0] if text else ""
    if first and ("," in first or ";" in first or "\t" in first) and first.isprintable():
        return "csv"
    raise FlightImportError(
        "unknown log format: not ULog, DataFlash (.bin), MAVLink tlog, CSV or Parquet (checked the content)"
    )


def file_sha256(path: Path) -> str:
    """SHA-256 of a file, streamed."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def import_flight(
    path: Path,
    *,
    mapping_path: Path | None = None,
    name: str | None = None,
    max_samples: int = MAX_SAMPLES,
    max_bytes: int = MAX_FILE_BYTES,
    rate_hz: float | None = None,
) -> Flight:
    """Read one flight log (any supported format, sniffed) into a Flight record."""
    path = Path(path)
    if not path.is_file():
        raise FlightImportError("no such file")
    size = path.stat().st_size
    if size == 0:
        raise FlightImportError("empty file")
    if size > max_bytes:
        raise FlightImportError(f"file too large: {size} bytes, the limit is {max_bytes}")
    with open(path, "rb") as f:
        head = f.read(256)
    fmt = sniff_format(head)
    if fmt in ("csv", "parquet"):
        if mapping_path is None:
            raise FlightImportError(f"a {fmt} file needs a column mapping file (--mapping)")
        raw = readers.read_table(path, fmt=fmt, mapping_path=mapping_path)
    elif fmt == "tlog":
        raw = readers.read_tlog(path, mapping_path=mapping_path)
    elif fmt == "dataflash":
        raw = readers.read_dataflash(path, mapping_path=mapping_path)
    else:
        raw = readers.read_ulog(path, mapping_path=mapping_path)
    return assemble(
        raw,
        name=name or path.stem,
        source_format=fmt,
        sha256=file_sha256(path),
        size_bytes=size,
        max_samples=max_samples,
        rate_hz=rate_hz,
    )


def _rate_of(t: np.ndarray) -> float:
    dt = float(np.median(np.diff(t))) if t.size > 1 else 0.0
    if not np.isfinite(dt) or dt <= 0.0:
        raise FlightImportError("the log's time stamps do not advance")
    return float(min(MAX_RATE_HZ, max(MIN_RATE_HZ, round(1.0 / dt, 3))))


def assemble(
    raw: RawLog,
    *,
    name: str,
    source_format: SourceFormat,
    sha256: str,
    size_bytes: int,
    max_samples: int = MAX_SAMPLES,
    rate_hz: float | None = None,
) -> Flight:
    """Resample a reader's series onto one uniform time base and check the result."""
    bad = sorted(k for k in raw.series if k not in OBSERVABLE_NAMES or k == "t_s")
    if bad:
        raise FlightImportError("not observables: " + ", ".join(bad))
    series: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for k, (t, v) in raw.series.items():
        t = np.asarray(t, dtype=np.float64)
        v = np.asarray(v, dtype=np.float64)
        ok = np.isfinite(t)
        t, v = t[ok], v[ok]
        if t.size == 0:
            continue
        order = np.argsort(t, kind="stable")
        series[k] = (t[order], v[order])
    if not series:
        raise FlightImportError("the log holds no usable samples (no message the importer maps)")
    clock = raw.clock_rate_channel if raw.clock_rate_channel in series else max(series, key=lambda k: series[k][0].size)
    rate = float(rate_hz) if rate_hz is not None else _rate_of(series[clock][0])
    if not (MIN_RATE_HZ <= rate <= MAX_RATE_HZ):
        raise FlightImportError(f"rate_hz: {rate:g} outside {MIN_RATE_HZ:g}..{MAX_RATE_HZ:g}")
    t0 = min(float(t[0]) for t, _ in series.values())
    t1 = max(float(t[-1]) for t, _ in series.values())
    n = int(np.floor((t1 - t0) * rate + 1e-6)) + 1
    if n > max_samples:
        raise FlightImportError(f"too many samples: {n} at {rate:g} Hz, the limit is {max_samples}")
    if n < 2:
        raise FlightImportError("the log is too short: fewer than 2 samples")
    grid = t0 + np.arange(n, dtype=np.float64) / rate
    cols: dict[str, np.ndarray] = {"t_s": grid - t0}
    for k in sorted(series, key=_column_order):
        t, v = series[k]
        if k in CODE_CHANNELS or t.size == 1:
            i = np.clip(np.searchsorted(t, grid + 1e-7, side="right") - 1, 0, t.size - 1)
            cols[k] = v[i]
        else:
            cols[k] = np.interp(grid, t, v)
            # a sample on a grid point (within 0.1 % of a period) is taken as is: interpolating a held value
            # by a float hair would make it "change" where the log did not (the analysis looks for new fixes)
            k_idx = np.rint((t - t0) * rate).astype(np.int64)
            on = (np.abs(t - (t0 + k_idx / rate)) < 1e-3 / rate) & (k_idx >= 0) & (k_idx < n)
            cols[k][k_idx[on]] = v[on]
    events = [e.model_copy(update={"t_s": float(e.t_s - t0)}) for e in raw.events]
    events.sort(key=lambda e: e.t_s)
    meta = FlightMeta(
        name=name[:200] or "flight",
        source_format=source_format,
        sha256=sha256,
        size_bytes=size_bytes,
        duration_s=float(cols["t_s"][-1]),
        start_time_utc=raw.start_time_utc,
        n_samples=n,
        rate_hz=rate,
        channels=list(cols),
        raw_names={k: v for k, v in raw.raw_names.items() if k in cols},
        vehicle=raw.vehicle,
        warnings=raw.warnings,
    )
    return Flight(meta=meta, columns=cols, events=events)


def _column_order(name: str) -> int:
    return next(i for i, o in enumerate(OBSERVABLES) if o.name == name)


def require(series: Mapping[str, Any], needed: tuple[str, ...], *, what: str) -> None:
    """Raise one FlightImportError naming the observables a log lacks."""
    missing = [n for n in needed if n not in series]
    if missing:
        raise FlightImportError(f"{what} lacks: {', '.join(missing)}")
