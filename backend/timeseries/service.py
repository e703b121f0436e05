"""Store and read time series: one row per (run, channel) in `run_series` or (flight, channel) in
`flight_series`, blob + n/min/max. Every function takes exactly one of `run_id` and `flight_id`."""

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from sqlalchemy import delete, func, insert, select
from sqlalchemy.orm import Session
from tsdownsample import LTTBDownsampler, MinMaxDownsampler

from backend.core.errors import BadRequest
from backend.flights.models import FlightSeries
from backend.runs.models import RunSeries
from backend.timeseries import codec
from backend.timeseries.plan import column

TIME = "t_s"
SeriesTable = type[RunSeries] | type[FlightSeries]


def _owner(run_id: int | None, flight_id: int | None) -> tuple[SeriesTable, Any, int]:
    """The series table, its owner column and the owner's id."""
    if (run_id is None) == (flight_id is None):
        raise TypeError("give exactly one of run_id and flight_id")
    if run_id is not None:
        return RunSeries, RunSeries.run_id, run_id
    assert flight_id is not None
    return FlightSeries, FlightSeries.flight_id, flight_id


def store_columns(
    *,
    session: Session,
    columns: dict[str, np.ndarray],
    run_id: int | None = None,
    flight_id: int | None = None,
    lossless: bool = False,
) -> int:
    """Replace the stored series of a run (or flight) with `columns` by the storage plan; returns the number of
    samples stored. Lossless (bit for bit) when `lossless` and always for a flight (docs/timeseries.md)."""
    table, key, owner = _owner(run_id, flight_id)
    # an imported log's channels come from another aircraft's sensors: the plan's steps are not theirs
    exact = lossless or flight_id is not None
    rows = []
    total = 0
    for name, values in columns.items():
        dtype, blob, arr = codec.plan_encode(name, column(values), lossless=exact)
        finite = arr[np.isfinite(arr)] if arr.dtype.kind == "f" else arr
        rows.append(
            {
                key.key: owner,
                "channel": name,
                "dtype": dtype,
                "codec": codec.CODEC,
                "n": int(arr.shape[0]),
                "vmin": float(finite.min()) if finite.size else None,
                "vmax": float(finite.max()) if finite.size else None,
                "data": blob,
            }
        )
        total += int(arr.shape[0])
    session.execute(delete(table).where(key == owner))
    if rows:
        session.execute(insert(table), rows)
    return total


def list_channels(
    *, session: Session, run_id: int | None = None, flight_id: int | None = None
) -> list[RunSeries | FlightSeries]:
    """Channel rows of a run (or flight) without their blobs' content being decoded."""
    table, key, owner = _owner(run_id, flight_id)
    return list(session.scalars(select(table).where(key == owner).order_by(table.id)))


def channel_names(*, session: Session, run_id: int | None = None, flight_id: int | None = None) -> list[str]:
    """Names of the stored channels of a run (or flight), in stored order."""
    table, key, owner = _owner(run_id, flight_id)
    return list(session.scalars(select(table.channel).where(key == owner).order_by(table.id)))


def load_columns(
    *,
    session: Session,
    run_id: int | None = None,
    flight_id: int | None = None,
    channels: Sequence[str] | None = None,
) -> dict[str, np.ndarray]:
    """Decode the columns of a run (or flight): all, or `channels` plus `t_s`; `t_s` first."""
    table, key, owner = _owner(run_id, flight_id)
    stmt = select(table.channel, table.codec, table.dtype, table.n, table.data).where(key == owner)
    if channels is not None:
        stmt = stmt.where(table.channel.in_([TIME, *channels]))
    out: dict[str, np.ndarray] = {}
    for name, kind, dtype, n, blob in session.execute(stmt.order_by(table.id)):
        out[name] = codec.decode_any(kind, dtype, blob, n)
    if TIME in out:
        out = {TIME: out.pop(TIME), **out}
    return out


def load_channel(
    *, session: Session, name: str, run_id: int | None = None, flight_id: int | None = None
) -> np.ndarray | None:
    """One decoded channel of a run (or flight), None when it has no such channel."""
    blob = load_blobs(session=session, names=[name], run_id=run_id, flight_id=flight_id).get(name)
    return None if blob is None else blob.decode()


