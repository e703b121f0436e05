"""The streamed time-series document (`TimeseriesOut` of a run, `FlightTimeseriesOut` of a flight), one channel
at a time: a request holds one decoded channel (plus the time base), never the whole record or JSON text."""

import json
from collections.abc import Iterator
from typing import Annotated, Any, Literal

import numpy as np
from fastapi import Query

from backend.core.db import new_session
from backend.core.errors import BadRequest
from backend.timeseries import service as ts

# the query parameters both timeseries routes take
FiniteTime = Annotated[float | None, Query(allow_inf_nan=False, ge=-1e9, le=1e9)]
ChannelsQuery = Annotated[
    str | None, Query(max_length=10_000, description="comma-separated channel names; all when absent")
]
MaxPointsQuery = Annotated[int | None, Query(ge=3, le=1_000_000)]
Method = Annotated[
    Literal["lttb", "minmax", "stride"],
    Query(description="lttb/minmax: shape-keeping, per channel; stride: every k-th sample, shared by all"),
]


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


def series_body(
    *,
    owner: Literal["run_id", "flight_id"],
    owner_id: int,
    names: list[str],
    t0: float | None,
    t1: float | None,
    max_points: int | None,
    method: str,
) -> Iterator[bytes]:
    """The document of the run (owner `run_id`) or flight (`flight_id`) `owner_id`, streamed in its own session."""
    run_id = owner_id if owner == "run_id" else None
    flight_id = owner_id if owner == "flight_id" else None
    with new_session() as s:
        t = ts.load_channel(session=s, name=ts.TIME, run_id=run_id, flight_id=flight_id)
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
        if t is not None:
            first = True
            for name in names:
                y = ts.load_channel(session=s, name=name, run_id=run_id, flight_id=flight_id)
                if y is None:
                    continue
                yw = y[sl]
                yield (("" if first else ",") + json.dumps(name) + ':{"t_s":').encode()
                first = False
                if max_points:
                    idx = ts.downsample(tw, yw, n_out=max_points, method=method)
                    yield from _json_array(tw[idx])
                    yield b',"values":'
                    yield from _json_array(yw[idx])
                else:
                    yield from _json_array(tw)
                    yield b',"values":'
                    yield from _json_array(yw)
                yield b"}"
        yield b"}}"
