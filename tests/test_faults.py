"""Fault catalog, resolution and injector maths: y_s = k y + d, u_m = k u_c + d, exactly."""

from __future__ import annotations

import math
from dataclasses import asdict, fields
from typing import Any

import numpy as np
import pytest

from sim_worker.faults.catalog import CATALOG, allowed_channels, catalog_json, resolve_fault
from sim_worker.faults.errors import FaultSpecError
from sim_worker.faults.injector import FaultInjector
from sim_worker.fcc.packets import GpsPacket, SensorPacket
from sim_worker.sensors.config import SensorConfig
from sim_worker.sensors.suite import SensorSuite
from sim_worker.sensors.truth import Truth
from sim_worker.specs.common import SERVO_CHANNELS, Phase
from sim_worker.specs.faults import FaultSpec, Onset, ResolvedFault, UniformRange
from sim_worker.units import (
    DEG_TO_RAD,
    PA_TO_HPA,
    alt_m_from_pressure_pa,
    diff_pressure_hpa_from_ias,
    ias_mps_from_diff_pressure,
    pressure_pa_from_alt_m,
)

FC = 50.0
DT = 1.0 / FC
TWO_PI = 2.0 * math.pi
SENSOR_IDS = [k for k, e in CATALOG.items() if e.location == "sensor"]
SERVO_IDS = [k for k, e in CATALOG.items() if e.location == "servo"]


def fault(fid: str, *, t0: float = 1.0, dur: float | None = 1.0, **kw: Any) -> ResolvedFault:
    """Resolve a fault with an absolute onset."""
    if fid == "imu.transient":
        dur = None
    return resolve_fault(FaultSpec(id=fid, onset=Onset(time_s=t0), duration_s=dur, **kw))


def set_truth(tr: Truth, t: float) -> None:
    """A smoothly varying true state, so every signal changes from tick to tick."""
    tr.t_s = t
    tr.lat_deg = 45.0 + 1e-5 * t
    tr.lon_deg = 7.0 + 2e-5 * t
    tr.alt_msl_m = 400.0 + 2.0 * math.sin(0.3 * t)
    tr.vn_mps, tr.ve_mps, tr.vd_mps = 30.0 + math.sin(t), 20.0, -0.5
    tr.roll_rad, tr.pitch_rad = 0.2 * math.sin(0.7 * t), 0.05 + 0.02 * math.cos(0.4 * t)
    tr.yaw_rad = (6.2 + 0.1 * t) % TWO_PI  # crosses north
    tr.p_radps, tr.q_radps, tr.r_radps = 0.1 * math.cos(t), 0.02, 0.1
    tr.ax_mps2, tr.ay_mps2, tr.az_mps2 = 0.3, 0.1 * math.sin(t), -9.7
    tr.qbar_pa = 900.0 + 50.0 * math.sin(0.2 * t)
    tr.pressure_pa = pressure_pa_from_alt_m(tr.alt_msl_m)
    tr.temperature_k = 285.0


def fly(
    faults: list[ResolvedFault], *, ticks: int = 200, seed: int = 3
) -> tuple[list[dict], list[dict], SensorSuite]:
    """Sample a suite for `ticks` ticks; returns FC-view and clean records per tick."""
    suite = SensorSuite(
        config=SensorConfig(),
        seed=seed,
        fc_rate_hz=FC,
        duration_s=ticks * DT,
        lat0_deg=45.0,
        lon0_deg=7.0,
        faults=faults,
    )
    tr, sp, gp = Truth(), SensorPacket(), GpsPacket()
    out, clean = [], []
    for i in range(ticks):
        set_truth(tr, i * DT)
        suite.sample(tr, sp, gp)
        out.append(
            {**{f"s.{k}": v for k, v in asdict(sp).items()}, **{f"g.{k}": v for k, v in asdict(gp).items()}}
        )
        clean.append(
            {
                **{f"s.{k}": v for k, v in asdict(suite.clean_sensor).items()},
                **{f"g.{k}": v for k, v in asdict(suite.clean_gps).items()},
            }
        )
    return out, clean, suite


