"""A flown run written as a flight log: MAVLink tlog, DataFlash `.bin`, ULog, CSV (docs/flights.md §5).

What a real vehicle would have logged: the sensed, reported and commanded channels of a run (never its
truth), each in its format's own messages, units and resolution. The importer reads them back; the round
trip is the importer's test and lets a simulated run stand in for a flight in the validation tools.
Servo commands go out as PWM through a `ChannelMap` (the same map the importer uses to read them).
"""

from __future__ import annotations

import math
import struct
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from sim_worker.hil.channels import ChannelMap
from sim_worker.units import (
    CDEG_TO_RAD,
    M_TO_CM,
    M_TO_MM,
    PA_TO_HPA,
    RAD_TO_DEG,
    S_TO_US,
    pressure_pa_from_alt_m,
)

SURFACES = (
    "cmd_front_left_aileron_rad",
    "cmd_front_right_aileron_rad",
    "cmd_left_ruddervator_rad",
    "cmd_right_ruddervator_rad",
)
WALL_BASE_S = 1_780_000_000.0  # the tlog's receive stamps start here (a fixed date: the same run, the same bytes)


def commands_to_pwm(cols: Mapping[str, np.ndarray], servos: ChannelMap, n_out: int = 16) -> np.ndarray:
    """cmd_ columns -> PWM (µs, rows x outputs), the inverse of `readers.pwm_to_commands`."""
    n = len(cols["t_s"])
    r = servos.pwm
    half = (r.max_us - r.min_us) * 0.5
    out = np.full((n, n_out), r.trim_us, dtype=np.int64)
    for name, ch in zip(SURFACES, servos.surfaces(), strict=True):
        c = np.clip(np.asarray(cols[name]) / ch.full_scale_rad, -1.0, 1.0)
        out[:, ch.index] = np.round(r.trim_us + (-c if ch.reversed else c) * half)
    th = servos.throttle
    u = np.asarray(cols["cmd_throttle_norm"], dtype=np.float64)
    c = u * 2.0 - 1.0 if th.bipolar else u
    c = -c if th.reversed else c
    u = (c + 1.0) * 0.5 if th.bipolar else c
    out[:, th.index] = np.round(r.min_us + u * (r.max_us - r.min_us))
    return out


def _pwm_float(cols: Mapping[str, np.ndarray], servos: ChannelMap, n_out: int = 16) -> np.ndarray:
    """As `commands_to_pwm` without rounding (ULog's actuator_outputs are floats)."""
    n = len(cols["t_s"])
    r = servos.pwm
    half = (r.max_us - r.min_us) * 0.5
    out = np.full((n, n_out), float(r.trim_us))
    for name, ch in zip(SURFACES, servos.surfaces(), strict=True):
        c = np.clip(np.asarray(cols[name]) / ch.full_scale_rad, -1.0, 1.0)
        out[:, ch.index] = r.trim_us + (-c if ch.reversed else c) * half
    th = servos.throttle
    out[:, th.index] = r.min_us + np.asarray(cols["cmd_throttle_norm"]) * (r.max_us - r.min_us)
    return out


def _custom_mode(phase: int, mode: int) -> int:
    from sim_worker.hil.mavout import CUSTOM_MODE_OF, MODE_AUTO, MODE_TAKEOFF
    from sim_worker.specs.common import MODE_ORDER, PHASE_ORDER, FlightMode, Phase

    fm = MODE_ORDER[mode] if 0 <= mode < len(MODE_ORDER) else FlightMode.nominal
    if fm in CUSTOM_MODE_OF:
        return CUSTOM_MODE_OF[fm]
    ph = PHASE_ORDER[phase] if 0 <= phase < len(PHASE_ORDER) else Phase.level
    return MODE_TAKEOFF if ph is Phase.launch else MODE_AUTO


# --------------------------------------------------------------------------------------- tlog


