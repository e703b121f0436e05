"""A seed gives the same run and the same analysis on every x86-64 processor (docs/architecture.md "Determinism").

OpenBLAS picks its kernels by the CPU (SSE on old machines, AVX2 on most, AVX-512 on recent Intel ones) and numpy
its SIMD loops; both are forced here, in fresh processes, to sets that every x86-64 CI machine runs: SSE kernels
against AVX2 ones, and numpy's AVX2 and FMA loops turned off in one of them. A fault run is flown, assessed and
analysed in each, and a baseline calibrates the analysis; the fault run's columns, events, metrics, analysis and
residual series, the calibration's thresholds and the portable elementary functions (sim_worker/portable.py) on
20,000 numbers must be equal bit for bit. (Before the trim's grid, the BLAS-free fits and
sim_worker/portable.py, the SSE and AVX2 kernels gave different runs, and numpy's AVX-512 loops other thresholds.)
"""

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = """
import hashlib, json
import numpy as np
from sim_worker import portable
from sim_worker.diagnosis.calibration import calibrate
from sim_worker.diagnosis.detect import analyse as detect
from sim_worker.diagnosis.observables import from_run
from sim_worker.engine.run import run_flight
from sim_worker.faults.catalog import resolve_fault
from sim_worker.pipeline import analyse, assess
from sim_worker.specs.faults import FaultSpec, Onset
from sim_worker.specs.run import RunSpec
from sim_worker.units import isa_density_kgpm3_array

fault = resolve_fault(FaultSpec(id="gps.spoofing", onset=Onset(phase="level", offset_s=5.0)))
run = run_flight(RunSpec(id="cpu", mission={"name": "short"}, faults=[fault], seed=11))
outcome, metrics = assess(run=run, baseline=None)
analysis = analyse(run=run, baseline=None, outcome=outcome, metrics=metrics)
baseline = run_flight(RunSpec(id="cpu-baseline", seed=12))
calibration = calibrate([from_run(baseline)])
residuals = detect(from_run(run), calibration).residuals  # every residual series of the analysis, to the last bit
x = np.random.default_rng(0).normal(0.0, 3.0, 20_000)
elementary = [portable.atan2(x, x[::-1]), portable.power(np.abs(x) + 0.01, 0.235), isa_density_kgpm3_array(300 * x),
              np.array([portable.log10(v) for v in x]), np.array([portable.log1p(v) for v in x])]
h = hashlib.sha256(b"".join(a.tobytes() for a in elementary))
for name in sorted(run.columns):
    h.update(name.encode() + np.ascontiguousarray(run.columns[name]).tobytes())
for name in sorted(residuals):
    h.update(name.encode() + np.ascontiguousarray(residuals[name]).tobytes())
doc = [outcome.value, metrics.model_dump(mode="json"), analysis.model_dump(mode="json") if analysis else None,
       [e.model_dump(mode="json") for e in run.events]]
print(h.hexdigest(), hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest(), analysis is not None,
      hashlib.sha256(json.dumps(calibration.as_json(), sort_keys=True, default=str).encode()).hexdigest())
"""


def _fly(**env: str) -> list[str]:
    proc = subprocess.run(
        [sys.executable, "-c", SCRIPT],
        cwd=ROOT,
        env={**os.environ, "PYTHONPATH": str(ROOT), **env},
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    return proc.stdout.split()


def test_a_run_and_its_analysis_do_not_depend_on_the_processors_vector_units() -> None:
    sse = _fly(OPENBLAS_CORETYPE="Prescott")
    avx2 = _fly(OPENBLAS_CORETYPE="Haswell", NPY_DISABLE_CPU_FEATURES="")
    plain_numpy = _fly(
        OPENBLAS_CORETYPE="Haswell",
        NPY_DISABLE_CPU_FEATURES="AVX512F AVX512_SKX AVX512_CLX AVX512_CNL AVX512_ICL AVX512_SPR X86_V4 AVX2 FMA3",
    )
    assert sse[2] == "True"  # analysed: the fits ran
    assert sse == avx2 == plain_numpy
