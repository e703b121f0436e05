"""The ArduPilot JSON link against a stand-in for ArduPlane SITL written to ArduPilot's published behaviour.

The stand-in (`arduplane_standin.py`, test scaffolding) is started by the bench exactly as `arduplane` would be
(examples/hil-ardupilot.yaml's command): it waits for a client on SERIAL0 before its first frame, boots with
early-boot PWM, needs the mission, AUTO, arming and a launch acceleration before it flies, resends an
unanswered frame after 1.1 s, reboots on MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN and ignores unknown parameters.
"""

import json
import math
import struct
import subprocess
import sys

import numpy as np
import pytest
from ardupilot_helpers import EXAMPLES, STANDIN, launch_t0, recording, standin_bench
from hil_helpers import SHORT

from sim_worker.engine.run import run_flight
from sim_worker.faults.catalog import CATALOG, link_refusal, resolve_fault
from sim_worker.hil.ardupilot import (
    ArduPilotJsonServer,
    FaultNotApplied,
    launcher_specific_force,
    parse_servo_packet,
    servo_packet,
    state_json,
)
from sim_worker.hil.ardupilot_spec import ArduPilotSpec
from sim_worker.hil.bench import Bench, BenchSpec, link_refusals
from sim_worker.specs.faults import FaultSpec, Onset
from sim_worker.specs.run import RunSpec
from sim_worker.units import G0_MPS2, ISA_RHO0_KGPM3, isa_density_kgpm3

pytestmark = pytest.mark.timeout(180)
SERVO_FMT_16 = "<HHI16H"  # readme: uint16 magic, uint16 frame_rate, uint32 frame_count, uint16 pwm[16]


def test_servo_packet_layouts() -> None:
    raw = struct.pack(SERVO_FMT_16, 18458, 400, 7, *range(1000, 1016))
    assert parse_servo_packet(raw) == (400, 7, tuple(range(1000, 1016)))
    raw32 = struct.pack("<HHI32H", 29569, 50, 9, *range(1100, 1132))
    assert parse_servo_packet(raw32) == (50, 9, tuple(range(1100, 1132)))
    assert servo_packet(400, 7, list(range(1000, 1016))) == raw
    assert parse_servo_packet(b"\x00" * 40) is None and parse_servo_packet(raw[:10]) is None


def test_answer_is_what_sim_json_parses() -> None:
    """SIM_JSON.cpp finds `"key":` and scans `[%f, %f, %f]` right after it: compact JSON between newlines."""
    raw = state_json(
        t_s=12.5, gyro=(0.1, -0.2, 0.3), accel=(1.0, 2.0, -9.8), position_ned=(5.0, 6.0, -7.0),
        velocity_ned=(30.0, 1.0, -2.0), attitude=(0.1, 0.2, 3.0), airspeed_mps=31.5,
    ).decode()
    assert raw.startswith("\n") and raw.endswith("\n") and raw.count("\n") == 2
    for key in ("gyro", "accel_body", "position", "velocity", "attitude"):
        assert f'"{key}":[' in raw  # no space before the bracket
    obj = json.loads(raw)
    assert obj["timestamp"] == 12.5 and obj["airspeed"] == 31.5 and obj["imu"]["accel_body"] == [1.0, 2.0, -9.8]
    # gravity-only specific force in the tube: pitched up 15 deg -> +g sin(15) forward, -g cos(15) down
    ax, ay, az = launcher_specific_force(0.0, math.radians(15.0), 1.0)
    th = math.radians(15.0)
    assert (ax, ay, az) == pytest.approx((G0_MPS2 * math.sin(th), 0.0, -G0_MPS2 * math.cos(th)))


def test_link_timeout_must_exceed_the_resend_period() -> None:
    with pytest.raises(ValueError, match="resend period"):
        ArduPilotJsonServer("udp:127.0.0.1:0", link_timeout_s=1.0)
    with pytest.raises(ValueError, match="resend period"):
        BenchSpec.model_validate({"name": "a", "link": {"protocol": "ardupilot_json", "link_timeout_s": 1.0}})
    with pytest.raises(ValueError, match="command"):
        ArduPilotSpec(restart="supervisor").check()
    with pytest.raises(ValueError, match="placeholder"):
        ArduPilotSpec(command=["arduplane", "--home", "{launch}"])


