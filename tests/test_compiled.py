"""The compiled run engine flies the Python source's runs bit for bit (sim_worker/compiled.py,
docs/architecture.md "Compiled engine").

Fresh processes fly the same runs once with the modules mypyc built (`make compiled`, which `make test` runs
first) and once from the source (`UAVSIM_PURE_PYTHON=1`): every fault of the catalog, two at once, random onsets,
turbulence, gusts and wind, another FDM / flight-computer / record rate, the live frames and the online detector.
Each run's columns, events and frames must be equal to the last bit.
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from sim_worker import compiled
from sim_worker.faults.catalog import CATALOG

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = """
import hashlib, json, sys
import numpy as np
from sim_worker import compiled
from sim_worker.diagnosis.online import OnlineMonitor
from sim_worker.diagnosis.shipped import default_diagnoser
from sim_worker.engine.run import run_flight
from sim_worker.faults.catalog import CATALOG, resolve_fault
from sim_worker.specs.faults import FaultSpec, Onset, UniformRange
from sim_worker.specs.run import RunSpec

weather = {"name": "short", "wind_north_mps": 3.0, "wind_east_mps": -2.0, "turbulence": "moderate",
           "gusts": [{"start_s": 20.0, "east_mps": 6.0, "down_mps": -2.0}]}
specs = [RunSpec(id="clean", mission=weather, seed=5)]
for i, fault_id in enumerate(sorted(CATALOG)):
    onset = Onset(phase="level", offset_s=UniformRange(min=2.0, max=8.0)) if i % 2 else Onset(time_s=25.0 + i)
    rng = np.random.default_rng(i)
    specs.append(RunSpec(id=fault_id, mission={"name": "short", "turbulence": "light"}, seed=100 + i,
                         faults=[resolve_fault(FaultSpec(id=fault_id, onset=onset), rng=rng)]))
two = [resolve_fault(FaultSpec(id=f, onset=Onset(time_s=30.0))) for f in ("servo.jitter", "gps.spoofing")]
specs.append(RunSpec(id="two", mission=weather, seed=7, faults=two,
                     execution={"fdm_rate_hz": 300.0, "fc_rate_hz": 100.0, "record_rate_hz": 25.0}))
diagnoser = default_diagnoser()
out = {"active": compiled.active()}
for spec in specs:
    frames = []
    run = run_flight(spec, on_frame=frames.append, frame_rate_hz=10.0,
                     monitor=OnlineMonitor(spec=spec, diagnoser=diagnoser))
    h = hashlib.sha256()
    for name in sorted(run.columns):
        h.update(name.encode() + np.ascontiguousarray(run.columns[name]).tobytes())
    h.update(json.dumps([e.model_dump(mode="json") for e in run.events]).encode())
    h.update(json.dumps([f.model_dump(mode="json") for f in frames]).encode())
    out[spec.id] = [h.hexdigest(), run.end_reason.value, len(run.events), len(frames)]
print(json.dumps(out))
"""


def _fly(**env: str) -> dict[str, object]:
    proc = subprocess.run(
        [sys.executable, "-c", SCRIPT],
        cwd=ROOT,
        env={**{k: v for k, v in os.environ.items() if k != compiled.PURE_ENV}, **env},
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    result: dict[str, object] = json.loads(proc.stdout.splitlines()[-1])
    return result


def test_the_tick_runs_compiled_here() -> None:
    assert compiled.REASON is None, f"the compiled run engine is not in use: {compiled.REASON}"
    assert compiled.active()


def test_compiled_and_source_fly_the_same_runs_bit_for_bit() -> None:
    built, source = _fly(), _fly(**{compiled.PURE_ENV: "1"})
    assert built.pop("active") is True
    assert source.pop("active") is False
    assert len(built) == len(source) == 1 + len(CATALOG) + 1
    assert {v[1] for v in built.values()} >= {"impact"}  # type: ignore[index]
    assert sum(v[2] for v in built.values()) > 3 * len(built)  # type: ignore[index]  # events: faults, modes, ...
    assert built == source


DIGESTS = {m: f"{i:064x}" for i, m in enumerate(compiled.MODULES)}


@pytest.mark.parametrize(
    ("env", "manifest", "expected"),
    [
        ("1", compiled.manifest_for(digests=DIGESTS), "UAVSIM_PURE_PYTHON=1"),
        (None, None, "not built"),
        (None, {"cache_tag": "cpython-399", "sources": DIGESTS}, "built for cpython-399"),
        (None, compiled.manifest_for(digests={**DIGESTS, "sim_worker.fcc.computer": "0" * 64}), "fcc.computer"),
        (None, {"cache_tag": sys.implementation.cache_tag, "sources": "garbage"}, "source changed"),
    ],
)
def test_the_source_runs_when_the_build_is_missing_stale_or_refused(
    env: str | None, manifest: dict[str, object] | None, expected: str
) -> None:
    reason = compiled.why_pure(env=env, manifest=manifest, digests=DIGESTS)
    assert reason is not None and expected in reason


def test_a_missing_built_module_makes_the_whole_set_run_from_the_source() -> None:
    manifest = compiled.manifest_for(digests=DIGESTS)
    reason = compiled.why_pure(env=None, manifest=manifest, digests=DIGESTS, missing=["sim_worker.fcc.monitor"])
    assert reason is not None and "missing: sim_worker.fcc.monitor" in reason
    assert compiled.missing_builds() == []  # here everything is built


@pytest.mark.parametrize("env", [None, "", "0"])
def test_a_current_build_runs(env: str | None) -> None:
    assert compiled.why_pure(env=env, manifest=compiled.manifest_for(digests=DIGESTS), digests=DIGESTS) is None


def test_every_listed_module_has_its_source() -> None:
    for module in compiled.MODULES:
        assert compiled.source_path(module).is_file(), module
