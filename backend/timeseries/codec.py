"""Column codecs (docs/timeseries.md).

- `plan-v2` (written since issue 14): each channel by the storage plan (`backend.timeseries.plan`): integer
  steps (a quantised channel, a code, the tick index of `t_s`) delta-coded to the order that needs fewest bits,
  zig-zag mapped to the narrowest unsigned width, byte-shuffled, zstd; or, lossless, the float64 bytes
  byte-shuffled and zstd. The blob starts with an 11-byte header saying which.
- `shuffle-zstd` (before): the column's native bytes byte-shuffled then zstd; still read.
"""

import struct

import numpy as np
import zstandard

from backend.timeseries import plan

CODEC = "plan-v2"
OLD_CODEC = "shuffle-zstd"
# zstd level by measurement (docs/timeseries.md): 1, 3 and 9 within 1 % of each other on the plan's steps, 19
# saves 4.5 % at 10x the encode time
_LEVEL = 3
_HEADER = struct.Struct("<BBBd")  # kind, delta order, stored width (bytes), step
_RAW, _STEPS, _DECIMAL = 0, 1, 2  # lossless bytes; k * step; k / (1 / step) (plan.from_steps)
_UINT = {1: np.uint8, 2: np.uint16, 4: np.uint32, 8: np.uint64}


def _shuffle(arr: np.ndarray) -> bytes:
    """Byte k of every value together: the slowly-changing high bytes form long runs."""
    return arr.view(np.uint8).reshape(-1, arr.dtype.itemsize).T.tobytes() if arr.size else b""


def _unshuffle(raw: bytes, dt: np.dtype, n: int) -> np.ndarray:
    planes = np.frombuffer(raw, dtype=np.uint8).reshape(dt.itemsize, n)
    return np.ascontiguousarray(planes.T).view(dt).reshape(n)


def _native(values: np.ndarray) -> np.ndarray:
    arr = np.ascontiguousarray(values)
    if arr.dtype == np.bool_:
        arr = arr.astype(np.uint8)
    if arr.dtype.kind not in "fiu":
        raise ValueError(f"column of dtype {arr.dtype} cannot be stored")
    return arr.astype(arr.dtype.newbyteorder("<"), copy=False)


def encode(values: np.ndarray) -> tuple[str, bytes]:
    """`shuffle-zstd`: a 1-D numeric array to (dtype string, blob), lossless in its own dtype."""
    arr = _native(values)
    return arr.dtype.str, zstandard.ZstdCompressor(level=_LEVEL).compress(_shuffle(arr))


def decode(dtype: str, blob: bytes, n: int) -> np.ndarray:
    """Decode a `shuffle-zstd` blob back to its array of `n` values."""
    dt = np.dtype(dtype)
    if n == 0:
        return np.empty(0, dtype=dt)
    return _unshuffle(zstandard.ZstdDecompressor().decompress(blob, max_output_size=n * dt.itemsize), dt, n)


def _delta(k: np.ndarray, order: int) -> np.ndarray:
    for _ in range(order):
        k = np.diff(k, prepend=np.int64(0))  # int64 wraps alike both ways: exact
    return k


def _undelta(d: np.ndarray, order: int) -> np.ndarray:
    for _ in range(order):
        d = np.cumsum(d, dtype=np.int64)
    return d


def _pack_steps(k: np.ndarray, step: float, divide: bool) -> bytes:
    """Integer steps delta-coded to the order (0-2) with the fewest significant bits (within 0.1 % of trying
    all three through zstd, at a third of the time: docs/timeseries.md), zig-zag, narrowest width, shuffled, zstd."""
    deltas = [_delta(k, order) for order in (0, 1, 2)]
    bits = [float(np.log2(np.abs(d[2:]).astype(np.float64) + 1.0).sum()) for d in deltas]
    order = int(np.argmin(bits))
    d = deltas[order]
    u = ((d << 1) ^ (d >> 63)).view(np.uint64)  # zig-zag: small magnitudes, either sign, stay small
    top = int(u.max()) if u.size else 0
    width = next(w for w in (1, 2, 4, 8) if top < 1 << (8 * w))
    head = _HEADER.pack(_DECIMAL if divide else _STEPS, order, width, step)
    return head + zstandard.ZstdCompressor(level=_LEVEL).compress(_shuffle(u.astype(_UINT[width])))


def plan_encode(name: str, values: np.ndarray, *, lossless: bool = False) -> tuple[str, bytes, np.ndarray]:
    """`plan-v2`: one channel to (dtype string, blob, the values as stored) by the storage plan; `lossless`
    keeps every value bit for bit (quantised channels as float64, codes and ticks only where exact)."""
    arr = _native(values)
    planned = plan.steps(name, arr, lossless=lossless) if arr.size else None
    if planned is not None:
        k, step, divide = planned
        return arr.dtype.str, _pack_steps(k, step, divide), plan.from_steps(k, step, divide=divide)
    head = _HEADER.pack(_RAW, 0, arr.dtype.itemsize, 0.0)
    return arr.dtype.str, head + zstandard.ZstdCompressor(level=_LEVEL).compress(_shuffle(arr)), arr


def plan_decode(dtype: str, blob: bytes, n: int) -> np.ndarray:
    """Decode a `plan-v2` blob back to its array of `n` values."""
    dt = np.dtype(dtype)
    if n == 0:
        return np.empty(0, dtype=dt)
    kind, order, width, step = _HEADER.unpack_from(blob)
    body = zstandard.ZstdDecompressor().decompress(blob[_HEADER.size :], max_output_size=n * max(width, dt.itemsize))
    if kind == _RAW:
        return _unshuffle(body, dt, n)
    if kind not in (_STEPS, _DECIMAL):
        raise ValueError(f"unknown plan-v2 block kind {kind}")
    u = _unshuffle(body, np.dtype(_UINT[width]), n).astype(np.uint64)
    d = (u >> np.uint64(1)).view(np.int64) ^ -(u & np.uint64(1)).view(np.int64)
    return plan.from_steps(_undelta(d, order), step, divide=kind == _DECIMAL).astype(dt, copy=False)


def decode_any(codec: str, dtype: str, blob: bytes, n: int) -> np.ndarray:
    """Decode a stored blob written with `codec` (`plan-v2` or the older `shuffle-zstd`)."""
    if codec == CODEC:
        return plan_decode(dtype, blob, n)
    if codec == OLD_CODEC:
        return decode(dtype, blob, n)
    raise ValueError(f"unknown series codec {codec!r}")
