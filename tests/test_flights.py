"""Flight-log import: each format written on this machine from a flown run, read back within its resolution;
bad files refused with one message; a flight judged like the run it came from (docs/flights.md)."""

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from sim_worker.diagnosis.judge import diagnose
from sim_worker.diagnosis.observables import OBSERVABLE_NAMES, Site, from_run
from sim_worker.diagnosis.shipped import default_diagnoser
from sim_worker.engine.parquet import write_run_parquet
from sim_worker.engine.result import RunResult
from sim_worker.engine.run import run_flight
from sim_worker.flights import export
from sim_worker.flights.analysis import flight_observables, step_response_of
from sim_worker.flights.mapping import load_mapping
from sim_worker.flights.record import Flight, FlightImportError, import_flight, sniff_format
from sim_worker.flights.store import load_record, read_flight, write_flight
from sim_worker.specs.mission import MissionSpec
from sim_worker.specs.run import RunSpec

HALF_PWM_RAD = 0.436 / 500 / 2  # one PWM µs over the +-500 µs half range, halved (rounding)
FLOAT32 = 2e-7  # relative


@pytest.fixture(scope="module")
def short_run() -> RunResult:
    """20 s of the reference mission: launch and climb."""
    return run_flight(RunSpec(id="short", mission=MissionSpec(max_duration_s=20.0)))


def _write(fmt: str, run: RunResult, d: Path) -> tuple[Path, Path | None]:
    if fmt == "tlog":
        p = d / "flight.tlog"
        export.write_tlog(run.columns, p)
        return p, None
    if fmt == "dataflash":
        p = d / "flight.bin"
        export.write_dataflash(run.columns, p)
        return p, None
    if fmt == "ulog":
        p = d / "flight.ulg"
        export.write_ulog(run.columns, p)
        return p, None
    p, m = d / "flight.csv", d / "mapping.json"
    export.write_csv(run.columns, p, m)
    return p, m


# Absolute resolution per format and channel (the format's own quantisation); others: float32 relative.
RESOLUTION: dict[str, dict[str, float]] = {
    "tlog": {
        "gps_lat_deg": 5.1e-8, "gps_lon_deg": 5.1e-8, "gps_alt_m": 5.1e-4, "gps_vn_mps": 0.01, "gps_ve_mps": 0.01,
        "gps_eph_m": 5.1e-3, "gps_epv_m": 5.1e-3, "nav_alt_agl_m": 5.1e-4, "nav_climb_rate_mps": 5.1e-3,
        "fc_alt_cmd_agl_m": 1.1e-3, "fc_roll_cmd_rad": 1e-6, "fc_pitch_cmd_rad": 1e-6, "fc_airspeed_mps": 1e-5,
        "fc_airspeed_cmd_mps": 1e-5, "fc_target_distance_m": 0.51, "cmd_throttle_norm": 5.1e-4,
        **{f"cmd_{n}": HALF_PWM_RAD * 1.01 for n in ("front_left_aileron_rad", "front_right_aileron_rad",
                                                     "left_ruddervator_rad", "right_ruddervator_rad")},
    },
    "dataflash": {
        "imu_roll_rad": math.radians(0.005) * 1.01, "imu_pitch_rad": math.radians(0.005) * 1.01,
        "imu_yaw_rad": math.radians(0.005) * 1.01, "fc_roll_cmd_rad": math.radians(0.005) * 1.01,
        "fc_pitch_cmd_rad": math.radians(0.005) * 1.01, "mag_x_gauss": 5.1e-4, "mag_y_gauss": 5.1e-4,
        "mag_z_gauss": 5.1e-4, "gps_lat_deg": 5.1e-8, "gps_lon_deg": 5.1e-8, "gps_alt_m": 5.1e-3,
        "gps_vn_mps": 1e-5, "gps_ve_mps": 1e-5, "gps_eph_m": 5.1e-3, "gps_epv_m": 5.1e-3, "baro_alt_m": 1e-3,
        "cmd_throttle_norm": 5.1e-4,
        **{f"cmd_{n}": HALF_PWM_RAD * 1.01 for n in ("front_left_aileron_rad", "front_right_aileron_rad",
                                                     "left_ruddervator_rad", "right_ruddervator_rad")},
    },
    "ulog": {"cmd_throttle_norm": 1.3e-7, **{f"cmd_{n}": 6e-8 for n in ("front_left_aileron_rad",
             "front_right_aileron_rad", "left_ruddervator_rad", "right_ruddervator_rad")},
             "gps_lat_deg": 5.1e-8, "gps_lon_deg": 5.1e-8, "gps_alt_m": 5.1e-4, "baro_alt_m": 1e-4},
    "csv": {},
}  # fmt: skip
EXPECTED_CHANNELS = {
    "tlog": 30, "dataflash": 30, "ulog": 29, "csv": len([n for n in OBSERVABLE_NAMES if not n.startswith("pos_")]),
}  # fmt: skip