def _spec(duration_s: float, faults: list | None = None, run_id: str = "r") -> RunSpec:
    from sim_worker.hil.bench import HIL_EXECUTION

    return RunSpec(
        id=run_id,
        mission=SHORT.model_copy(update={"max_duration_s": duration_s}),
        faults=faults or [],
        execution=HIL_EXECUTION,
    )


def _fault(fault_id: str, t_s: float, duration_s: float | None = 1.0, **params) -> object:
    return resolve_fault(FaultSpec(id=fault_id, params=params, onset=Onset(time_s=t_s), duration_s=duration_s))


def test_a_run_through_the_launcher_on_the_standin(tmp_path) -> None:
    bench = Bench(standin_bench(tmp_path, extra=["--drop-answer", "1200"]))
    spec = _spec(60.0)
    try:
        res = run_flight(spec, link=bench.link(spec, tlog_path=tmp_path / "r.tlog"))
        resends = bench.server.resends
    finally:
        bench.close()
    log = (tmp_path / "sitl.log").read_text()
    # SERIAL0 waited for the bench's MAVLink before the first frame; the early-boot frames went by on the ground
    assert log.index("Waiting for connection") < log.index("Connection on serial port")
    assert "Detected physics reset" not in log
    # the lost answer was resent by ArduPilot after 1.1 s and answered again: the link held
    assert "resending servos" in log and resends >= 1
    assert res.end_reason == "timeout", [e for e in res.events if e.kind == "link"]
    frames, _ = recording(tmp_path)
    t0 = launch_t0(res.events)
    ts = np.array([f["timestamp"] for f in frames])
    assert (np.diff(ts) > 0).all()  # one physics clock, never going back
    before = [f for f in frames if f["timestamp"] < t0 - 1.0]
    assert before and {tuple(f["pwm"][:5]) for f in before} >= {(0,) * 5, (1000,) * 5}  # early-boot PWM
    rest = before[-1]
    assert rest["velocity"] == [0.0, 0.0, 0.0] and rest["imu"]["gyro"] == [0.0, 0.0, 0.0]
    assert rest["imu"]["accel_body"] == pytest.approx(list(launcher_specific_force(0.0, math.radians(15), 0.0)))
    push = [f for f in frames if t0 - 0.25 < f["timestamp"] < t0]
    assert push and all(f["imu"]["accel_body"][0] > 100.0 for f in push)  # the tube stroke, 100 m/s² + g sin
    # ArduPlane's own launch logic saw it, started the motor, flew its takeoff item, then the next
    texts = [e.reason for e in res.events if e.kind == "fc_text"]
    assert any(t.startswith("Armed AUTO, xaccel") for t in texts)
    assert any(t.startswith("Triggered AUTO") for t in texts)
    assert any(t.startswith("Takeoff complete at") for t in texts)
    # phase from the mission item ArduPlane flies: level starts when it moves on to item 2
    phases = {e.name: e.t_s for e in res.events if e.kind == "phase"}
    item2 = next(e.t_s for e in res.events if e.kind == "fc_mission" and e.name == "item 2")
    assert list(phases)[:3] == ["launch", "climb", "level"] and phases["level"] == pytest.approx(item2, abs=0.01)
    # the servos never saw the boot PWM: the first commands are the armed ArduPlane's, within the surfaces' range
    cols = res.columns
    assert np.abs(cols["cmd_front_left_aileron_rad"][:50]).max() < 0.436
    # in flight the JSON is the true state: position and velocity NED, EAS, IMU from the FDM every frame
    run = [f for f in frames if f["timestamp"] >= t0]
    by_t = {round(f["timestamp"] - t0, 6): f for f in run}
    checked = 0
    for k in range(50, len(cols["t_s"]), 97):
        f = by_t.get(round(float(cols["t_s"][k]), 6))
        if f is None:
            continue
        checked += 1
        assert f["position"][0] == pytest.approx(cols["north_m"][k], abs=1e-6)
        assert -f["position"][2] == pytest.approx(cols["alt_agl_m"][k] - SHORT.launch_alt_agl_m, abs=0.05)
        assert f["velocity"][0] == pytest.approx(cols["vn_mps"][k], abs=1e-6)
        eas = cols["airspeed_mps"][k] * math.sqrt(isa_density_kgpm3(cols["alt_m"][k]) / ISA_RHO0_KGPM3)
        assert f["airspeed"] == pytest.approx(eas, rel=0.01) and f["airspeed"] < cols["airspeed_mps"][k]
        assert f["imu"]["gyro"][0] == pytest.approx(cols["p_radps"][k], abs=1e-9)
    assert checked > 10
    gyro = np.array([f["imu"]["gyro"] for f in run[1:2000]])
    assert (np.abs(np.diff(gyro, axis=0)).sum(axis=1) > 0).mean() > 0.99  # a new sample every frame
    first = run[0]["imu"]["accel_body"]
    assert first == pytest.approx(list(launcher_specific_force(0.0, math.radians(15), 0.0)), abs=1e-9)