ATT = ("s.roll_rad", "s.pitch_rad", "s.yaw_rad")
GYRO = ("s.xgyro_radps", "s.ygyro_radps", "s.zgyro_radps")
ACC = ("s.xacc_mps2", "s.yacc_mps2", "s.zacc_mps2")
MAG = ("s.xmag_gauss", "s.ymag_gauss", "s.zmag_gauss")
AX = {"x": 0, "y": 1, "z": 2}


def oracle(f: ResolvedFault, c: dict, t: float, t0: float) -> dict[str, Any]:
    """Independent statement of every sensor fault's k, d: the faulted fields' expected values."""
    p = f.params
    exp: dict[str, Any] = {}
    if f.id.startswith("imu."):
        sig = p["signal"]
        groups = {"attitude": (ATT, DEG_TO_RAD), "rate": (GYRO, DEG_TO_RAD), "accel": (ACC, 1.0)}
        for name in ("attitude", "rate", "accel") if sig == "all" else (sig,):
            names, sc = groups[name]
            for ax in f.channels:
                key = names[AX[ax]]
                y = c[key]
                if f.id == "imu.multiplicative":
                    v = p[f"gain_{ax}"] * y
                elif f.id == "imu.bias":
                    v = y + p[f"bias_{ax}"] * sc
                elif f.id == "imu.drift":
                    v = y + p[f"rate_{ax}"] * sc * (t - t0)
                elif f.id == "imu.transient":
                    v = y + p[f"amplitude_{ax}"] * sc
                else:
                    v = 0.0
                if key == "s.yaw_rad" and f.id != "imu.disconnection":
                    v %= TWO_PI
                exp[key] = v
    elif f.id == "mag.bias":
        for ax in f.channels:
            exp[MAG[AX[ax]]] = c[MAG[AX[ax]]] + p[f"bias_{ax}"]
    elif f.id == "gps.spoofing":
        if c["g.updated"]:
            if "lat" in f.channels:
                exp["g.lat_deg"] = c["g.lat_deg"] + p["lat_offset_deg"]
            if "lon" in f.channels:
                exp["g.lon_deg"] = c["g.lon_deg"] + p["lon_offset_deg"]
    elif f.id == "gps.interruption":
        if c["g.updated"]:
            exp.update({k: 0.0 for k in ("g.lat_deg", "g.lon_deg", "g.alt_m", "g.vel_mps", "g.vn_mps")})
            exp.update({"g.ve_mps": 0.0, "g.vd_mps": 0.0, "g.cog_rad": 0.0, "g.fix_type": 0})
            exp.update({"g.satellites_visible": 0, "g.eph_m": 99.99, "g.epv_m": 99.99})
    elif f.id in ("gps.weak_signal", "gps.weaker_signal"):
        if c["g.updated"]:
            exp["g.satellites_visible"] = p["satellites"]
    elif f.id == "baro.bias":
        if c["s.fields_updated"] & (1 << 11):
            h = c["s.pressure_alt_m"] + p["bias_m"]
            exp["s.pressure_alt_m"] = h
            exp["s.abs_pressure_hpa"] = pressure_pa_from_alt_m(h) * PA_TO_HPA
    elif f.id == "airspeed.bias":
        exp["s.diff_pressure_hpa"] = diff_pressure_hpa_from_ias(
            ias_mps_from_diff_pressure(c["s.diff_pressure_hpa"]) + p["bias_mps"]
        )
    return exp


GPS_RECEIVER_FIELDS = (
    "g.lat_deg",
    "g.lon_deg",
    "g.alt_m",
    "g.eph_m",
    "g.epv_m",
    "g.vel_mps",
    "g.vn_mps",
    "g.ve_mps",
    "g.vd_mps",
    "g.cog_rad",
    "g.fix_type",
    "g.satellites_visible",
)


