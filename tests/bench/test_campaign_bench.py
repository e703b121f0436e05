"""Campaign throughput on 1 and 2 worker processes for the same fixed set of runs (printed, not asserted).

The issue's target is a campaign using both cores at >= 1.9x one core; this prints the measured ratio, and
beside it the machine's own ceiling measured in the same run: bare JSBSim stepping and a plain Python loop, one
process against two doing the same work each. On a shared machine two busy processes do not get two cores' worth,
and no scheduling of the campaign can beat that.
"""

import multiprocessing as mp
import time
from pathlib import Path

import pytest
from support.timing import bare_jsbsim_s

from sim_worker.campaign.expand import expand_campaign
from sim_worker.campaign.load import load_campaign
from sim_worker.campaign.runner import run_campaign
from sim_worker.specs.common import Outcome

ROOT = Path(__file__).resolve().parents[2]


def _python_loop(n: int) -> float:
    """Wall time of a plain float loop of `n` iterations."""
    t0 = time.perf_counter()
    x = 0.0
    for i in range(n):
        x += (i * 0.5) ** 0.5
    return time.perf_counter() - t0


def _jsbsim_steps(n: int) -> float:
    return bare_jsbsim_s(n_steps=n)  # a module-level function: the pool pickles it by name


def _ceiling() -> dict[str, float]:
    """How much of 2x two processes get here: elapsed of one job on one process over that of one job on each of two."""
    out: dict[str, float] = {}
    with mp.get_context("forkserver").Pool(2) as pool:
        for name, job, n in (("JSBSim", _jsbsim_steps, 120_000), ("Python", _python_loop, 10_000_000)):
            pool.map(job, [n // 50, n // 50])  # warm both processes
            ratios = []
            for _ in range(3):
                t0 = time.perf_counter()
                pool.map(job, [n])
                one = time.perf_counter() - t0
                t0 = time.perf_counter()
                pool.map(job, [n, n], chunksize=1)
                ratios.append(2 * one / (time.perf_counter() - t0))
            out[name] = sorted(ratios)[1]
    return out


@pytest.mark.bench
def test_campaign_throughput_1_vs_2_workers(tmp_path: Path) -> None:
    spec = load_campaign(ROOT / "examples" / "smoke.yaml").model_copy(update={"repetitions": 4})
    plan = expand_campaign(spec)
    assert len(plan) == 16  # 4 baselines + 3 faults x 1 phase x 4 repetitions: enough runs to even out the tail

    # warm-up: start the forkserver (it imports the engine once) so neither timing pays for it
    run_campaign(spec=spec, out_dir=tmp_path / "warm", workers=1, progress=False, planned=plan[:1])
    results: dict[int, tuple[float, list[Outcome]]] = {}
    for workers in (1, 2):
        t0 = time.perf_counter()
        report = run_campaign(spec=spec, out_dir=tmp_path / f"w{workers}", workers=workers, progress=False)
        wall = time.perf_counter() - t0
        errors = [r.error or "" for r in report.runs if r.outcome == Outcome.error]
        assert not errors, errors[0]
        assert len(report.runs) == len(plan)
        results[workers] = (wall, [r.outcome for r in report.runs])

    (w1, _), (w2, _) = results[1], results[2]
    ceiling = _ceiling()
    n = len(plan)
    print(
        f"\ncampaign throughput, {n} runs of the short mission: "
        f"1 worker {w1:.2f} s ({n / w1:.2f} runs/s), 2 workers {w2:.2f} s ({n / w2:.2f} runs/s), "
        f"speed-up {w1 / w2:.2f}x (target >= 1.9x); this machine's ceiling, 2 processes / 1 (median of 3): "
        + ", ".join(f"{k} {v:.2f}x" for k, v in ceiling.items())
        + f"; campaign / JSBSim ceiling {w1 / w2 / ceiling['JSBSim']:.2f}"
    )