@pytest.mark.parametrize("fmt", ["tlog", "dataflash", "ulog", "csv"])
def test_a_run_written_in_each_format_reads_back_within_the_formats_resolution(
    fmt: str, short_run: RunResult, tmp_path: Path
) -> None:
    path, mapping = _write(fmt, short_run, tmp_path)
    f = import_flight(path, mapping_path=mapping)
    assert f.meta.source_format == fmt and f.meta.rate_hz == 50.0 and f.n_samples == short_run.n_samples
    assert f.meta.sha256 == __import__("hashlib").sha256(path.read_bytes()).hexdigest()
    np.testing.assert_allclose(f.columns["t_s"], short_run.columns["t_s"], atol=1e-9)
    compared = 0
    for name, got in f.columns.items():
        if name == "t_s":
            continue
        want = np.asarray(short_run.columns[name], dtype=np.float64)
        tol = RESOLUTION[fmt].get(name, 0.0)
        err = np.abs(got - want)
        if name == "imu_yaw_rad":
            err = np.abs(np.remainder(got - want + math.pi, 2 * math.pi) - math.pi)
        bound = tol + FLOAT32 * np.abs(want) + 1e-9
        assert np.all(err <= bound), f"{fmt} {name}: max error {err.max():.3g} over {np.max(bound):.3g}"
        compared += 1
    assert len(f.columns) - 1 == compared >= EXPECTED_CHANNELS[fmt] - 1
    assert f.meta.raw_names["imu_roll_rad"] and all(c in f.meta.channels for c in f.columns)
    phases = [e.name for e in f.events if e.kind == "phase"]
    assert phases == [e.name for e in short_run.events if e.kind == "phase"]


def test_the_format_is_sniffed_from_the_content_never_the_name(short_run: RunResult, tmp_path: Path) -> None:
    p, _ = _write("dataflash", short_run, tmp_path)
    disguised = tmp_path / "flight.tlog"
    shutil.copy(p, disguised)
    assert import_flight(disguised).meta.source_format == "dataflash"
    assert sniff_format(b"ULog\x01\x12\x35\x01" + bytes(8)) == "ulog"
    assert sniff_format(b"PAR1....") == "parquet"
    assert sniff_format(b"time,roll\n0,1\n") == "csv"
    with pytest.raises(FlightImportError, match="unknown log format"):
        sniff_format(b"\x89PNG\r\n\x1a\n" + bytes(40))


def _truncate(p: Path, keep: int) -> Path:
    out = p.with_name("cut" + p.suffix)
    out.write_bytes(p.read_bytes()[:keep])
    return out


@pytest.mark.parametrize("fmt", ["tlog", "dataflash", "ulog"])
def test_a_truncated_log_is_refused(fmt: str, short_run: RunResult, tmp_path: Path) -> None:
    p, _ = _write(fmt, short_run, tmp_path)
    size = p.stat().st_size
    with pytest.raises(FlightImportError, match=r"truncated|corrupt"):
        import_flight(_truncate(p, size - 7))  # cut inside the last message


def test_empty_foreign_oversized_and_overlong_files_are_refused(short_run: RunResult, tmp_path: Path) -> None:
    empty = tmp_path / "e.bin"
    empty.write_bytes(b"")
    with pytest.raises(FlightImportError, match=r"^empty file$"):
        import_flight(empty)
    foreign = tmp_path / "x.tlog"
    foreign.write_bytes(bytes(range(256)) * 4)
    with pytest.raises(FlightImportError, match="unknown log format"):
        import_flight(foreign)
    p, _ = _write("tlog", short_run, tmp_path)
    with pytest.raises(FlightImportError, match="file too large"):
        import_flight(p, max_bytes=1000)
    with pytest.raises(FlightImportError, match=r"too many samples: 1001 at 50 Hz, the limit is 1000"):
        import_flight(p, max_samples=1000)
    with pytest.raises(FlightImportError, match="no such file"):
        import_flight(tmp_path / "missing.ulg")