FIELD_BITS = {
    **{k: 1 << 31 for k in ATT},
    **{k: 0b111000 for k in GYRO},
    **{k: 0b111 for k in ACC},
    **{k: 0b111000000 for k in MAG},
    "s.abs_pressure_hpa": 1 << 9,
    "s.diff_pressure_hpa": 1 << 10,
    "s.pressure_alt_m": 1 << 11,
    "s.temperature_c": 1 << 12,
}


def refreshed(key: str, c: dict) -> bool:
    """Whether the sensor behind a field produced a new sample this tick."""
    if key in FIELD_BITS:
        return bool(c["s.fields_updated"] & FIELD_BITS[key])
    if key.startswith("g.") and key != "g.updated":
        return bool(c["g.updated"])
    return True


def imu_variants() -> list[tuple[str, dict]]:
    """Every sensor id, IMU ids with every signal and single-axis channel choices."""
    out: list[tuple[str, dict]] = []
    for fid in SENSOR_IDS:
        out.append((fid, {}))
        if fid.startswith("imu."):
            for sig in ("attitude", "rate", "accel", "all"):
                out.append((fid, {"params": {"signal": sig}}))
            out.append((fid, {"channels": ["y"], "params": {"signal": "rate"}}))
        if fid == "mag.bias":
            out.append((fid, {"channels": ["z"], "params": {"bias_z": 0.2}}))
        if fid == "gps.spoofing":
            out.append((fid, {"channels": ["lon"]}))
    return out


@pytest.mark.parametrize(("fid", "kw"), imu_variants())
def test_sensor_fault_maths_and_isolation(fid: str, kw: dict) -> None:
    """Before onset identical; in the window exactly k y + d on the named fields only; after, identical."""
    t0, dur = 1.0, 1.0
    f = fault(fid, t0=t0, dur=dur, **kw)
    end = t0 + (f.duration_s or 0.0)
    ref, _, _ = fly([])
    out, clean, _ = fly([f])
    n_faulted = 0
    for i, (r, o, c) in enumerate(zip(ref, out, clean, strict=True)):
        t = i * DT
        assert c == r, f"clean view must equal the unfaulted run (tick {i})"
        if t < t0 - 1e-9:
            assert o == r
            continue
        if t >= end + 0.3:  # every sensor refreshed since the end
            assert o == r, f"tick {i}: not restored after the window"
            continue
        if t >= end - 1e-9:
            continue
        receiver = fid in ("gps.weak_signal", "gps.weaker_signal")
        exp = oracle(f, c, t, t0)
        for key, val in r.items():
            if not refreshed(key, c):
                assert o[key] == out[i - 1][key], f"{key} not held at t={t}"  # stale fields keep their value
            elif key in exp:
                if receiver:
                    continue
                assert o[key] == exp[key], (key, t)
                n_faulted += 1
            elif receiver and key in GPS_RECEIVER_FIELDS:
                continue  # the receiver model itself answers to the forced satellite count
            else:
                assert o[key] == val, f"{fid}: {key} changed at t={t}"
        if receiver and c["g.updated"]:
            assert o["g.satellites_visible"] == f.params["satellites"]
            assert o["g.eph_m"] > c["g.eph_m"]
            n_faulted += 1
    assert n_faulted > 0


def test_yaw_bias_wraps() -> None:
    """A heading bias keeps yaw in [0, 2 pi)."""
    out, _, _ = fly([fault("imu.bias", channels=["z"], params={"bias_z": 30.0})])
    assert all(0.0 <= o["s.yaw_rad"] < TWO_PI for o in out)