def write_tlog(cols: Mapping[str, np.ndarray], path: Path, *, servos: ChannelMap | None = None) -> int:
    """The run's observable channels as a MAVLink v2 tlog, every message at every recorded row; frames written."""
    from pymavlink.dialects.v20 import common as mavlink

    from sim_worker.flights.readers import UAV_MODE_KEY, UAV_PHASE_KEY

    servos = servos or ChannelMap()
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    c = {k: np.asarray(v) for k, v in cols.items()}
    t = c["t_s"]
    pwm = commands_to_pwm(c, servos)
    stamp = struct.Struct(">Q")
    frames = 0
    last_hb = -math.inf
    last_cm = None
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "wb") as f:

        def put(msg: object, ts: float) -> None:
            nonlocal frames
            f.write(stamp.pack(round((WALL_BASE_S + ts) * S_TO_US)) + msg.pack(mav))  # type: ignore[attr-defined]
            frames += 1

        for i in range(t.size):
            ts = float(t[i])
            ms = round(ts * 1e3)
            us = round(ts * S_TO_US)
            phase, mode = int(c["phase"][i]), int(c["mode"][i])
            cm = _custom_mode(phase, mode)
            if ts - last_hb >= 1.0 or cm != last_cm:
                put(
                    mav.heartbeat_encode(
                        mavlink.MAV_TYPE_FIXED_WING,
                        mavlink.MAV_AUTOPILOT_GENERIC,
                        mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mavlink.MAV_MODE_FLAG_SAFETY_ARMED,
                        cm,
                        mavlink.MAV_STATE_ACTIVE,
                    ),
                    ts,
                )
                last_hb, last_cm = ts, cm
            put(mav.named_value_int_encode(ms, UAV_PHASE_KEY.encode(), phase), ts)
            put(mav.named_value_int_encode(ms, UAV_MODE_KEY.encode(), mode), ts)
            yaw = math.remainder(float(c["imu_yaw_rad"][i]), 2.0 * math.pi)
            put(
                mav.attitude_encode(
                    ms,
                    c["imu_roll_rad"][i],
                    c["imu_pitch_rad"][i],
                    yaw,
                    c["imu_p_radps"][i],
                    c["imu_q_radps"][i],
                    c["imu_r_radps"][i],
                ),
                ts,
            )
            baro = float(c["baro_alt_m"][i])
            put(
                mav.highres_imu_encode(
                    us,
                    c["imu_ax_mps2"][i],
                    c["imu_ay_mps2"][i],
                    c["imu_az_mps2"][i],
                    c["imu_p_radps"][i],
                    c["imu_q_radps"][i],
                    c["imu_r_radps"][i],
                    c["mag_x_gauss"][i],
                    c["mag_y_gauss"][i],
                    c["mag_z_gauss"][i],
                    pressure_pa_from_alt_m(baro) * PA_TO_HPA,
                    c["air_diff_pressure_pa"][i] * PA_TO_HPA,
                    baro,
                    15.0,
                    0x1FFF,
                ),
                ts,
            )
            vn, ve = float(c["gps_vn_mps"][i]), float(c["gps_ve_mps"][i])
            cog = round(math.atan2(ve, vn) % (2.0 * math.pi) / CDEG_TO_RAD) % 36000
            eph = float(c["gps_eph_m"][i])
            epv = float(c["gps_epv_m"][i]) if "gps_epv_m" in c else math.nan
            put(
                mav.gps_raw_int_encode(
                    us,
                    int(c["gps_fix_type"][i]),
                    round(c["gps_lat_deg"][i] * 1e7),
                    round(c["gps_lon_deg"][i] * 1e7),
                    round(c["gps_alt_m"][i] * M_TO_MM),
                    min(65534, round(eph * M_TO_CM)),
                    65535 if not math.isfinite(epv) else min(65534, round(epv * M_TO_CM)),
                    min(65534, round(math.hypot(vn, ve) * M_TO_CM)),
                    cog,
                    int(c["gps_satellites"][i]),
                ),
                ts,
            )
            put(
                mav.servo_output_raw_encode(
                    us % (1 << 32), 0, *(int(x) for x in pwm[i, :8]), *(int(x) for x in pwm[i, 8:16])
                ),
                ts,
            )
            if "fc_airspeed_mps" in c:
                put(
                    mav.vfr_hud_encode(
                        c["fc_airspeed_mps"][i],
                        math.hypot(vn, ve),
                        round(float(c["imu_yaw_rad"][i]) * RAD_TO_DEG) % 360,
                        round(float(c["cmd_throttle_norm"][i]) * 100),
                        baro,
                        float(c.get("nav_climb_rate_mps", np.zeros(t.size))[i]),
                    ),
                    ts,
                )
    return frames