def test_a_ulog_without_attitude_names_the_missing_topic(short_run: RunResult, tmp_path: Path) -> None:
    # write the log, then rename the attitude topic in its format and subscription messages
    p = tmp_path / "b.ulg"
    export.write_ulog(short_run.columns, p)
    data = (
        p.read_bytes()
        .replace(b"vehicle_attitude:", b"vehicle_attitudX:")
        .replace(b"\x00\x00\x00vehicle_attitude", b"\x00\x00\x00vehicle_attitudX")
    )
    p.write_bytes(data)
    with pytest.raises(FlightImportError, match=r"^ULog without attitude: no vehicle_attitude topic"):
        import_flight(p)


def test_a_dataflash_log_without_att_names_it(short_run: RunResult, tmp_path: Path) -> None:
    p = tmp_path / "noatt.bin"
    export.write_dataflash(short_run.columns, p)
    p.write_bytes(p.read_bytes().replace(b"\x80\x01", b"\x80\x0c", 1).replace(b"ATT\x00", b"ATX\x00", 1))
    with pytest.raises(FlightImportError, match="DataFlash log without attitude"):
        import_flight(p)


def test_csv_mapping_errors_name_the_field(short_run: RunResult, tmp_path: Path) -> None:
    p, m = _write("csv", short_run, tmp_path)
    with pytest.raises(FlightImportError, match="needs a column mapping file"):
        import_flight(p)
    att = [
        {"source": f"src_imu_{a}_rad", "observable": f"imu_{a}_rad", "unit": "deg"} for a in ("roll", "pitch", "yaw")
    ]

    def mapping(columns: list[dict[str, object]]) -> Path:
        m.write_text(json.dumps({"time": {"source": "time_ms", "unit": "ms"}, "columns": columns}))
        return m

    f = import_flight(p, mapping_path=mapping(att))
    np.testing.assert_allclose(f.columns["imu_roll_rad"], short_run.columns["imu_roll_rad"], atol=1e-12)
    with pytest.raises(FlightImportError, match=r"columns\.0\.observable: .*'roll_rad' is not an observable"):
        import_flight(p, mapping_path=mapping([{**att[0], "observable": "roll_rad"}, *att[1:]]))
    with pytest.raises(FlightImportError, match="observable mapped twice: imu_pitch_rad"):
        import_flight(p, mapping_path=mapping([*att, att[1]]))
    with pytest.raises(FlightImportError, match="unit 'm/s' is a speed"):
        import_flight(p, mapping_path=mapping([{**att[0], "unit": "m/s"}, *att[1:]]))
    with pytest.raises(FlightImportError, match="lacks the mapped columns: no_such_column"):
        import_flight(p, mapping_path=mapping([{**att[0], "source": "no_such_column"}, *att[1:]]))
    with pytest.raises(FlightImportError, match="mapping gives no attitude: map imu_yaw_rad"):
        import_flight(p, mapping_path=mapping(att[:2]))
    m.write_text("time: [unclosed")
    with pytest.raises(FlightImportError, match="not YAML/JSON"):
        import_flight(p, mapping_path=m.with_suffix(".yaml") if m.rename(m.with_suffix(".yaml")) else m)
    assert load_mapping(None).servos.throttle.index == 4


def test_parquet_with_a_mapping_and_a_run_parquet_as_record(short_run: RunResult, tmp_path: Path) -> None:
    run_file = tmp_path / "run.parquet"
    write_run_parquet(short_run, run_file)
    mapping = tmp_path / "m.yaml"
    mapping.write_text(
        "time: {source: t_s}\ncolumns:\n"
        + "".join(f"  - {{source: imu_{a}_rad, observable: imu_{a}_rad}}\n" for a in ("roll", "pitch", "yaw"))
    )
    f = import_flight(run_file, mapping_path=mapping)
    assert f.meta.source_format == "parquet" and set(f.columns) == {
        "t_s",
        "imu_roll_rad",
        "imu_pitch_rad",
        "imu_yaw_rad",
    }
    np.testing.assert_allclose(f.columns["imu_pitch_rad"], short_run.columns["imu_pitch_rad"], rtol=0, atol=1e-12)
    rec = load_record(run_file)
    assert rec.kind == "run" and rec.name == "short"