def test_without_the_push_arduplane_does_not_launch(tmp_path) -> None:
    strict = tmp_path / "strict.parm"
    strict.write_text("TKOFF_THR_MINACC 30\nALT_HOLD_RTL 40000\n")
    # the bench arms without waiting for the EKF: ArduPlane refuses until it is ready, the bench retries
    b = standin_bench(tmp_path, record=False, stroke_accel_mps2=20.0, bench_does=["mission", "mode", "arm"])
    b.link.ardupilot.defaults = [*b.link.ardupilot.defaults, str(strict)]
    bench = Bench(b)
    spec = _spec(8.0)
    try:
        res = run_flight(spec, link=bench.link(spec))
    finally:
        bench.close()
    texts = [e.reason for e in res.events if e.kind == "fc_text"]
    assert texts.index("PreArm: AHRS: waiting for home") < texts.index("Throttle armed")
    assert not any(t.startswith("Triggered AUTO") for t in texts)
    assert res.columns["cmd_throttle_norm"].max() == 0.0  # throttle suppressed: no launch was detected
    log = (tmp_path / "sitl.log").read_text()
    assert "Ignored unknown param ALT_HOLD_RTL" in log  # the pre-4.6 name is not ArduPlane's any more


# one run per group: every fault in its own window, its effect checked on what the stand-in received
JSON_FAULTS = [
    ("imu.bias", {"signal": "rate", "bias_x": 3.0, "bias_z": 5.0}),
    ("imu.multiplicative", {"signal": "accel"}),
    ("imu.drift", {"signal": "rate"}),
    ("imu.transient", {"signal": "accel", "width_s": 0.5}),
    ("imu.disconnection", {}),
    ("airspeed.bias", {"bias_mps": 3.0}),
]
PARAM_FAULTS = [
    ("gps.spoofing", {}),
    ("gps.weak_signal", {}),
    ("gps.weaker_signal", {}),
    ("gps.interruption", {}),
    ("baro.bias", {}),
    ("mag.bias", {}),
]
SERVO_FAULTS = [
    ("servo.bias", {}),
    ("servo.stuck", {}),
    ("servo.loose", {"gain": 0.5}),
    ("servo.damage", {"gain": 0.5}),
    ("servo.jitter", {"interval_s": 0.0, "burst_s": 1.0, "amplitude_deg": 10.0}),
]
T_FIRST, WINDOW_S, GAP_S = 4.0, 0.6, 0.4


def _windows(faults: list) -> list:
    out = []
    for i, (fid, params) in enumerate(faults):
        dur = None if fid == "imu.transient" else WINDOW_S
        out.append(_fault(fid, T_FIRST + i * (WINDOW_S + GAP_S), dur, **params))
    return out


def _fly_group(tmp_path, faults: list) -> tuple:
    bench = Bench(standin_bench(tmp_path))
    resolved = _windows(faults)
    spec = _spec(T_FIRST + len(faults) * (WINDOW_S + GAP_S) + 0.5, resolved)
    try:
        res = run_flight(spec, link=bench.link(spec))
    finally:
        bench.close()
    frames, params = recording(tmp_path)
    t0 = launch_t0(res.events)
    return res, resolved, frames, params, t0