def test_drift_reaches_ten_degrees_in_forty_seconds() -> None:
    """Default drift: about 10 deg on x and z at the end of its default 40 s window."""
    f = resolve_fault(FaultSpec(id="imu.drift", onset=Onset(time_s=0.0)))
    assert f.duration_s == 40.0
    assert f.params["rate_x"] * f.duration_s == pytest.approx(10.0)
    assert f.params["rate_z"] * f.duration_s == pytest.approx(10.0)
    assert f.channels == ("x", "z")


def test_spoofing_ramp() -> None:
    """With ramp_s the shift grows linearly, then holds."""
    f = fault("gps.spoofing", t0=1.0, dur=None, params={"ramp_s": 2.0})
    _, _, _ = fly([])
    out, clean, _ = fly([f], ticks=250)
    for i, (o, c) in enumerate(zip(out, clean, strict=True)):
        t = i * DT
        if t >= 1.0 and c["g.updated"]:
            frac = min(1.0, (t - 1.0) / 2.0)
            assert o["g.lat_deg"] == pytest.approx(c["g.lat_deg"] + 0.05 * frac, abs=1e-12)


def test_weak_signal_drives_receiver() -> None:
    """Forced satellites go through the receiver: 12 keeps a 3D fix, 3 loses it."""
    out, _, _ = fly([fault("gps.weak_signal", params={"satellites": 3})])
    fixed = [o for i, o in enumerate(out) if 1.0 <= i * DT < 2.0 and o["g.updated"]]
    assert fixed and all(o["g.fix_type"] == 1 and o["g.satellites_visible"] == 3 for o in fixed)
    out, _, _ = fly([fault("gps.weak_signal")])
    fixed = [o for i, o in enumerate(out) if 1.0 <= i * DT < 2.0 and o["g.updated"]]
    assert fixed and all(o["g.fix_type"] == 3 and o["g.satellites_visible"] == 12 for o in fixed)


def test_baro_bias_consistent() -> None:
    """baro.bias: altitude shifted exactly, abs pressure the ISA pressure of the shifted altitude."""
    out, clean, _ = fly([fault("baro.bias", params={"bias_m": 50.0})])
    for i, (o, c) in enumerate(zip(out, clean, strict=True)):
        if 1.0 <= i * DT < 2.0 and o["s.fields_updated"] & (1 << 11):
            assert o["s.pressure_alt_m"] == c["s.pressure_alt_m"] + 50.0
            assert alt_m_from_pressure_pa(o["s.abs_pressure_hpa"] / PA_TO_HPA) == pytest.approx(
                o["s.pressure_alt_m"], abs=1e-6
            )


def test_airspeed_bias_in_ias() -> None:
    """airspeed.bias: the IAS the FC derives from diff pressure is shifted by the bias."""
    out, clean, _ = fly([fault("airspeed.bias", params={"bias_mps": -4.0})])
    for i, (o, c) in enumerate(zip(out, clean, strict=True)):
        if 1.0 <= i * DT < 2.0:
            ias_o = ias_mps_from_diff_pressure(o["s.diff_pressure_hpa"])
            ias_c = ias_mps_from_diff_pressure(c["s.diff_pressure_hpa"])
            assert ias_o == pytest.approx(ias_c - 4.0, abs=1e-9)


# ------------------------------------------------------------------------------------------- servos
def servo_run(
    f: ResolvedFault, cmds: list[list[float]], pos: list[list[float]] | None = None, seed: int = 0
) -> tuple[list[list[float]], FaultInjector]:
    """Feed commands tick by tick through an injector; returns the faulted commands."""
    inj = FaultInjector(faults=[f], seed=seed, fc_rate_hz=FC)
    out = []
    for i, c in enumerate(cmds):
        inj.update(t_s=i * DT)
        u = list(c)
        inj.apply_servos(commands=u, positions=list(pos[i]) if pos else [0.0] * 5)
        out.append(u)
    return out, inj


def commands(n: int = 200) -> list[list[float]]:
    """Varying commands on all five channels."""
    return [
        [0.1 * math.sin(0.05 * i + k) for k in range(4)] + [0.5 + 0.3 * math.sin(0.02 * i)] for i in range(n)
    ]