def test_a_flight_is_stored_like_a_run_and_read_back_exactly(short_run: RunResult, tmp_path: Path) -> None:
    p, _ = _write("ulog", short_run, tmp_path)
    f = import_flight(p, name="my flight")
    write_flight(f, tmp_path / "out")
    again = read_flight(tmp_path / "out")
    assert again.meta == f.meta and again.events == f.events
    assert all(np.array_equal(again.columns[k], f.columns[k]) for k in f.columns)
    rec = load_record(tmp_path / "out")
    assert rec.kind == "flight" and rec.name == "my flight"


def _judge_both(run: RunResult, fmt: str, tmp_path: Path) -> tuple[object, object]:
    path, mapping = _write(fmt, run, tmp_path)
    flight: Flight = import_flight(path, mapping_path=mapping)
    site = Site.from_mission(run.spec.mission)
    fo = flight_observables(flight, site=site)
    assert fo.assumed == ()  # uavsim's own logs carry phase and mode
    dg = default_diagnoser()
    return diagnose(fo.observables, dg), diagnose(from_run(run, servo_positions_measured=False), dg)


@pytest.mark.parametrize("fmt", ["tlog", "ulog"])
def test_a_fault_run_judged_through_a_log_gets_the_same_judgement(
    fmt: str, spoofed_run: RunResult, tmp_path: Path
) -> None:
    via_log, direct = _judge_both(spoofed_run, fmt, tmp_path)
    assert direct.detected and (direct.component, direct.mode) == ("gps", "gps.spoofing")  # type: ignore[attr-defined]
    assert (via_log.component, via_log.mode, via_log.channel) == (direct.component, direct.mode, direct.channel)  # type: ignore[attr-defined]
    assert via_log.detection_time_s == pytest.approx(direct.detection_time_s, abs=0.05)  # type: ignore[attr-defined]


def test_a_foreign_log_is_judged_with_its_assumptions_said(short_run: RunResult, tmp_path: Path) -> None:
    cols = {k: v for k, v in short_run.columns.items() if k not in ("phase", "mode")}
    p, m = tmp_path / "f.csv", tmp_path / "f.json"
    export.write_csv({**cols, "phase": short_run.columns["phase"], "mode": short_run.columns["mode"]}, p, m)
    mp = json.loads(m.read_text())
    mp["columns"] = [c for c in mp["columns"] if c["observable"] not in ("phase", "mode")]
    m.write_text(json.dumps(mp))
    fo = flight_observables(import_flight(p, mapping_path=m))
    assert [a.split("=")[0] for a in fo.assumed] == ["phase", "mode"]
    assert fo.observables.site.launch_lat_deg == pytest.approx(short_run.columns["gps_lat_deg"][0], abs=1e-9) or (
        short_run.columns["gps_lat_deg"][0] == 0.0
    )
    mp["columns"] = [c for c in mp["columns"] if c["observable"] != "gps_eph_m"]
    m.write_text(json.dumps(mp))
    with pytest.raises(FlightImportError, match="cannot be judged: it lacks gps_eph_m"):
        flight_observables(import_flight(p, mapping_path=m))


def test_the_step_response_of_an_imported_flight_matches_the_runs(tmp_path: Path) -> None:
    """A commanded-altitude step flown by the engine, figured from the run's and from its tlog's observables."""
    from sim_worker.engine.validate import step_response_run

    run: RunResult = step_response_run(settle_s=5.0, run_s=60.0)["result"]
    path, _ = _write("tlog", run, tmp_path)
    f = import_flight(path)
    direct = step_response_of(run.columns)
    via = step_response_of(f.columns)
    assert direct.rise_time_s is not None and direct.overshoot_pct > 0.1  # a real step, not an empty figure
    assert via.overshoot_pct == pytest.approx(direct.overshoot_pct, abs=0.01)  # mm of a 50 m step
    assert via.rise_time_s == pytest.approx(direct.rise_time_s, abs=0.021)