@dataclass(frozen=True)
class Blob:
    """A stored channel as read, not yet decoded (compressed: a fraction of its decoded size)."""

    codec: str
    dtype: str
    data: bytes
    n: int

    def decode(self) -> np.ndarray:
        """The channel's values."""
        return codec.decode_any(self.codec, self.dtype, self.data, self.n)


def load_blobs(
    *, session: Session, names: Sequence[str], run_id: int | None = None, flight_id: int | None = None
) -> dict[str, Blob]:
    """The stored blobs of `names` of a run (or flight), in one query (a round trip per channel costs more than
    its decoding: docs/timeseries.md); a name it has not is left out."""
    table, key, owner = _owner(run_id, flight_id)
    stmt = select(table.channel, table.codec, table.dtype, table.data, table.n).where(
        key == owner, table.channel.in_(list(names))
    )
    return {row[0]: Blob(row[1], row[2], bytes(row[3]), row[4]) for row in session.execute(stmt)}


def blob_sizes(
    *, session: Session, names: Sequence[str], run_id: int | None = None, flight_id: int | None = None
) -> dict[str, int]:
    """The stored (compressed) size in bytes of each of `names` a run (or flight) has, without reading them."""
    table, key, owner = _owner(run_id, flight_id)
    stmt = select(table.channel, func.length(table.data)).where(key == owner, table.channel.in_(list(names)))
    return {name: int(size or 0) for name, size in session.execute(stmt)}


def blob_batches(*, names: Sequence[str], sizes: dict[str, int], budget_bytes: int) -> list[list[str]]:
    """`names` that have a size, in order, cut into runs of at most `budget_bytes` together (a bigger one alone)."""
    batches: list[list[str]] = []
    total = 0
    for name in names:
        if name not in sizes:
            continue
        if not batches or (batches[-1] and total + sizes[name] > budget_bytes):
            batches.append([])
            total = 0
        batches[-1].append(name)
        total += sizes[name]
    return batches


def parse_channels(raw: str | None, available: Iterable[str]) -> list[str] | None:
    """Split a comma-separated channel list and check every name exists (422 naming the unknown one)."""
    if raw is None or raw.strip() == "":
        return None
    avail = set(available)
    names = [c.strip() for c in raw.split(",") if c.strip()]
    for c in names:
        if c not in avail:
            shown = ", ".join(sorted(avail)[:20])
            raise BadRequest("channels", f"unknown channel {c!r} (available: {shown}, ...)")
    return [c for c in names if c != TIME]


def window(t: np.ndarray, t0: float | None, t1: float | None) -> slice:
    """The index slice of `t` within [t0, t1]."""
    lo = 0 if t0 is None else int(np.searchsorted(t, t0, side="left"))
    hi = t.shape[0] if t1 is None else int(np.searchsorted(t, t1, side="right"))
    return slice(lo, max(lo, hi))


def downsample(t: np.ndarray, y: np.ndarray, *, n_out: int, method: str) -> np.ndarray:
    """Indices of at most `n_out` points of (t, y) chosen by LTTB or min/max (tsdownsample), or evenly spaced
    (`stride`: the same samples of every channel of a run, so channels pair point by point, e.g. lat with lon)."""
    n = t.shape[0]
    if n <= n_out:
        return np.arange(n)
    if method == "stride":
        idx = np.arange(0, n, -(-n // n_out), dtype=np.int64)
        return idx if idx[-1] == n - 1 else np.append(idx[: n_out - 1], n - 1)
    yy = y.astype(np.float64, copy=False)
    if not np.all(np.isfinite(yy)):
        yy = np.nan_to_num(yy, nan=0.0, posinf=0.0, neginf=0.0)
    tt = t.astype(np.float64, copy=False)
    if method == "minmax":
        n_even = max(4, n_out - (n_out % 2))
        return np.asarray(MinMaxDownsampler().downsample(tt, yy, n_out=n_even), dtype=np.int64)
    return np.asarray(LTTBDownsampler().downsample(tt, yy, n_out=max(3, n_out)), dtype=np.int64)
