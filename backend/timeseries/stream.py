"""The streamed time-series document (`TimeseriesOut` of a run, `FlightTimeseriesOut` of a flight), one channel
at a time: a request holds one decoded channel (plus the time base and at most `BLOB_BATCH_BYTES` of compressed
blobs), never the whole decoded record or JSON text. `packed` (`TimeseriesPacked`): the same values as integer steps."""

import json
from collections.abc import Hashable, Iterator
from dataclasses import dataclass
from typing import Annotated, Any, Literal

import numpy as np
from fastapi import Depends, Query
from fastapi.responses import Response, StreamingResponse

from backend.core.db import new_session
from backend.core.errors import BadRequest
from backend.core.lru import Lru
from backend.timeseries import plan
from backend.timeseries import service as ts

# compressed bytes of series read in one query by a streamed document (a run's whole record is a few MB)
BLOB_BATCH_BYTES = 16 * 1024 * 1024

# the query parameters of every time-series route (`SeriesParams`)
FiniteTime = Annotated[float | None, Query(allow_inf_nan=False, ge=-1e9, le=1e9)]
ChannelsQuery = Annotated[
    str | None, Query(max_length=10_000, description="comma-separated channel names; all when absent")
]
MaxPointsQuery = Annotated[int | None, Query(ge=3, le=1_000_000)]
Method = Annotated[
    Literal["lttb", "minmax", "stride"],
    Query(description="lttb/minmax: shape-keeping, per channel; stride: every k-th sample, shared by all"),
]


@dataclass
class SeriesParams:
    """The query of every time-series route (run, packed run, flight): channels, window, decimation."""

    channels: ChannelsQuery = None
    t0: FiniteTime = None
    t1: FiniteTime = None
    max_points: MaxPointsQuery = None
    method: Method = "lttb"


SeriesQuery = Annotated[SeriesParams, Depends()]


def _floats(a: np.ndarray) -> list[Any]:
    f = np.asarray(a, dtype=np.float64)
    if np.all(np.isfinite(f)):
        return f.tolist()
    return [None if not np.isfinite(v) else v for v in f.tolist()]


def _json_array(a: np.ndarray, chunk: int = 20_000) -> Iterator[bytes]:
    """A JSON array of floats (non-finite as null), in pieces of `chunk` values."""
    yield b"["
    for i in range(0, a.shape[0], chunk):
        part = json.dumps(_floats(a[i : i + chunk]), separators=(",", ":"))[1:-1]
        yield (("," if i else "") + part).encode()
    yield b"]"


def wanted_channels(*, stored: list[str], channels: str | None, t0: float | None, t1: float | None) -> list[str]:
    """Check the query (422 naming `t1` or `channels`) and return the channels to send, `t_s` left out."""
    if t0 is not None and t1 is not None and t1 < t0:
        raise BadRequest("t1", f"t1 ({t1}) is before t0 ({t0})")
    names = ts.parse_channels(channels, stored)
    return [c for c in (names if names is not None else stored) if c != ts.TIME]


def _steps(a: np.ndarray, *, mul: float, div: float) -> np.ndarray | None:
    """`a` as integers k with `(k * mul) / div` equal to it bit for bit (a plan step, the record grid), else None."""
    f = np.asarray(a, dtype=np.float64)
    if not np.all(np.isfinite(f)):
        return None
    k = np.round(f / mul * div)
    if k.size and float(np.max(np.abs(k))) >= 2.0**52:
        return None
    if not np.array_equal(((k * mul) / div).view(np.int64), f.view(np.int64)):
        return None
    return k.astype(np.int64)


def _packed_array(raw: np.ndarray, k: np.ndarray | None, *, mul: float, div: float) -> Iterator[bytes]:
    """A `PackedArray`: the steps `k` as first differences (small integers print short and fast), or `v` as is."""
    if k is None:
        yield b'{"dk":null,"mul":1.0,"div":1.0,"v":'
        yield from _json_array(raw)
    else:
        yield b'{"dk":['
        d = np.diff(k, prepend=np.int64(0))
        for i in range(0, d.shape[0], 20_000):
            yield (("," if i else "") + json.dumps(d[i : i + 20_000].tolist(), separators=(",", ":"))[1:-1]).encode()
        yield f'],"mul":{mul!r},"div":{div!r},"v":null'.encode()  # finite: repr is the JSON number
    yield b"}"


def _value_steps(name: str, y: np.ndarray) -> tuple[np.ndarray | None, float]:
    """The channel's values as steps of its storage plan (`k / scale`) when they are exactly so, and the scale."""
    step = plan.step_of(name)
    scale = plan.scale_of(step) if step is not None else None
    return (None, 1.0) if scale is None else (_steps(y, mul=1.0, div=scale), scale)


def _time_steps(t: np.ndarray, tw: np.ndarray) -> tuple[np.ndarray | None, float, float]:
    """The window `tw` of the time base `t` as ticks of its grid, once for every channel: `k * period` (as the
    plan stores it) or `k / rate` (`np.arange(n) / rate`), with (mul, div); (None, 1, 1) when neither holds."""
    period = float(t[1] - t[0]) if t.shape[0] > 1 else 0.0
    if not period > 0.0:
        return None, 1.0, 1.0
    rate = plan.scale_of(period) if period >= 1e-9 else None  # 1 / period stays finite
    for mul, div in ((period, 1.0), (1.0, rate)):
        if div is not None:
            k = _steps(tw, mul=mul, div=div)
            if k is not None:
                return k, mul, div
    return None, 1.0, 1.0