def test_imu_and_airspeed_faults_act_on_the_json_frames(tmp_path) -> None:
    res, faults, frames, _, t0 = _fly_group(tmp_path, JSON_FAULTS)
    assert res.end_reason == "timeout"
    cols = res.columns
    t_rec = cols["t_s"]
    run = [f for f in frames if f["timestamp"] >= t0 - 1e-9]

    def delta(f: dict, what: str) -> np.ndarray:
        k = int(np.argmin(np.abs(t_rec - (f["timestamp"] - t0))))
        if what == "gyro":
            truth = [cols["p_radps"][k], cols["q_radps"][k], cols["r_radps"][k]]
            return np.array(f["imu"]["gyro"]) - truth
        if what == "accel":
            truth = [cols["ax_mps2"][k], cols["ay_mps2"][k], cols["az_mps2"][k]]
            return np.array(f["imu"]["accel_body"]) - truth
        eas = cols["airspeed_mps"][k] * math.sqrt(isa_density_kgpm3(cols["alt_m"][k]) / ISA_RHO0_KGPM3)
        return np.array([f["airspeed"] - eas])

    # only frames that coincide with a recorded row are compared exactly (the record is at 50 Hz)
    on_rows = {round(float(t), 6) for t in t_rec}
    for fault in faults:
        start = fault.onset_time_s
        end = start + (fault.duration_s or 0.0)
        rows = [f for f in run if round(f["timestamp"] - t0, 6) in on_rows]
        inside = [f for f in rows if start + 0.05 < f["timestamp"] - t0 < end - 0.05]
        before = [f for f in rows if start - 0.35 < f["timestamp"] - t0 < start - 0.05]
        assert inside and before, fault.id
        what = {"imu.bias": "gyro", "imu.drift": "gyro", "airspeed.bias": "airspeed"}.get(fault.id, "accel")
        tol = 0.05 if what == "airspeed" else 1e-6  # EAS is compared with ISA density here, not JSBSim's
        for f in before:
            assert np.abs(delta(f, what)).max() < tol, (fault.id, "acts before its onset")
        d = np.array([delta(f, what) for f in inside])
        if fault.id == "imu.bias":
            assert d[:, 0] == pytest.approx(math.radians(3.0), abs=1e-6)
            assert d[:, 2] == pytest.approx(math.radians(5.0), abs=1e-6)
        elif fault.id == "imu.multiplicative":
            acc = np.array([f["imu"]["accel_body"] for f in inside])
            assert d[:, 0] == pytest.approx(acc[:, 0] * (1 - 1 / 1.2), abs=1e-6)  # x: gain 1.2
        elif fault.id == "imu.drift":
            assert (np.diff(d[:, 0]) > 0).all()  # grows with time
        elif fault.id == "imu.transient":
            assert d[:, 0] == pytest.approx(10.0, abs=1e-6)  # 10 m/s² on every axis for width_s
        elif fault.id == "imu.disconnection":
            for f in inside:
                assert f["imu"]["gyro"] == [0.0, 0.0, 0.0] and f["imu"]["accel_body"] == [0.0, 0.0, 0.0]
        else:
            assert d[:, 0] == pytest.approx(3.0, abs=0.05)  # EAS + 3 m/s