@pytest.mark.parametrize("fid", SERVO_IDS)
@pytest.mark.parametrize("channels", [None, ["left_ruddervator"], ["throttle", "front_left_aileron"]])
def test_servo_fault_windows_and_isolation(fid: str, channels: list[str] | None) -> None:
    """Only the named channels change, only inside the window."""
    f = fault(fid, t0=1.0, dur=1.0, channels=channels)
    cmds = commands()
    out, inj = servo_run(f, cmds, pos=[[c * 0.9 for c in row] for row in cmds])
    hit = {SERVO_CHANNELS.index(ch) for ch in f.channels}  # type: ignore[arg-type]
    changed = False
    for i, (o, c) in enumerate(zip(out, cmds, strict=True)):
        t = i * DT
        for k in range(5):
            if k not in hit or t < 1.0 - 1e-9 or t >= 2.0 - 1e-9:
                assert o[k] == c[k], (fid, k, t)
            elif o[k] != c[k]:
                changed = True
    assert changed
    assert [e.kind for e in inj.events] == ["fault_onset", "fault_end"]
    assert inj.events[0].t_s == pytest.approx(1.0) and inj.events[1].t_s == pytest.approx(2.0)
    assert inj.events[0].data["channels"] == list(f.channels)
    assert not inj.any_active


def test_servo_bias_and_damage_exact() -> None:
    """bias: u + d (surfaces in rad, throttle its own); damage: k u."""
    cmds = commands()
    out, _ = servo_run(fault("servo.bias", channels=[c.value for c in SERVO_CHANNELS]), cmds)
    for i in range(50, 100):
        for k in range(4):
            assert out[i][k] == 1.0 * cmds[i][k] + (-2.0 * DEG_TO_RAD)
        assert out[i][4] == cmds[i][4] + (-0.1)
    out, _ = servo_run(fault("servo.damage", params={"gain": 0.7}), cmds)
    for i in range(50, 100):
        for k in range(4):
            assert out[i][k] == 0.7 * cmds[i][k] + 0.0
        assert out[i][4] == cmds[i][4]


def test_servo_stuck_holds_last_normal_position() -> None:
    """stuck: k = 0, d = the actual position at onset, whatever is commanded after."""
    cmds = commands()
    pos = [[0.01 * i + k for k in range(5)] for i in range(len(cmds))]
    out, inj = servo_run(fault("servo.stuck", t0=1.0, dur=1.0), cmds, pos)
    i0 = 50
    for i in range(i0, 100):
        assert out[i][:4] == pos[i0][:4]
        assert out[i][4] == cmds[i][4]
    assert inj.events[0].data["held"]["front_left_aileron"] == pos[i0][0]


def test_loose_zero_play_is_pure_gain() -> None:
    """loose with play 0: exactly k u_c (d = 0)."""
    cmds = commands()
    out, _ = servo_run(fault("servo.loose", params={"play_deg": 0.0, "gain": 0.9}), cmds)
    for i in range(50, 100):
        for k in range(4):
            assert out[i][k] == 0.9 * cmds[i][k]


def test_loose_backlash() -> None:
    """loose: the output does not move until the input has crossed the play, then lags by play/2."""
    h = 0.5 * 2.0 * DEG_TO_RAD
    ramp = [0.0] * 50 + [0.001 * j for j in range(100)] + [0.099 - 0.001 * j for j in range(50)]
    cmds = [[u, 0.0, 0.0, 0.0, 0.0] for u in ramp]
    out, _ = servo_run(
        fault(
            "servo.loose",
            t0=1.0,
            dur=None,
            channels=["front_left_aileron"],
            params={"gain": 1.0, "play_deg": 2.0},
        ),
        cmds,
    )
    ys = [o[0] for o in out]
    assert ys[50] == 0.0
    for i in range(50, 150):
        u = ramp[i]
        assert ys[i] == pytest.approx(max(0.0, u - h), abs=1e-15)
    # on reversal the output holds until the input has come back through the play
    top = ys[149]
    for i in range(150, 200):
        if ramp[i] > top - h:
            assert ys[i] == pytest.approx(top, abs=1e-15)
        else:
            assert ys[i] == pytest.approx(ramp[i] + h, abs=1e-15)