def series_body(
    *,
    owner: Literal["run_id", "flight_id"],
    owner_id: int,
    names: list[str],
    t0: float | None,
    t1: float | None,
    max_points: int | None,
    method: str,
    packed: bool = False,
) -> Iterator[bytes]:
    """The document of the run (owner `run_id`) or flight (`flight_id`) `owner_id`: `TimeseriesOut` or, `packed`,
    `TimeseriesPacked` (the same values as integer steps); the blobs read a batch per query, each in a session of
    its own, then decoded and sent one channel at a time (a name asked twice is sent once)."""
    names = list(dict.fromkeys(names))
    run_id = owner_id if owner == "run_id" else None
    flight_id = owner_id if owner == "flight_id" else None
    with new_session(read_only=True) as s:
        sizes = ts.blob_sizes(session=s, names=[ts.TIME, *names], run_id=run_id, flight_id=flight_id)
    # the blobs read a batch at a time, in one query each: a round trip per channel costs more than decoding it,
    # and all of a long flight's channels at once would hold hundreds of MB
    batches = iter(ts.blob_batches(names=[ts.TIME, *names], sizes=sizes, budget_bytes=BLOB_BATCH_BYTES))
    blobs: dict[str, ts.Blob] = {}

    def blob(name: str) -> ts.Blob | None:
        """The next name's blob (None: not stored, or sent already), its batch read when first needed."""
        while name in sizes and name not in blobs:  # the batches come in the names' order
            batch = next(batches, None)
            if batch is None:
                return None
            with new_session(read_only=True) as s:
                blobs.update(ts.load_blobs(session=s, names=batch, run_id=run_id, flight_id=flight_id))
        return blobs.pop(name, None)  # dropped once sent

    tb = blob(ts.TIME)
    t = tb.decode() if tb is not None else None
    sl = ts.window(t, t0, t1) if t is not None else slice(0, 0)
    tw = t[sl] if t is not None else np.empty(0)
    head = {
        owner: owner_id,
        "method": method if max_points else "full",
        "max_points": max_points,
        "n_total": int(tw.shape[0]),
        "t0": t0,
        "t1": t1,
    }
    yield json.dumps(head, separators=(",", ":"))[:-1].encode() + b',"channels":{'
    if t is None:
        yield b"}}"
        return
    tk, t_mul, t_div = _time_steps(t, tw) if packed else (None, 1.0, 1.0)
    first = True
    for name in names:
        b = blob(name)
        if b is None:
            continue
        yw = b.decode()[sl]
        idx = ts.downsample(tw, yw, n_out=max_points, method=method) if max_points else np.arange(tw.shape[0])
        parts = [(("" if first else ",") + json.dumps(name) + ':{"t_s":').encode()]
        first = False
        if packed:
            parts += _packed_array(tw[idx], None if tk is None else tk[idx], mul=t_mul, div=t_div)
            parts.append(b',"values":')
            k, scale = _value_steps(name, yw[idx])
            parts += _packed_array(yw[idx], k, mul=1.0, div=scale)
        else:
            parts += _json_array(tw[idx])
            parts.append(b',"values":')
            parts += _json_array(yw[idx])
        parts.append(b"}")
        # one piece per channel: the server sends each piece from a worker thread, a hop per piece
        yield b"".join(parts)
    yield b"}}"


# A decimated document of at most this many values (time stamps included) is kept whole when its owner's series
# can no longer change: the plots of a finished run are asked for again and again (every viewer, every reload),
# and each answer otherwise reads, decodes and decimates the blobs anew. Larger ones are streamed as built.
KEPT_VALUES = 200_000


@dataclass(frozen=True)
class Keep:
    """Where a finished owner's small documents are kept: the cache, the owner's slot, the state they hold for."""

    cache: Lru[bytes]
    slot: Hashable
    state: Hashable


def series_response(
    *,
    owner: Literal["run_id", "flight_id"],
    owner_id: int,
    stored: list[str],
    query: SeriesParams,
    packed: bool,
    keep: Keep | None = None,
) -> Response:
    """The document of `owner_id` for `query` (checked first: a 422 names the field): streamed, or whole from
    `keep` (see KEPT_VALUES)."""
    q = query
    wanted = wanted_channels(stored=stored, channels=q.channels, t0=q.t0, t1=q.t1)
    body = series_body(
        owner=owner, owner_id=owner_id, names=wanted, t0=q.t0, t1=q.t1, max_points=q.max_points, method=q.method,
        packed=packed,
    )  # fmt: skip
    if keep is None or q.max_points is None or q.max_points * (len(wanted) + 1) > KEPT_VALUES:
        return StreamingResponse(body, media_type="application/json")
    slot = (keep.slot, tuple(wanted), q.t0, q.t1, q.max_points, q.method, packed)
    doc = keep.cache.get(key=slot, state=keep.state)
    if doc is None:
        doc = b"".join(body)
        keep.cache.put(key=slot, state=keep.state, value=doc)
    return Response(doc, media_type="application/json")
