"""Residuals between redundant sources and the detection statistics built on them (docs/diagnosis.md §2).

Each residual compares two ways of knowing the same thing, so that the aircraft's own motion (manoeuvres,
turbulence, the flight computer reacting to a fault) cancels and what is left is a sensor or an actuator that
disagrees with the others:

- `ahrs_gyro_<x|y|z>`: the AHRS attitude step between samples minus the step the gyros explain (Euler
  kinematics, trapezoidal), rad per sample;
- `grav_<roll|pitch>`: AHRS roll/pitch minus the gravity direction the accelerometers give once the turn and
  pull-up accelerations (gyro rate x airspeed) are removed, rad, low-passed 1 s;
- `mag_<x|y|z>`: the measured field minus the site field rotated into body axes by the AHRS attitude, gauss;
- `gps_jump_<n|e>`: each fix's position step minus what its own velocity explains, m;
- `gps_air_<n|e>`: GPS velocity minus air-data dead reckoning (true airspeed along the AHRS heading, plus a
  wind learnt over a minute), m/s, at the fix's time of validity;
- `baro_gps`: barometric minus GPS altitude, less its offset learnt over two minutes, m;
- `servo_<channel>`: measured servo position minus the healthy actuator's one-step prediction, rad (1 for
  the throttle); samples where the actuator's rate limit or travel can bind are not evidence.

`SignalStream` computes them causally from consecutive chunks of observables: one chunk offline, many online.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from sim_worker import portable
from sim_worker.diagnosis import fits
from sim_worker.diagnosis.observables import Site
from sim_worker.diagnosis.windows import (
    Delay,
    HoldLast,
    Learnt,
    LowPass,
    Previous,
    RunLength,
    WindowMean,
    WindowSlope,
    WindowStd,
    WindowSum,
    wrap_pi,
)
from sim_worker.units import G0_MPS2, ISA_RHO0_KGPM3, isa_density_kgpm3_array, metres_per_degree

AXES = ("x", "y", "z")
SURFACES = ("front_left_aileron", "front_right_aileron", "left_ruddervator", "right_ruddervator")
SERVO_CHANNELS = (*SURFACES, "throttle")
IMU_SIGNALS = ("attitude", "rate", "accel")
_IMU_NAMES = {
    "x": ("imu_roll_rad", "imu_p_radps", "imu_ax_mps2"),
    "y": ("imu_pitch_rad", "imu_q_radps", "imu_ay_mps2"),
    "z": ("imu_yaw_rad", "imu_r_radps", "imu_az_mps2"),
}
_GPS_FIELDS = ("gps_lat_deg", "gps_lon_deg", "gps_alt_m", "gps_vn_mps", "gps_ve_mps", "gps_satellites")

SETTLE_S = 5.0  # the tube launch and its transients: no evidence before this
MIN_HEIGHT_M = 5.0  # near the ground (the impact) nothing is evidence either
AIRSPEED_MIN_MPS = 12.0  # below this the pitot and the turn correction mean little
WIND_TAU_S = 60.0  # wind learnt over a minute: gusts pass, a step in airspeed does not
BARO_OFFSET_TAU_S = 10.0  # baro-GPS offset learnt over 10 s: shorter than the GNSS error's 60 s correlation
STATUS_TAU_S = 60.0  # the receiver's usual satellite count and accuracy, learnt over a minute
SLOPE_WINDOW_S = 1.5  # AHRS-gyro disagreement rate: least-squares slope over this window
DRIFT_WINDOW_S = 8.0  # ... and the disagreement accumulated over this one
GPS_DRIFT_WINDOW_S = 5.0
SERVO_RMS_WINDOW_S = 0.5
ACTIVITY_WINDOW_S = 30.0
SATELLITES_MAX = 32  # GPS constellation size: the satellite shortfall is counted from it
ACTIVITY_LAG_S = 2.0
ACTIVITY_MIN_S = 10.0
SERVO_RATE_BIND_RAD = 0.2  # a command this far from the position can saturate the servo's rate limit
SERVO_TRAVEL_RAD = 0.43  # ... and one beyond this its travel


@dataclass(frozen=True, slots=True)
class ActuatorModel:
    """A healthy servo at the record rate: pos[k+1] = a pos[k] + b1 cmd[k-1] + b0 cmd[k] (docs §2.1)."""

    a: float
    b0: float
    b1: float

    @classmethod
    def from_lag(cls, *, tau_s: float, fdm_rate_hz: float, steps: int) -> ActuatorModel:
        """JSBSim's Tustin lag stepped `steps` times per record sample with the command held."""
        c = 1.0 / tau_s
        dt = 1.0 / fdm_rate_hz
        ca = dt * c / (2.0 + dt * c)
        cb = (2.0 - dt * c) / (2.0 + dt * c)
        # the first FDM step sees the new command and the previous one, the others the new one twice
        a = cb**steps
        b1 = ca * cb ** (steps - 1)
        b0 = ca * cb ** (steps - 1) + sum(2.0 * ca * cb**j for j in range(steps - 1))
        return cls(a=a, b0=b0, b1=b1)

    @classmethod
    def fit(cls, *, pos: np.ndarray, cmd: np.ndarray) -> ActuatorModel:
        """Least-squares identification from fault-free data (pos[k+1] on pos[k], cmd[k-1], cmd[k])."""
        a = np.column_stack((pos[1:-1], cmd[:-2], cmd[1:-1]))
        coef = fits.least_squares(a, pos[2:])
        return cls(a=float(coef[0]), b1=float(coef[1]), b0=float(coef[2]))

    def as_json(self) -> dict[str, float]:
        """For the model file."""
        return {"a": self.a, "b0": self.b0, "b1": self.b1}