def test_jitter_bursts_seeded_and_bounded() -> None:
    """jitter: first burst at onset, |d| <= A, quiet between bursts, same seed same bursts."""
    cmds = [[0.0] * 5 for _ in range(3000)]
    f = fault("servo.jitter", t0=1.0, dur=50.0, params={"burst_s": 0.2, "interval_s": 2.0})
    a, _ = servo_run(f, cmds, seed=5)
    b, _ = servo_run(f, cmds, seed=5)
    c, _ = servo_run(f, cmds, seed=6)
    assert a == b and a != c
    amp = 3.0 * DEG_TO_RAD
    d = np.array([row[0] for row in a])
    assert np.all(np.abs(d) <= amp)
    assert np.all(d[:50] == 0.0)
    assert np.all(d[50:60] != 0.0)  # first burst at onset, 0.2 s = 10 ticks
    active = d[50:2550] != 0.0
    frac = active.mean()
    assert 0.03 < frac < 0.3  # ~0.2 / 2.2
    starts = np.count_nonzero(np.diff(active.astype(int)) == 1)
    assert starts > 5


# ------------------------------------------------------------------------------------------- schedule
def test_phase_relative_onset_first_entry_only() -> None:
    """A phase onset is armed at the first entry of the phase, plus the offset; re-entry ignored."""
    f = resolve_fault(
        FaultSpec(id="servo.damage", onset=Onset(phase=Phase.level, offset_s=2.0), duration_s=3.0)
    )
    inj = FaultInjector(faults=[f], seed=0, fc_rate_hz=FC)
    t = 0.0
    seen = []
    for i in range(1000):
        t = i * DT
        if i == 100:
            inj.on_phase(phase=Phase.climb, t_s=t)
        if i == 200:
            inj.on_phase(phase=Phase.level, t_s=t)
        if i == 300:
            inj.on_phase(phase=Phase.level, t_s=t)
        inj.update(t_s=t)
        seen.append(inj.any_active)
    on = [i for i, a in enumerate(seen) if a]
    assert on[0] == 300 and on[-1] == 449
    assert [(e.kind, round(e.t_s, 6)) for e in inj.events] == [("fault_onset", 6.0), ("fault_end", 9.0)]


def test_random_offset_drawn_from_rng() -> None:
    """A UniformRange offset is drawn from the given rng, reproducibly."""
    spec = FaultSpec(id="imu.bias", onset=Onset(phase=Phase.glide, offset_s=UniformRange(min=1.0, max=5.0)))
    a = resolve_fault(spec, rng=np.random.default_rng(1))
    b = resolve_fault(spec, rng=np.random.default_rng(1))
    assert a == b and 1.0 <= a.onset_offset_s <= 5.0
    with pytest.raises(FaultSpecError) as e:
        resolve_fault(spec)
    assert e.value.field == "fault.onset.offset_s"


def test_no_fault_injector_is_idle() -> None:
    """No fault: nothing active, nothing changed."""
    inj = FaultInjector(faults=[], seed=0, fc_rate_hz=FC)
    u = [0.1, 0.2, 0.3, 0.4, 0.5]
    inj.update(t_s=5.0)
    inj.apply_servos(commands=u, positions=u)
    assert u == [0.1, 0.2, 0.3, 0.4, 0.5] and not inj.any_active and not inj.events


def test_permanent_fault_never_ends() -> None:
    """duration None: active to the end."""
    _, inj = servo_run(fault("servo.damage", dur=None), commands(500))
    assert [e.kind for e in inj.events] == ["fault_onset"] and inj.any_active


