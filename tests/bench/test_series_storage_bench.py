"""Series storage on PostgreSQL, old codec against the storage plan, on the same real flown runs (issue 14: at most
0.3 MB per run-minute): MB per run-minute, the ratio, encode and read-back time ratios, zstd levels, and the
float32 alternative the plan was measured against (docs/timeseries.md, "Storage plan"). Figures printed, not
timed assertions; the sizes are asserted (they are not timings)."""

import time
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
import zstandard
from sqlalchemy import delete, func, insert, select
from support.flights import fly
from support.services import configure
from support.timing import wall_times_s

from backend.campaigns.models import Campaign
from backend.core.db import session_scope
from backend.runs.models import Run, RunSeries
from backend.timeseries import codec, plan, stream
from backend.timeseries import service as ts

pytestmark = pytest.mark.bench
REPEAT = 5


def _store_old(run_id: int, columns: dict[str, np.ndarray]) -> None:
    """The store as it was before the plan (`shuffle-zstd` of every column in its own dtype, stats alike)."""
    rows = []
    for name, values in columns.items():
        dtype, blob = codec.encode(values)
        finite = values[np.isfinite(values)]
        rows.append(
            {
                "run_id": run_id,
                "channel": name,
                "dtype": dtype,
                "codec": codec.OLD_CODEC,
                "n": values.size,
                "vmin": float(finite.min()) if finite.size else None,
                "vmax": float(finite.max()) if finite.size else None,
                "data": blob,
            }
        )
    with session_scope() as s:
        s.execute(delete(RunSeries).where(RunSeries.run_id == run_id))
        s.execute(insert(RunSeries), rows)


def _store_new(run_id: int, columns: dict[str, np.ndarray], lossless: bool) -> None:
    with session_scope() as s:
        ts.store_columns(session=s, run_id=run_id, columns=columns, lossless=lossless)


def _best(f: Callable[[], Any]) -> float:
    return min(wall_times_s(f, repeat=REPEAT))


def _stored_bytes(run_id: int) -> int:
    with session_scope() as s:
        return int(s.scalar(select(func.sum(func.octet_length(RunSeries.data))).where(RunSeries.run_id == run_id)))


def _served(run_id: int, names: list[str]) -> int:
    """Bytes of the run's series document at the run-analysis default (`max_points=2000`, LTTB, all channels)."""
    body = stream.series_body(
        owner="run_id", owner_id=run_id, names=names, t0=None, t1=None, max_points=2000, method="lttb"
    )
    return sum(len(b) for b in body)


def _read(run_id: int) -> dict[str, np.ndarray]:
    with session_scope() as s:
        return ts.load_columns(session=s, run_id=run_id)


def test_series_storage_old_codec_against_the_plan(pg_url: str, monkeypatch: pytest.MonkeyPatch) -> None:
    configure(monkeypatch, pg_url)
    flown = {"fault run (gps.spoofing)": fly("gps.spoofing").columns, "baseline": fly().columns}
    with session_scope() as s:
        c = Campaign(name="storage-bench", spec={}, n_runs=2)
        s.add(c)
        s.flush()
        runs = [Run(campaign_id=c.id, key=f"r{i}", spec={}) for i in range(2)]
        s.add_all(runs)
        s.flush()
        old_id, new_id = runs[0].id, runs[1].id
    print()
    per_min: dict[str, float] = {}
    for what, cols in flown.items():
        minutes = float(cols["t_s"][-1]) / 60.0
        lossless = what == "baseline"
        t_old = _best(lambda: _store_old(old_id, cols))  # noqa: B023 (called here, in the loop)
        t_new = _best(lambda: _store_new(new_id, cols, lossless))  # noqa: B023
        old_b, new_b = _stored_bytes(old_id), _stored_bytes(new_id)
        r_old, r_new = _best(lambda: _read(old_id)), _best(lambda: _read(new_id))
        back = _read(new_id)
        expected = plan.to_stored(cols, lossless=lossless)
        assert all(np.array_equal(back[n].view(np.int64), expected[n].view(np.int64)) for n in cols)
        mb_old, mb_new = old_b / 1e6 / minutes, new_b / 1e6 / minutes
        per_min[what] = mb_new
        print(
            f"[bench] {what}, {len(cols)} channels, {cols['t_s'].size} samples ({minutes:.2f} min): "
            f"shuffle-zstd {old_b / 1e6:.2f} MB = {mb_old:.3f} MB/run-min; plan-v2{' lossless' if lossless else ''} "
            f"{new_b / 1e6:.2f} MB = {mb_new:.3f} MB/run-min; {old_b / new_b:.2f}x smaller. Store (encode + "
            f"INSERT) plan/old {t_new / t_old:.2f}x ({t_new * 1e3:.0f} / {t_old * 1e3:.0f} ms); whole-run read "
            f"plan/old {r_new / r_old:.2f}x ({r_new * 1e3:.0f} / {r_old * 1e3:.0f} ms)"
        )
        if not lossless:
            assert mb_new <= 0.3 and old_b / new_b >= 3.0  # the goal, on a real run
            names = [n for n in cols if n != "t_s"]
            _store_old(old_id, cols)
            doc_old, doc_new = _served(old_id, names), _served(new_id, names)
            s_old = _best(lambda: _served(old_id, names))  # noqa: B023
            s_new = _best(lambda: _served(new_id, names))  # noqa: B023
            print(
                f"[bench] {what}: series request (max_points=2000, all {len(names)} channels) plan/old "
                f"{doc_new / doc_old:.2f}x the bytes ({doc_new / 1e6:.2f} / {doc_old / 1e6:.2f} MB JSON: a step's "
                f"value prints short), {s_new / s_old:.2f}x the time ({s_new * 1e3:.0f} / {s_old * 1e3:.0f} ms)"
            )
    cols = flown["fault run (gps.spoofing)"]
    minutes = float(cols["t_s"][-1]) / 60.0
    sizes = []
    for level in (1, 3, 9, 19):
        monkeypatch.setattr(codec, "_LEVEL", level)
        t0 = time.perf_counter()
        b = sum(len(codec.plan_encode(n, v)[1]) for n, v in cols.items())
        sizes.append(f"{level}: {b / 1e6 / minutes:.3f} MB/run-min in {(time.perf_counter() - t0) * 1e3:.0f} ms")
    monkeypatch.undo()
    print(f"[bench] plan-v2 by zstd level (3 is used): {'; '.join(sizes)}")
    zc = zstandard.ZstdCompressor(level=3)
    f32 = 0
    for name, v in cols.items():
        keep64 = plan.step_of(name) is None or plan.step_of(name) == plan.CODE
        f32 += len(zc.compress(codec._shuffle(v if keep64 else v.astype(np.float32))))
    print(
        f"[bench] the alternative: float32 for every quantised channel, the rest as plan-v2's lossless: "
        f"{f32 / 1e6 / minutes:.3f} MB/run-min (plan-v2 {per_min['fault run (gps.spoofing)']:.3f})"
    )
    frac = 1 / 35  # one baseline per repetition: examples/reference.yaml flies 34 fault runs beside it
    mixed = (1 - frac) * per_min["fault run (gps.spoofing)"] + frac * per_min["baseline"]
    print(
        f"[bench] a campaign of 1 baseline per 34 fault runs (examples/reference.yaml): {mixed:.3f} MB/run-min; "
        f"10,000 runs of 3 min: {mixed * 3 * 10_000 / 1e3:.1f} GB of series"
    )
