"""The series storage plan (docs/timeseries.md, "Storage plan"): every channel round-trips within its documented
step (codes, ticks and lossless channels bit for bit), a channel the plan does not know is lossless float64,
baselines and flights are stored bit for bit, and rows of the older `shuffle-zstd` codec still decode."""

from typing import Any

import numpy as np
import pytest
from sqlalchemy import insert, select
from support.services import SMALL_SPEC

from backend.core.db import session_scope
from backend.runs import service as run_service
from backend.runs.models import Run, RunSeries
from backend.timeseries import codec, plan
from backend.timeseries import service as ts
from sim_worker.engine.columns import COLUMNS
from sim_worker.engine.result import RunResult
from sim_worker.specs.results import EndReason
from sim_worker.specs.run import RunSpec

N = 3000  # 60 s at 50 Hz


def _columns(seed: int = 0) -> dict[str, np.ndarray]:
    """Every engine column with values of its kind: smooth + noise, held values, codes, a 50 Hz `t_s`."""
    rng = np.random.default_rng(seed)
    t = np.arange(N) * 0.02
    out: dict[str, np.ndarray] = {"t_s": t}
    for name in COLUMNS[1:]:
        if plan.step_of(name) == plan.CODE:
            out[name] = np.repeat(rng.integers(0, 5, N // 100), 100).astype(np.float64)
        elif name.endswith("_deg"):
            out[name] = 47.0 + np.cumsum(rng.normal(0, 1e-6, N))
        else:
            scale = 1000.0 if name.endswith("_m") else 1.0
            out[name] = scale * np.sin(t / 7 + len(name)) + rng.normal(0, 0.01, N)
    out["mag_x_gauss"] = np.repeat(out["mag_x_gauss"][::2], 2)  # a 25 Hz sensor held at 50 Hz
    return out


def _bits(a: np.ndarray) -> bytes:
    return np.ascontiguousarray(a, dtype=np.float64).view(np.int64).tobytes()


def test_every_channel_round_trips_within_its_step_and_as_to_stored_says() -> None:
    cols = _columns()
    stored = plan.to_stored(cols)
    for name, values in cols.items():
        dtype, blob, kept = codec.plan_encode(name, values)
        back = codec.plan_decode(dtype, blob, N)
        assert back.dtype == np.float64 and _bits(back) == _bits(kept) == _bits(stored[name]), name
        step = plan.step_of(name)
        if step is None or step == plan.CODE:  # lossless, codes, the tick index of t_s: bit for bit
            assert _bits(back) == _bits(values), name
        else:
            assert np.all(np.abs(back - values) <= step / 2 + 4 * np.spacing(np.abs(values))), name
            assert len(blob) < values.nbytes / 2, name  # it is a compression, too
    whole = sum(len(codec.plan_encode(n, v)[1]) for n, v in cols.items())
    old = sum(len(codec.encode(v)[1]) for v in cols.values())
    assert whole < old / 2.5, (whole, old)


def test_lossless_unknown_and_unquantisable_channels_are_kept_bit_for_bit() -> None:
    cols = _columns(1)
    for name, values in cols.items():  # a baseline's or a flight's channels
        dtype, blob, _ = codec.plan_encode(name, values, lossless=True)
        assert _bits(codec.plan_decode(dtype, blob, N)) == _bits(values), name
    assert all(_bits(a) == _bits(cols[n]) for n, a in plan.to_stored(cols, lossless=True).items())
    odd = {
        "not_in_plan_x": np.random.default_rng(2).normal(0, 1, N),  # no step: lossless float64
        "roll_rad": np.where(np.arange(N) == 7, np.nan, cols["roll_rad"]),  # non-finite: no step holds it
        "alt_m": np.full(N, 1e20),  # beyond what int64 steps hold
        "t_s": np.arange(N) / 50.0,  # not exactly k * t[1]: no tick index
        "phase": cols["phase"] + 0.5,  # not a code
    }
    for name, values in odd.items():
        dtype, blob, kept = codec.plan_encode(name, values)
        back = codec.plan_decode(dtype, blob, N)
        assert dtype == "<f8" and _bits(back) == _bits(values) == _bits(kept), name
        assert _bits(plan.to_stored({name: values})[name]) == _bits(values), name
    ints = np.arange(N, dtype=np.int32)  # a non-float column keeps its dtype
    dtype, blob, _ = codec.plan_encode("gps_satellites", ints)
    assert dtype == "<i4" and np.array_equal(codec.plan_decode(dtype, blob, N), ints)
    assert codec.plan_decode("<f8", codec.plan_encode("roll_rad", np.empty(0))[1], 0).shape == (0,)


def test_the_plan_covers_the_engine_columns_and_the_docs_list_every_channel() -> None:
    from pathlib import Path

    doc = (Path(__file__).parents[2] / "docs" / "timeseries.md").read_text()
    assert set(plan.STEP) == set(COLUMNS)
    missing = [c for c in COLUMNS if f"`{c}`" not in doc]
    assert not missing, f"docs/timeseries.md does not list {missing}"


def test_store_reads_back_as_planned_baselines_bit_for_bit_and_old_rows_decode(
    client: Any, operator: dict[str, str]
) -> None:
    cid = client.post("/api/v1/campaigns", json=SMALL_SPEC, headers=operator).json()["id"]
    runs = client.get("/api/v1/runs", params={"campaign_id": cid}, headers=operator).json()["items"]
    base = next(r["id"] for r in runs if r["is_baseline"])
    fault = next(r["id"] for r in runs if not r["is_baseline"])
    cols = _columns(3)
    with session_scope() as s:
        for rid in (base, fault):
            run = s.get(Run, rid)
            assert run is not None
            result = RunResult(spec=RunSpec.model_validate(run.spec), columns=cols, end_reason=EndReason.impact)
            run_service.store_result(session=s, run=run, result=result)
    with session_scope() as s:
        got = {rid: ts.load_columns(session=s, run_id=rid) for rid in (base, fault)}
        assert set(s.scalars(select(RunSeries.codec).where(RunSeries.run_id.in_([base, fault])))) == {codec.CODEC}
        vmax = s.scalar(select(RunSeries.vmax).where(RunSeries.run_id == fault, RunSeries.channel == "roll_rad"))
        one = ts.load_channel(session=s, run_id=fault, name="roll_rad")
    planned = plan.to_stored(cols)
    assert list(got[fault]) == list(cols)
    for name, values in cols.items():
        assert _bits(got[base][name]) == _bits(values), f"baseline: {name}"
        assert _bits(got[fault][name]) == _bits(planned[name]), f"fault run: {name}"
    assert one is not None and vmax == float(planned["roll_rad"].max()) and _bits(one) == _bits(planned["roll_rad"])
    # a run stored before the plan: rows of the older codec, read as they were written
    with session_scope() as s:
        s.execute(RunSeries.__table__.delete().where(RunSeries.run_id == fault))
        rows = []
        for name, values in cols.items():
            dtype, blob = codec.encode(values)
            rows.append(
                {"run_id": fault, "channel": name, "dtype": dtype, "codec": codec.OLD_CODEC, "n": N, "data": blob}
            )
        s.execute(insert(RunSeries), rows)
    with session_scope() as s:
        old = ts.load_columns(session=s, run_id=fault, channels=["roll_rad", "phase"])
        assert list(old) == ["t_s", "phase", "roll_rad"]  # in stored order
        assert all(_bits(v) == _bits(cols[n]) for n, v in old.items())
        one = ts.load_channel(session=s, run_id=fault, name="alt_m")
        assert one is not None and _bits(one) == _bits(cols["alt_m"])
    with pytest.raises(ValueError, match="unknown series codec"):
        codec.decode_any("lz4-someday", "<f8", b"", 1)