# ------------------------------------------------------------------------------------------- catalog
def test_catalog_json_complete() -> None:
    """Every id: location, description, reference text, channels, params with unit/default/min/max."""
    js = catalog_json()
    assert {e["id"] for e in js} == set(CATALOG)
    required = {
        "gps.spoofing",
        "gps.weak_signal",
        "gps.weaker_signal",
        "gps.interruption",
        "imu.multiplicative",
        "imu.bias",
        "imu.drift",
        "imu.transient",
        "imu.disconnection",
        "servo.bias",
        "servo.stuck",
        "servo.loose",
        "servo.damage",
        "servo.jitter",
        "airspeed.bias",
        "baro.bias",
    }
    assert required <= set(CATALOG)
    for e in js:
        for key in ("id", "location", "sensor", "description", "reference", "formula", "channels", "params"):
            assert key in e
        assert e["channels"]["allowed"] and set(e["channels"]["default"]) <= set(e["channels"]["allowed"])
        assert tuple(e["channels"]["allowed"]) == allowed_channels(e["id"])
        for p in e["params"]:
            for key in ("name", "unit", "default", "min", "max", "choices", "description"):
                assert key in p
            if p["choices"] is None:
                assert p["min"] <= p["default"] <= p["max"]
                assert p["unit"]
            else:
                assert p["default"] in p["choices"]
    by_id = {e["id"]: e for e in js}
    assert by_id["imu.bias"]["reference"] and by_id["servo.bias"]["params"][0]["default"] == -2.0


def test_reference_defaults() -> None:
    """Defaults are the reference injections (docs/domain.md §4-§5)."""
    r = {fid: fault(fid) for fid in CATALOG}
    assert r["gps.spoofing"].params["lat_offset_deg"] == 0.05 == r["gps.spoofing"].params["lon_offset_deg"]
    assert (
        r["gps.weak_signal"].params["satellites"] == 12 and r["gps.weaker_signal"].params["satellites"] == 7
    )
    assert (r["imu.multiplicative"].params["gain_x"], r["imu.multiplicative"].params["gain_z"]) == (1.2, 1.3)
    assert (
        r["imu.bias"].params["bias_x"],
        r["imu.bias"].params["bias_y"],
        r["imu.bias"].params["bias_z"],
    ) == (3.0, 0.0, 5.0)
    assert r["servo.loose"].params["gain"] == 0.9 and r["servo.damage"].params["gain"] == 0.8
    assert r["servo.bias"].channels == tuple(c.value for c in SERVO_CHANNELS[:4])
    assert r["imu.disconnection"].params["signal"] == "all" and r["imu.bias"].params["signal"] == "attitude"


@pytest.mark.parametrize(
    ("spec", "field", "text"),
    [
        ({"id": "imu.nope"}, "faults[0].id", "unknown fault id"),
        (
            {"id": "imu.multiplicative", "params": {"gain_x": 5.0}},
            "faults[0].params.gain_x",
            "5.0 is above the maximum 3.0",
        ),
        ({"id": "imu.bias", "params": {"bias_q": 1.0}}, "faults[0].params.bias_q", "unknown parameter"),
        ({"id": "imu.bias", "params": {"signal": "temperature"}}, "faults[0].params.signal", "not one of"),
        ({"id": "imu.bias", "params": {"bias_x": "big"}}, "faults[0].params.bias_x", "not a number"),
        ({"id": "imu.bias", "channels": ["x", "w"]}, "faults[0].channels[1]", "not a channel"),
        ({"id": "imu.bias", "channels": ["x", "x"]}, "faults[0].channels[1]", "twice"),
        ({"id": "imu.bias", "channels": []}, "faults[0].channels", "at least one"),
        ({"id": "servo.stuck", "channels": ["elevator"]}, "faults[0].channels[0]", "not a channel"),
        ({"id": "gps.weak_signal", "params": {"satellites": 7.5}}, "faults[0].params.satellites", "whole"),
        (
            {"id": "gps.weak_signal", "params": {"satellites": -1}},
            "faults[0].params.satellites",
            "below the minimum",
        ),
        ({"id": "imu.transient", "duration_s": 3.0}, "faults[0].duration_s", "width_s"),
    ],
)
def test_invalid_specs_refused(spec: dict, field: str, text: str) -> None:
    """Refused with the field path named."""
    with pytest.raises(FaultSpecError) as e:
        resolve_fault(FaultSpec(onset=Onset(time_s=1.0), **spec), path="faults[0]")
    assert e.value.field == field
    assert text in str(e.value) and str(e.value).startswith(field + ": ")


