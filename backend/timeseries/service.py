"""Store and read run time series: one row per (run, channel), blob + n/min/max."""

from collections.abc import Iterable, Sequence

import numpy as np
from sqlalchemy import delete, insert, select
from sqlalchemy.orm import Session
from tsdownsample import LTTBDownsampler, MinMaxDownsampler

from backend.core.errors import BadRequest
from backend.runs.models import RunSeries
from backend.timeseries import codec

TIME = "t_s"


def store_columns(*, session: Session, run_id: int, columns: dict[str, np.ndarray]) -> int:
    """Replace the stored series of a run with `columns`; returns the number of samples stored."""
    rows = []
    total = 0
    for name, values in columns.items():
        arr = np.asarray(values)
        if arr.ndim != 1:
            arr = arr.reshape(arr.shape[0], -1)[:, 0] if arr.ndim > 1 else arr.reshape(1)
        dtype, blob = codec.encode(arr)
        finite = arr[np.isfinite(arr)] if arr.dtype.kind == "f" else arr
        rows.append(
            {
                "run_id": run_id,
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
    session.execute(delete(RunSeries).where(RunSeries.run_id == run_id))
    if rows:
        session.execute(insert(RunSeries), rows)
    return total


def list_channels(*, session: Session, run_id: int) -> list[RunSeries]:
    """Channel rows of a run without their blobs' content being decoded."""
    return list(session.scalars(select(RunSeries).where(RunSeries.run_id == run_id).order_by(RunSeries.id)))


def load_columns(*, session: Session, run_id: int, channels: Sequence[str] | None = None) -> dict[str, np.ndarray]:
    """Decode a run's columns (all, or `channels` plus `t_s`), `t_s` first."""
    stmt = select(RunSeries.channel, RunSeries.dtype, RunSeries.n, RunSeries.data).where(RunSeries.run_id == run_id)
    if channels is not None:
        stmt = stmt.where(RunSeries.channel.in_([TIME, *channels]))
    out: dict[str, np.ndarray] = {}
    for name, dtype, n, blob in session.execute(stmt.order_by(RunSeries.id)):
        out[name] = codec.decode(dtype, blob, n)
    if TIME in out:
        out = {TIME: out.pop(TIME), **out}
    return out


def load_channel(*, session: Session, run_id: int, name: str) -> np.ndarray | None:
    """One decoded channel of a run, None when the run has no such channel."""
    row = session.execute(
        select(RunSeries.dtype, RunSeries.data, RunSeries.n).where(
            RunSeries.run_id == run_id, RunSeries.channel == name
        )
    ).first()
    return None if row is None else codec.decode(row[0], row[1], row[2])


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
