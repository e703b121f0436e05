"""Parameter fitting: perturbed coefficients recovered by replay within their intervals (docs/flights.md §9)."""

import re
from pathlib import Path

import numpy as np
import pytest
import yaml
from test_cli import one_error_line, uavsim

from sim_worker.engine.parquet import write_run_parquet
from sim_worker.engine.plant import Plant
from sim_worker.engine.result import RunResult
from sim_worker.engine.run import run_flight
from sim_worker.flights.fit import FitResult, fit_record, report_text, variant_of
from sim_worker.specs.mission import MissionSpec
from sim_worker.specs.run import RunSpec
from sim_worker.specs.variant import AircraftScales, load_variant, write_variant

TRUTH = AircraftScales(pitch_damping=1.3, elevator_power=0.8, aileron_power=1.25)
PARAMS = ["pitch_damping", "elevator_power", "aileron_power"]
# the "logged" response: the perturbed aircraft's true state plus white noise of these sigmas (a gyro and an AHRS)
NOISE = {"p_radps": 0.01, "q_radps": 0.01, "r_radps": 0.01, "roll_rad": 0.005, "pitch_rad": 0.005}


@pytest.fixture(scope="module")
def perturbed() -> RunResult:
    """20 s of the reference mission flown (closed loop) by an aircraft with known perturbed coefficients."""
    return run_flight(RunSpec(id="perturbed", aircraft_scales=TRUTH, mission=MissionSpec(max_duration_s=20.0)))


@pytest.fixture(scope="module")
def fit(perturbed: RunResult) -> FitResult:
    rng = np.random.default_rng(7)
    cols = perturbed.columns
    ref = {c: cols[c] + rng.normal(0.0, s, cols[c].size) for c, s in NOISE.items()}
    return fit_record(
        cols, reference=ref, pairs={c: c for c in NOISE}, mission=perturbed.spec.mission, params=PARAMS,
        noise=NOISE, start=AircraftScales(), max_nfev=15, label="truth+noise",
    )  # fmt: skip


def test_the_perturbation_changes_the_flight(perturbed: RunResult) -> None:
    default = run_flight(RunSpec(id="default", mission=MissionSpec(max_duration_s=20.0)))
    assert np.max(np.abs(default.columns["pitch_rad"] - perturbed.columns["pitch_rad"])) > 1e-3


def test_a_fit_from_the_default_model_recovers_the_perturbed_scales_within_their_intervals(fit: FitResult) -> None:
    print(report_text(fit))  # the figures of docs/flights.md §9 (pytest -s)
    for p in PARAMS:
        iv = fit.intervals[p]
        truth = getattr(TRUTH, p)
        assert iv.low <= truth <= iv.high, (p, iv, truth)  # the 95 % interval covers the truth
        assert abs(iv.value - truth) < 0.03 * truth, (p, iv)  # and the estimate is close
        assert 0.0 < iv.sigma < 0.02 * truth  # an informative interval, not a vacuous one
        assert not iv.low <= 1.0 <= iv.high  # the start (default model) is excluded
    # the residuals fall to the noise: rms 1 in noise units (the start is far off)
    assert fit.residual_rms_before > 3.0
    assert fit.residual_rms_after == pytest.approx(1.0, abs=0.05)
    before = {m.channel: m.rmse for m in fit.before.metrics}
    after = {m.channel: m.rmse for m in fit.after.metrics}
    assert after["roll_rad"] < 0.2 * before["roll_rad"] and after["pitch_rad"] < 0.5 * before["pitch_rad"]


def test_the_variant_file_round_trips_and_flies_as_the_fitted_aircraft(fit: FitResult, tmp_path: Path) -> None:
    v = variant_of(fit, name="coyote-fit")
    write_variant(v, tmp_path / "v.yaml")
    back = load_variant(tmp_path / "v.yaml")
    assert back == v and back.fitted_from == f"sha256:{fit.record_sha256}" and back.scales.lift_slope == 1.0
    assert set(back.intervals) == set(PARAMS)
    (tmp_path / "bad.yaml").write_text("variant: x\nscales: {pitch_damping: 9.0}\n")
    with pytest.raises(ValueError, match=r"scales\.pitch_damping: "):
        load_variant(tmp_path / "bad.yaml")
    (tmp_path / "bad2.yaml").write_text("variant: x\nscales: {cmq: 1.1}\n")
    with pytest.raises(ValueError, match=r"scales\.cmq: "):
        load_variant(tmp_path / "bad2.yaml")


def test_servo_lag_scale_slows_the_servo() -> None:
    assert AircraftScales(servo_lag=2.0).property_values() == {"fcs/servo-lag-per-s": 12.5}
    assert AircraftScales().property_values() == {}  # the default model: nothing written
    pos = {}
    for s in (1.0, 2.0):
        plant = Plant(aircraft="coyote", mission=MissionSpec(), fdm_rate_hz=150.0, scales=AircraftScales(servo_lag=s))
        cmd = [0.0, 0.0, 0.1, 0.1, 0.5]
        out = [0.0] * 5
        plant.read_positions(out)
        start = out[2]
        plant.write_commands(cmd)
        for _ in range(6):  # 0.04 s = one tau at the default
            plant.step()
        plant.read_positions(out)
        pos[s] = (out[2] - start) / (0.1 - start)
        plant.close()
    assert pos[1.0] == pytest.approx(1 - np.exp(-1.0), abs=0.05)
    assert pos[2.0] == pytest.approx(1 - np.exp(-0.5), abs=0.05)


def test_cli_fits_a_run_and_writes_the_variant(perturbed: RunResult, tmp_path: Path) -> None:
    write_run_parquet(perturbed, tmp_path / "run.parquet")
    out, rep = tmp_path / "v.yaml", tmp_path / "fit.html"
    proc = uavsim("validate", "fit", str(tmp_path / "run.parquet"), "--params", "pitch_damping", "--out", str(out),
                  "--report", str(rep), "--name", "perturbed-fit", "--max-nfev", "8")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "pitch_damping" in proc.stdout and "variant perturbed-fit written" in proc.stdout
    v = yaml.safe_load(out.read_text())
    assert v["variant"] == "perturbed-fit" and v["base"] == "coyote"
    # the before/after validation report: the parameter's row, the residual before and after, a figure per channel
    page = rep.read_text()
    assert "Fit validation report: perturbed" in page and "<tr><td>pitch_damping</td><td>1.0000</td>" in page
    m = re.search(r"<td>before ([0-9.e+-]+), after ([0-9.e+-]+)</td>", page)
    assert m is not None, page[:2000]
    before, after = map(float, m.groups())
    assert after < before
    for ch in ("p_radps", "q_radps", "r_radps", "roll_rad", "pitch_rad"):
        assert f"<tr><td>{ch}</td>" in page and f"<figcaption>{ch}</figcaption>" in page
    for args, text in [
        (("--params", "cmq"), "'cmq' is not a parameter"),
        (("--params", "pitch_damping,pitch_damping"), "named twice"),
        (("--channels", "alpha"), "--channels: alpha"),
        (("--name", "a b"), "variant name"),
    ]:
        proc = uavsim("validate", "fit", str(tmp_path / "run.parquet"), *args)
        assert proc.returncode == 2 and text in one_error_line(proc), (args, proc.stderr)