def test_error_message_format() -> None:
    """The message the lead asked for."""
    with pytest.raises(FaultSpecError) as e:
        resolve_fault(
            FaultSpec(id="imu.multiplicative", params={"gain_x": 5.0}, onset=Onset(time_s=0.0)),
            path="faults[0]",
        )
    assert str(e.value) == "faults[0].params.gain_x: 5.0 is above the maximum 3.0"


def test_packets_field_names_match_oracle() -> None:
    """The oracle's field names exist in the packets."""
    names = {f"s.{f.name}" for f in fields(SensorPacket)} | {f"g.{f.name}" for f in fields(GpsPacket)}
    assert set(ATT + GYRO + ACC + MAG + GPS_RECEIVER_FIELDS) <= names


def test_faults_compose_in_list_order() -> None:
    """Two faults on one field: y_s = k2 (k1 y + d1) + d2, in list order."""
    b = fault("imu.bias", channels=["x"], params={"bias_x": 2.0})
    m = fault("imu.multiplicative", channels=["x"], params={"gain_x": 1.5})
    out, clean, _ = fly([b, m])
    for i in range(60, 90):
        assert out[i]["s.roll_rad"] == 1.5 * (clean[i]["s.roll_rad"] + 2.0 * DEG_TO_RAD)


def test_shared_injector_and_phase_onset_of_sensor_fault() -> None:
    """A suite given an injector uses it; a phase-relative sensor fault starts at entry + offset."""
    f = resolve_fault(FaultSpec(id="imu.bias", onset=Onset(phase=Phase.glide, offset_s=0.5), duration_s=1.0))
    inj = FaultInjector(faults=[f], seed=3, fc_rate_hz=FC)
    suite = SensorSuite(
        config=SensorConfig(),
        seed=3,
        fc_rate_hz=FC,
        duration_s=4.0,
        lat0_deg=45.0,
        lon0_deg=7.0,
        injector=inj,
    )
    assert suite.injector is inj
    tr, sp, gp = Truth(), SensorPacket(), GpsPacket()
    active = []
    for i in range(150):
        set_truth(tr, i * DT)
        inj.update(t_s=tr.t_s)  # the engine may update too: idempotent within a tick
        suite.sample(tr, sp, gp)
        active.append(sp.roll_rad != suite.clean_sensor.roll_rad)
        if i == 50:
            suite.on_phase(phase=Phase.glide, t_s=tr.t_s)
    on = [i for i, a in enumerate(active) if a]
    assert on[0] == 75 and on[-1] == 124
    assert [e.kind for e in inj.events] == ["fault_onset", "fault_end"]
    assert suite.active_fault_ids == () and not suite.any_fault_active
    assert suite.events == []  # the shared injector's owner reports them


def test_own_injector_takes_sensor_faults_only() -> None:
    """Built from `faults`, the suite's injector keeps the sensor faults and reports their events."""
    faults = [fault("servo.damage", t0=0.1), fault("imu.bias", t0=0.2)]
    _, _, suite = fly(faults, ticks=20)
    assert [(e.kind, e.name) for e in suite.events] == [("fault_onset", "imu.bias")]