# The documented actuators (docs/aircraft.md): servo lag 0.04 s, throttle (ESC + motor) lag 0.1 s.
ACTUATOR_LAGS_S: dict[str, float] = {**{ch: 0.04 for ch in SURFACES}, "throttle": 0.1}
DEFAULT_FDM_RATE_HZ = 150.0


def default_actuators(
    *, record_rate_hz: float = 50.0, fdm_rate_hz: float = DEFAULT_FDM_RATE_HZ, lags_s: Mapping[str, float] | None = None
) -> dict[str, ActuatorModel]:
    """The actuator models at the record rate for the documented (or given) lags."""
    steps = max(1, round(fdm_rate_hz / record_rate_hz))
    lags = dict(ACTUATOR_LAGS_S if lags_s is None else lags_s)
    return {ch: ActuatorModel.from_lag(tau_s=lags[ch], fdm_rate_hz=fdm_rate_hz, steps=steps) for ch in SERVO_CHANNELS}


def servo_columns(channel: str) -> tuple[str, str]:
    """(command, position) observable names of a servo channel."""
    unit = "norm" if channel == "throttle" else "rad"
    return f"cmd_{channel}_{unit}", f"pos_{channel}_{unit}"


class SignalStream:
    """Residuals and detection statistics of one log, fed chunk by chunk (the same values offline and online).

    `push(chunk)` takes a mapping observable name -> samples (consecutive with the last chunk) and returns
    `(residuals, stats)`: residual signals in their units, and non-negative detection statistics that a
    calibration turns into scores (statistic / fault-free threshold).
    """

    def __init__(
        self,
        *,
        site: Site,
        dt_s: float,
        actuators: Mapping[str, ActuatorModel] | None = None,
        gps_latency_s: float = 0.1,
        positions_measured: bool = True,
    ) -> None:
        self.site = site
        self.dt_s = dt_s
        self.actuators = dict(actuators) if actuators is not None else default_actuators(record_rate_hz=1.0 / dt_s)
        self.positions_measured = positions_measured
        self._k_lat, self._k_lon = metres_per_degree(lat0_deg=site.launch_lat_deg)
        n = lambda seconds: max(1, round(seconds / dt_s))  # noqa: E731
        lat = max(0, round(gps_latency_s / dt_s))
        self._prev_t = Previous()
        # AHRS vs gyro
        self._prev_att = {a: Previous() for a in AXES}
        self._prev_rate = {a: Previous() for a in AXES}
        self._cum = {a: 0.0 for a in AXES}
        self._slope = {a: WindowSlope(n(SLOPE_WINDOW_S)) for a in AXES}
        self._drift = {a: WindowSum(n(DRIFT_WINDOW_S)) for a in AXES}
        # gravity reference
        self._v_lp = LowPass(tau_s=0.2, dt_s=dt_s)
        self._prev_v = Previous()
        self._vdot_lp = LowPass(tau_s=0.5, dt_s=dt_s, x0=0.0)
        self._grav_lp = {k: LowPass(tau_s=1.0, dt_s=dt_s, x0=0.0) for k in ("roll", "pitch")}
        # magnetometer
        self._mag_lp = {a: LowPass(tau_s=0.2, dt_s=dt_s, x0=0.0) for a in (*AXES, "norm")}
        # GPS
        self._prev_gps = {f: Previous() for f in _GPS_FIELDS}
        self._last_fix: tuple[float, float, float, float, float] = (np.nan,) * 5  # t, n, e, vn, ve
        self._jump_sum = {c: WindowSum(n(GPS_DRIFT_WINDOW_S)) for c in "ne"}
        self._air_delay = {c: Delay(lat, fill=0.0) for c in "ne"}
        self._air_hold = {c: HoldLast() for c in ("n", "e", "along", "cross")}
        self._wind = {c: Learnt(tau_s=WIND_TAU_S, dt_s=dt_s) for c in "ne"}
        self._air_lp = {c: LowPass(tau_s=1.0, dt_s=dt_s, x0=0.0) for c in ("n", "e", "along", "cross")}
        self._baro_delay = Delay(lat, fill=np.nan)
        self._baro_offset = Learnt(tau_s=BARO_OFFSET_TAU_S, dt_s=dt_s)
        self._baro_res_hold = HoldLast()
        self._baro_res_lp = LowPass(tau_s=0.5, dt_s=dt_s, x0=0.0)
        self._sats = Learnt(tau_s=STATUS_TAU_S, dt_s=dt_s)
        self._deficit = WindowMean(n(20.0))
        self._act_lp = LowPass(tau_s=2.0, dt_s=dt_s)
        self._act_std = WindowStd(n(ACTIVITY_WINDOW_S))
        self._act_seen = WindowSum(n(ACTIVITY_WINDOW_S))
        self._act_min = n(ACTIVITY_MIN_S)
        self._act_delay = Delay(n(ACTIVITY_LAG_S), fill=np.nan)
        self._eph = Learnt(tau_s=STATUS_TAU_S, dt_s=dt_s)
        # servos
        self._servo_prev_pos = {ch: Previous() for ch in SERVO_CHANNELS}
        self._servo_prev_cmd = {ch: Previous() for ch in SERVO_CHANNELS}
        self._servo_prev2_cmd = {ch: Previous() for ch in SERVO_CHANNELS}
        self._servo_bad = {ch: (Previous(fill=1.0), Previous(fill=1.0)) for ch in SERVO_CHANNELS}
        self._servo_rms = {ch: WindowStd(n(SERVO_RMS_WINDOW_S)) for ch in SERVO_CHANNELS}
        self._servo_sum = {ch: WindowSum(n(SERVO_RMS_WINDOW_S)) for ch in SERVO_CHANNELS}
        # air data steps
        self._prev_tas = Previous()
        self._prev_acc = Previous()
        self._prev_baro = Previous()
        self._last_baro: tuple[float, float] = (np.nan, np.nan)
        # dead outputs
        self._zero_run = {(a, s): RunLength() for a in AXES for s in IMU_SIGNALS}
        self._zero_prev = {(a, s): Previous() for a in AXES for s in IMU_SIGNALS}

    # ------------------------------------------------------------------------------------------ chunk
    def push(self, c: Mapping[str, np.ndarray]) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
        """Residuals and statistics of the next chunk of samples."""
        t = np.asarray(c["t_s"], dtype=np.float64)
        res: dict[str, np.ndarray] = {}
        stat: dict[str, np.ndarray] = {}
        prev_t = self._prev_t(t)
        dt = t - prev_t
        height = c["baro_alt_m"] - self.site.ground_elev_m
        ias, tas = _airspeeds(c["air_diff_pressure_pa"], c["baro_alt_m"])
        valid = (t > SETTLE_S) & (height > MIN_HEIGHT_M)
        flying = valid & (tas > AIRSPEED_MIN_MPS)
        res["valid"] = valid.astype(np.float64)
        res["ias_mps"] = ias
        res["tas_mps"] = tas
        # how rough the air is: the spread of the airspeed about its 2 s mean over the last half minute, 2 s
        # old (a fault's own step is not roughness yet); it scales the thresholds of the checks the air
        # itself disturbs (docs/diagnosis.md §3.1). Until it has seen 10 s of flight it is not known (NaN).
        gust = tas - self._act_lp(tas)
        rough = self._act_std(np.where(valid, gust, 0.0))
        seen = self._act_seen(valid.astype(np.float64))
        res["air_activity"] = self._act_delay(np.where(seen >= self._act_min, rough, np.nan))
        self._ahrs_gyro(c, dt, valid, res, stat)
        self._gravity(c, tas, flying, res, stat)
        self._magnetometer(c, valid, res, stat)
        self._gps(c, t, tas, valid, res, stat)
        if self.positions_measured:
            self._servos(c, valid, res, stat)
        self._air_data_steps(c, ias, tas, dt, valid, res, stat)
        self._dead_outputs(c, valid, stat)
        if "fc_roll_cmd_rad" in c:
            res["track_roll"] = wrap_pi(c["fc_roll_cmd_rad"] - c["imu_roll_rad"])
        if "fc_pitch_cmd_rad" in c:
            res["track_pitch"] = c["fc_pitch_cmd_rad"] - c["imu_pitch_rad"]
        return res, stat

    # ------------------------------------------------------------------------------------------ parts
    def _ahrs_gyro(self, c: Mapping[str, np.ndarray], dt: np.ndarray, valid: np.ndarray, res: dict, stat: dict) -> None:
        roll, pitch = c["imu_roll_rad"], c["imu_pitch_rad"]
        p, q, r = c["imu_p_radps"], c["imu_q_radps"], c["imu_r_radps"]
        sr, cr = np.sin(roll), np.cos(roll)
        cp = np.cos(pitch)
        cp = np.where(np.abs(cp) < 0.05, np.copysign(0.05, cp), cp)
        qs_rc = q * sr + r * cr
        rates = {"x": p + np.sin(pitch) / cp * qs_rc, "y": q * cr - r * sr, "z": qs_rc / cp}
        for a in AXES:
            angle = c[_IMU_NAMES[a][0]]
            prev = self._prev_att[a](angle)
            prev_rate = self._prev_rate[a](rates[a])
            step = wrap_pi(angle - prev)
            predicted = 0.5 * (rates[a] + prev_rate) * dt
            e = np.where(valid, step - predicted, 0.0)
            res[f"ahrs_gyro_{a}"] = e
            res[f"ahrs_pred_{a}"] = predicted  # the attitude step the gyros say (the true motion, or k times it)
            cum = self._cum[a] + np.cumsum(e)
            if cum.size:
                self._cum[a] = float(cum[-1])
            res[f"ahrs_gyro_cum_{a}"] = cum
            stat[f"ahrs_jump_{a}"] = np.abs(e)
            stat[f"ahrs_rate_{a}"] = np.where(valid, np.abs(self._slope[a](cum)) / self.dt_s, 0.0)
            stat[f"ahrs_drift_{a}"] = np.where(valid, np.abs(self._drift[a](e)), 0.0)

    def _gravity(self, c: Mapping[str, np.ndarray], tas: np.ndarray, flying: np.ndarray, res: dict, stat: dict) -> None:
        v = self._v_lp(np.maximum(tas, AIRSPEED_MIN_MPS))
        prev_v = self._prev_v(v)
        vdot = self._vdot_lp((v - prev_v) / self.dt_s)
        gx = vdot - c["imu_ax_mps2"]
        gy = c["imu_r_radps"] * v - c["imu_ay_mps2"]
        gz = -c["imu_q_radps"] * v - c["imu_az_mps2"]
        roll_g = portable.atan2(gy, gz)
        pitch_g = portable.atan2(-gx, np.hypot(gy, gz))
        for name, diff in (("roll", wrap_pi(c["imu_roll_rad"] - roll_g)), ("pitch", c["imu_pitch_rad"] - pitch_g)):
            lp = self._grav_lp[name](np.where(flying, diff, 0.0))
            res[f"grav_{name}"] = np.where(flying, lp, 0.0)
            stat[f"grav_{name}"] = np.abs(res[f"grav_{name}"])
        f = np.sqrt(c["imu_ax_mps2"] ** 2 + c["imu_ay_mps2"] ** 2 + c["imu_az_mps2"] ** 2)
        res["specific_force_mps2"] = f

    def _magnetometer(self, c: Mapping[str, np.ndarray], valid: np.ndarray, res: dict, stat: dict) -> None:
        field = self.site.mag_field_ned_gauss
        if field is None or "mag_x_gauss" not in c:
            return
        mn, me, md = field
        cr, sr = np.cos(c["imu_roll_rad"]), np.sin(c["imu_roll_rad"])
        cp, sp = np.cos(c["imu_pitch_rad"]), np.sin(c["imu_pitch_rad"])
        cy, sy = np.cos(c["imu_yaw_rad"]), np.sin(c["imu_yaw_rad"])
        h1 = cy * mn + sy * me
        h2 = -sy * mn + cy * me
        z1 = sp * h1 + cp * md
        expected = {"x": cp * h1 - sp * md, "y": cr * h2 + sr * z1, "z": -sr * h2 + cr * z1}
        mx, my, mz = c["mag_x_gauss"], c["mag_y_gauss"], c["mag_z_gauss"]
        measured = {"x": mx, "y": my, "z": mz}
        norm = np.sqrt(mx * mx + my * my + mz * mz) - float(np.sqrt(mn * mn + me * me + md * md))
        for a in (*AXES, "norm"):
            diff = norm if a == "norm" else measured[a] - expected[a]
            res[f"mag_{a}"] = np.where(valid, diff, 0.0)
            stat[f"mag_{a}"] = np.where(valid, np.abs(self._mag_lp[a](np.where(valid, diff, 0.0))), 0.0)

    def _gps(
        self, c: Mapping[str, np.ndarray], t: np.ndarray, tas: np.ndarray, valid: np.ndarray, res: dict, stat: dict
    ) -> None:
        new = np.zeros(t.size, dtype=bool)
        for f in _GPS_FIELDS:
            x = np.asarray(c[f], dtype=np.float64)
            prev = self._prev_gps[f](x)
            new |= x != prev
        fix_type, sats = c["gps_fix_type"], c["gps_satellites"]
        has_fix = (fix_type >= 2) & (c["gps_lat_deg"] != 0.0)
        north = (c["gps_lat_deg"] - self.site.launch_lat_deg) * self._k_lat
        east = (c["gps_lon_deg"] - self.site.launch_lon_deg) * self._k_lon
        vn, ve = c["gps_vn_mps"], c["gps_ve_mps"]
        res["gps_north_m"], res["gps_east_m"] = north, east
        res["fix_new"] = new.astype(np.float64)
        # position step per good fix minus the mean velocity times the time since the previous good fix
        jumps = {"n": np.zeros(t.size), "e": np.zeros(t.size)}
        idx = np.flatnonzero(new & has_fix)
        if idx.size:
            t1, n1, e1, vn1, ve1 = t[idx], north[idx], east[idx], vn[idx], ve[idx]
            last = self._last_fix
            t0 = np.concatenate(([last[0]], t1[:-1]))
            n0 = np.concatenate(([last[1]], n1[:-1]))
            e0 = np.concatenate(([last[2]], e1[:-1]))
            vn0 = np.concatenate(([last[3]], vn1[:-1]))
            ve0 = np.concatenate(([last[4]], ve1[:-1]))
            gap = t1 - t0
            ok = gap <= 1.0  # after an outage the velocity in between is not known: no evidence (NaN: none yet)
            jumps["n"][idx] = np.where(ok, (n1 - n0) - 0.5 * (vn1 + vn0) * gap, 0.0)
            jumps["e"][idx] = np.where(ok, (e1 - e0) - 0.5 * (ve1 + ve0) * gap, 0.0)
            self._last_fix = (float(t1[-1]), float(n1[-1]), float(e1[-1]), float(vn1[-1]), float(ve1[-1]))
        for comp in "ne":
            j = np.where(valid, jumps[comp], 0.0)
            res[f"gps_jump_{comp}"] = j
            stat[f"gps_jump_{comp}"] = np.abs(j)
            stat[f"gps_drift_{comp}"] = np.abs(self._jump_sum[comp](j))
        # GPS velocity (valid 0.1 s ago) vs air data dead reckoning of that instant plus the learnt wind
        yaw, pitch = c["imu_yaw_rad"], c["imu_pitch_rad"]
        air = {"n": tas * np.cos(pitch) * np.cos(yaw), "e": tas * np.cos(pitch) * np.sin(yaw)}
        usable = new & has_fix & valid & (tas > AIRSPEED_MIN_MPS)
        r: dict[str, np.ndarray] = {}
        for comp, gv in (("n", vn), ("e", ve)):
            diff = gv - self._air_delay[comp](air[comp])
            wind = self._wind[comp](diff, usable)
            r[comp] = np.nan_to_num(diff - wind)
            res[f"wind_{comp}_mps"] = wind
        # along and across the heading: an airspeed error shows along it, a heading error across it
        cy, sy = np.cos(yaw), np.sin(yaw)
        r["along"] = r["n"] * cy + r["e"] * sy
        r["cross"] = -r["n"] * sy + r["e"] * cy
        learnt = ~np.isnan(res["wind_n_mps"])
        for comp in ("n", "e", "along", "cross"):
            held = np.where(valid & has_fix & learnt, self._air_hold[comp](r[comp], usable), 0.0)
            res[f"gps_air_{comp}"] = held
            stat[f"gps_air_{comp}"] = np.abs(self._air_lp[comp](held))
        # baro vs GPS altitude (the baro of the fix's time of validity), less the learnt offset
        past_baro = self._baro_delay(c["baro_alt_m"])
        good3d = new & has_fix & (fix_type >= 3) & ~np.isnan(past_baro)
        diff = past_baro - c["gps_alt_m"]
        offset = self._baro_offset(diff, good3d)
        held = self._baro_res_hold(np.nan_to_num(diff - offset), good3d)
        rb = np.where(valid & ~np.isnan(offset), held, 0.0)
        res["baro_gps"] = rb
        stat["baro_gps"] = np.abs(self._baro_res_lp(rb))
        # receiver status against what it usually reports
        usual_sats = self._sats(sats.astype(np.float64), new)
        usual_eph = self._eph(np.minimum(c["gps_eph_m"], 99.99), new)
        res["usual_satellites"] = usual_sats
        usual = np.where(np.isnan(usual_sats), sats, usual_sats)
        stat["gps_sats_drop"] = np.where(valid, np.maximum(usual - sats, 0.0), 0.0)
        # a count that stays low: the wander of a healthy receiver averages out over 20 s, a lost share does not
        stat["gps_sats_deficit"] = np.where(valid, self._deficit(usual - sats), 0.0)
        # the count against the most a receiver can track (a limit check: the calibration learns how low the
        # healthy count at this site goes)
        stat["gps_sats_short"] = np.where(valid & (sats > 0), float(SATELLITES_MAX) - sats, 0.0)
        stat["gps_fix_loss"] = np.where(valid, np.maximum(3.0 - fix_type, 0.0), 0.0)
        eph_ratio = np.minimum(c["gps_eph_m"], 99.99) / np.maximum(np.nan_to_num(usual_eph, nan=1.0), 0.1)
        stat["gps_eph_rise"] = np.where(valid, np.maximum(eph_ratio - 1.0, 0.0), 0.0)

    def _servos(self, c: Mapping[str, np.ndarray], valid: np.ndarray, res: dict, stat: dict) -> None:
        for ch in SERVO_CHANNELS:
            cmd_name, pos_name = servo_columns(ch)
            if pos_name not in c:
                continue
            m = self.actuators[ch]
            pos, cmd = c[pos_name], c[cmd_name]
            p1 = self._servo_prev_pos[ch](pos)
            c1 = self._servo_prev_cmd[ch](cmd)
            c2 = self._servo_prev2_cmd[ch](c1)
            pred = m.a * p1 + m.b1 * c2 + m.b0 * c1
            # the linear model holds inside the rate limit and the travel: elsewhere no evidence (3 samples)
            reach = SERVO_RATE_BIND_RAD if ch != "throttle" else 2.0
            travel = SERVO_TRAVEL_RAD if ch != "throttle" else 2.0
            bad = (np.abs(cmd - pos) > reach) | (np.abs(cmd) > travel)
            b1, b2 = self._servo_bad[ch]
            prev_bad = b1(bad.astype(np.float64))
            prev2_bad = b2(prev_bad)
            ok = valid & ~bad & (prev_bad < 0.5) & (prev2_bad < 0.5)
            e = np.where(ok, pos - pred, 0.0)
            res[f"servo_{ch}"] = e
            res[f"servo_ok_{ch}"] = ok.astype(np.float64)
            # regressors of the gain/offset fit: pos[k+1] - a pos[k] = k (b1 u[k-1] + b0 u[k]) + (1 - a) d
            res[f"servo_y_{ch}"] = np.where(ok, pos - m.a * p1, 0.0)
            res[f"servo_x_{ch}"] = np.where(ok, m.b1 * c2 + m.b0 * c1, 0.0)
            stat[f"servo_{ch}"] = np.abs(e)
            stat[f"servo_rms_{ch}"] = self._servo_rms[ch](e)
            stat[f"servo_mean_{ch}"] = np.abs(self._servo_sum[ch](e))

    def _air_data_steps(
        self,
        c: Mapping[str, np.ndarray],
        ias: np.ndarray,
        tas: np.ndarray,
        dt: np.ndarray,
        valid: np.ndarray,
        res: dict,
        stat: dict,
    ) -> None:
        """Airspeed and baro steps the inertial sensors do not explain (a sensor that jumped, not the air)."""
        prev_tas = self._prev_tas(tas)
        accel = c["imu_ax_mps2"] - G0_MPS2 * np.sin(c["imu_pitch_rad"])  # along-track acceleration
        prev_acc = self._prev_acc(accel)
        e = (tas - prev_tas) - 0.5 * (accel + prev_acc) * dt
        e = np.where(valid & (tas > AIRSPEED_MIN_MPS), e, 0.0)
        res["air_step"] = e
        stat["air_step"] = np.abs(e)
        # baro: on each new baro sample, its step minus the GPS vertical speed times the time since the last one
        baro = c["baro_alt_m"]
        prev = self._prev_baro(baro)
        new = baro != prev
        climb = -c["gps_vd_mps"] if "gps_vd_mps" in c else c.get("nav_climb_rate_mps", np.zeros(baro.size))
        t = c["t_s"]
        eb = np.zeros(baro.size)
        idx = np.flatnonzero(new)
        if idx.size:
            last_t = self._last_baro[0]
            last_h = self._last_baro[1]
            t0 = np.concatenate(([last_t], t[idx[:-1]]))
            h0 = np.concatenate(([last_h], baro[idx[:-1]]))
            gap = t[idx] - t0
            ok = np.isfinite(t0) & (gap <= 0.5)
            eb[idx] = np.where(ok, (baro[idx] - h0) - climb[idx] * gap, 0.0)
            self._last_baro = (float(t[idx[-1]]), float(baro[idx[-1]]))
        eb = np.where(valid, eb, 0.0)
        res["baro_step"] = eb
        stat["baro_step"] = np.abs(eb)

    def _dead_outputs(self, c: Mapping[str, np.ndarray], valid: np.ndarray, stat: dict) -> None:
        for a in AXES:
            runs = []
            for sig, name in zip(IMU_SIGNALS, _IMU_NAMES[a], strict=True):
                x = c[name]
                prev = self._zero_prev[(a, sig)](x)
                runs.append(self._zero_run[(a, sig)]((x == 0.0) & (prev == 0.0)))
            stat[f"imu_dead_{a}"] = np.where(valid, np.maximum.reduce(runs).astype(np.float64), 0.0)


def _airspeeds(diff_pressure_pa: np.ndarray, baro_alt_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(indicated, true) airspeed from the pitot and the baro altitude (ISA density)."""
    ias = np.sqrt(2.0 * np.maximum(diff_pressure_pa, 0.0) / ISA_RHO0_KGPM3)
    rho = isa_density_kgpm3_array(baro_alt_m)
    return ias, ias * np.sqrt(ISA_RHO0_KGPM3 / rho)
