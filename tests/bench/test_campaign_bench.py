"""Campaign throughput on 1 and 2 worker processes for the same fixed set of runs (printed, not asserted).

The issue's target is a campaign using both cores at >= 1.8x one core; this prints the measured ratio.
"""

import time
from pathlib import Path

import pytest

from sim_worker.campaign.expand import expand_campaign
from sim_worker.campaign.load import load_campaign
from sim_worker.campaign.runner import run_campaign
from sim_worker.specs.common import Outcome

ROOT = Path(__file__).resolve().parents[2]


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
    n = len(plan)
    print(
        f"\ncampaign throughput, {n} runs of the short mission: "
        f"1 worker {w1:.2f} s ({n / w1:.2f} runs/s), 2 workers {w2:.2f} s ({n / w2:.2f} runs/s), "
        f"speed-up {w1 / w2:.2f}x (target >= 1.8x)"
    )