def test_gps_baro_mag_faults_act_through_arduplanes_sim_parameters(tmp_path) -> None:
    res, faults, _, params, t0 = _fly_group(tmp_path, PARAM_FAULTS)
    assert res.end_reason == "timeout", [e.reason for e in res.events if e.kind == "link"]
    nominal = {  # coyote.parm's and ArduPilot's defaults
        "SIM_GPS1_GLTCH_X": 0.0, "SIM_GPS1_GLTCH_Y": 0.0, "SIM_GPS1_NUMSATS": 15.0, "SIM_GPS1_ENABLE": 1.0,
        "SIM_GPS1_ACC": 2.25, "SIM_GPS1_NOISE": 0.0, "SIM_BARO_GLITCH": 0.0,
        "SIM_MAG1_OFS_X": 5.0, "SIM_MAG1_OFS_Y": 13.0, "SIM_MAG1_OFS_Z": -18.0,
    }
    expect = {
        "gps.spoofing": {"SIM_GPS1_GLTCH_X": 0.05, "SIM_GPS1_GLTCH_Y": 0.05},
        "gps.weak_signal": {"SIM_GPS1_NUMSATS": 12.0, "SIM_GPS1_ACC": 2.5 * (0.1 + 9.6 / 9),
                            "SIM_GPS1_NOISE": 1.5 * 2.5 * (0.1 + 9.6 / 9)},
        "gps.weaker_signal": {"SIM_GPS1_NUMSATS": 7.0, "SIM_GPS1_ACC": 2.5 * (0.1 + 9.6 / 4),
                              "SIM_GPS1_NOISE": 1.5 * 2.5 * (0.1 + 9.6 / 4)},
        "gps.interruption": {"SIM_GPS1_ENABLE": 0.0, "SIM_GPS1_NUMSATS": 0.0},
        "baro.bias": {"SIM_BARO_GLITCH": 20.0},
        "mag.bias": {"SIM_MAG1_OFS_X": 5.0 - 100.0, "SIM_MAG1_OFS_Y": 13.0 - 100.0},
    }
    for fault in faults:
        start, end = t0 + fault.onset_time_s, t0 + fault.onset_time_s + fault.duration_s
        for name, value in expect[fault.id].items():
            sets = [p for p in params if p["param"] == name]
            on = [p for p in sets if start <= p["ts"] <= start + 0.1]
            off = [p for p in sets if end <= p["ts"] <= end + 0.1]
            assert on and on[0]["value"] == pytest.approx(value, rel=1e-5), (fault.id, name, sets)
            assert off and off[0]["value"] == pytest.approx(nominal[name], rel=1e-5), (fault.id, name, "restored")
            early = [p for p in sets if p["ts"] < start - 1e-9 and p["value"] == pytest.approx(value, rel=1e-5)]
            assert not early, (fault.id, name, "set before its onset")
    confirmed = {e.name for e in res.events if e.kind == "fc_param"}
    assert {n for v in expect.values() for n in v} <= confirmed  # each one answered by PARAM_VALUE


def test_servo_faults_act_on_arduplanes_pwm(tmp_path) -> None:
    res, faults, frames, _, t0 = _fly_group(tmp_path, SERVO_FAULTS)
    cols = res.columns
    t = cols["t_s"]
    cmd = cols["cmd_left_ruddervator_rad"]  # the pitch loop moves it all the time in the climb
    pos = cols["pos_left_ruddervator_rad"]
    # the command is ArduPlane's PWM decoded by the channel map, as it sent it
    by_t = {round(f["timestamp"] - t0, 6): f for f in frames}
    for k in range(10, len(t), 37):
        f = by_t.get(round(float(t[k]) + 0.004, 6))  # the PWM of the frame after tick k
        if f is not None:
            assert cmd[k] == pytest.approx((f["pwm"][2] - 1500) / 500 * 0.436, abs=1e-9)
    for fault in faults:
        w = (t > fault.onset_time_s + 0.1) & (t < fault.onset_time_s + fault.duration_s)
        before = (t > fault.onset_time_s - 0.4) & (t < fault.onset_time_s)
        err_in = np.abs(pos[w] - cmd[w]).mean()
        err_before = np.abs(pos[before] - cmd[before]).mean()
        if fault.id == "servo.stuck":
            assert np.ptp(pos[w]) < 1e-3 < np.ptp(cmd[w])  # held while ArduPlane moves it
        elif fault.id == "servo.bias":
            assert (pos[w] - cmd[w]).mean() == pytest.approx(math.radians(-2.0), abs=math.radians(0.7))
        else:
            assert err_in > 2.0 * err_before + 1e-4, fault.id


def test_every_catalog_fault_acts_or_is_refused_on_this_link() -> None:
    tested = {fid for fid, _ in JSON_FAULTS + PARAM_FAULTS + SERVO_FAULTS}
    assert tested == set(CATALOG)
    refused = []
    for fid in CATALOG:
        f = resolve_fault(FaultSpec(id=fid, onset=Onset(phase="level")))  # reference injection
        why = link_refusal(f, "ardupilot_json", sim_params=True)
        if why is not None:
            refused.append(fid)
            assert "attitude" in why and "use signal" in why
        # the reference injection of the others acts: their effects are shown by the tests above
    assert sorted(refused) == ["imu.bias", "imu.drift", "imu.multiplicative", "imu.transient"]
    gps = resolve_fault(FaultSpec(id="gps.spoofing", onset=Onset(phase="level")))
    assert "link.ardupilot.mavlink" in (link_refusal(gps, "ardupilot_json", sim_params=False) or "")
    b = BenchSpec.model_validate({"name": "ap", "link": {"protocol": "ardupilot_json"}})
    assert link_refusals([RunSpec(faults=[gps])], b.link) == []


def test_campaign_with_an_attitude_fault_is_refused_with_one_line(tmp_path) -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "sim_worker.cli", "hil", "campaign", str(EXAMPLES / "reference.yaml"),
         "--bench", str(EXAMPLES / "hil-ardupilot.yaml"), "--out", str(tmp_path / "o")],
        capture_output=True, text=True, timeout=60,
    )
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: bench arduplane") and "signal 'attitude'" in lines[0]
    assert "Traceback" not in proc.stderr and not (tmp_path / "o" / "summary.json").exists()


def test_reboot_between_runs_and_unknown_parameters(tmp_path) -> None:
    """restart: reboot — the operator started SITL; the bench reboots it over MAVLink before the next run."""
    base = standin_bench(tmp_path, restart="reboot")
    port = int(base.link.ardupilot.mavlink.rsplit(":", 1)[1])
    bench = Bench(base)
    argv = [
        sys.executable, str(STANDIN), "--model", "JSON:127.0.0.1", "--home", "47.0,8.0,3.00,0", "-w",
        "--defaults", ",".join(base.link.ardupilot.defaults), "--sim-port-out", str(bench.port),
        "--base-port", str(port), "--record", str(tmp_path / "frames.jsonl"),
    ]
    (tmp_path / "sitl").mkdir()
    with open(tmp_path / "sitl.log", "wb") as log:
        proc = subprocess.Popen(argv, cwd=tmp_path / "sitl", stdout=log, stderr=subprocess.STDOUT)
    try:
        first = _spec(6.0, [_fault("gps.spoofing", 2.0, None)], "first")
        r1 = run_flight(first, link=bench.link(first))
        second = _spec(3.0, run_id="second")
        r2 = run_flight(second, link=bench.link(second))
    finally:
        bench.close()
        proc.kill()
        proc.wait(timeout=10)
    assert r1.end_reason == r2.end_reason == "timeout"
    log = (tmp_path / "sitl.log").read_text()
    assert log.count("Waiting for connection") == 2 and "Rebooting" in log  # same process, re-executed
    launches = [next(e for e in r.events if e.kind == "fc_launch").data["instance"] for r in (r1, r2)]
    assert launches == [1, 2]
    _, params = recording(tmp_path)
    gx = [p["value"] for p in params if p["param"] == "SIM_GPS1_GLTCH_X"]
    assert gx[0] == pytest.approx(0.05, rel=1e-6) and gx[-1] == 0.0  # the fault value did not outlive its run


def test_a_parameter_arduplane_does_not_have_is_an_error(tmp_path) -> None:
    """ArduPlane answers no PARAM_VALUE for a name it does not have (here the 4.4 GPS group): the run errors."""
    bench = Bench(standin_bench(tmp_path, record=False, gps_prefix="SIM_GPS_", param_timeout_s=0.5))
    spec = _spec(5.0, [_fault("gps.spoofing", 2.0)])
    try:
        with pytest.raises(FaultNotApplied, match="SIM_GPS_GLTCH_X"):
            run_flight(spec, link=bench.link(spec))
    finally:
        bench.close()


def test_a_missing_sitl_binary_is_a_clear_error(tmp_path) -> None:
    b = standin_bench(tmp_path, record=False)
    b.link.ardupilot.command = ["no-such-arduplane", *b.link.ardupilot.command[2:]]
    bench = Bench(b)
    spec = _spec(3.0)
    try:
        with pytest.raises(OSError, match=r"cannot start SITL .*no-such-arduplane.*PATH"):
            run_flight(spec, link=bench.link(spec))
    finally:
        bench.close()
