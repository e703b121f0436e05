"""Sensor monitors: is the GPS valid, is the IMU plausible, is the attitude source diverging (docs/domain.md §7).

Each judges one sample; the flight computer confirms a judgement over time with a `ConfirmTimer`.
"""

import math

from sim_worker.fcc.config import FlightComputerConfig
from sim_worker.fcc.packets import GpsPacket, SensorPacket
from sim_worker.units import G0_MPS2, wrap_pi

TWO_PI = 2.0 * math.pi


class ConfirmTimer:
    """A condition that must hold continuously for `confirm_s` before it is believed."""

    __slots__ = ("confirm_s", "since_s")

    def __init__(self, *, confirm_s: float) -> None:
        self.confirm_s = confirm_s
        self.since_s: float | None = None

    def update(self, *, condition: bool, t_s: float) -> bool:
        """Feed the condition now; True once it has held long enough."""
        if not condition:
            self.since_s = None
            return False
        if self.since_s is None:
            self.since_s = t_s
        return self.held(t_s)

    def held(self, t_s: float) -> bool:
        """The condition last fed has held long enough by `t_s` (without feeding it again)."""
        return self.since_s is not None and t_s - self.since_s >= self.confirm_s - 1e-9


def gps_problem(
    gps: GpsPacket,
    *,
    innovation_m: float,
    min_satellites: int,
    min_fix_type: int,
    gate_m: float,
    gate_eph: float,
) -> str:
    """Why this fix is not usable, or '' when it is."""
    if gps.fix_type < min_fix_type:
        return f"lost fix (fix_type {gps.fix_type})"
    if gps.satellites_visible < min_satellites:
        return f"too few satellites ({gps.satellites_visible} < {min_satellites})"
    gate = max(gate_m, gate_eph * gps.eph_m)
    if innovation_m > gate:
        return f"implausible jump ({innovation_m:.0f} m > {gate:.0f} m gate)"
    return ""


class ImuMonitor:
    """Plausibility of the IMU: accel magnitude, rate magnitude, attitude steps the gyros don't explain."""

    __slots__ = ("dt_s", "jump_rad", "last_pitch", "last_roll", "last_yaw", "max_acc", "max_rate", "min_acc")

    def __init__(
        self, *, dt_s: float, min_accel_mps2: float, max_accel_mps2: float, max_rate_radps: float, jump_rad: float
    ) -> None:
        self.dt_s = dt_s
        self.min_acc = min_accel_mps2
        self.max_acc = max_accel_mps2
        self.max_rate = max_rate_radps
        self.jump_rad = jump_rad
        self.last_roll: float | None = None
        self.last_pitch = 0.0
        self.last_yaw = 0.0

    def problem(self, s: SensorPacket) -> str:
        """Why this IMU sample is implausible, or '' when it is fine."""
        acc = math.sqrt(s.xacc_mps2 * s.xacc_mps2 + s.yacc_mps2 * s.yacc_mps2 + s.zacc_mps2 * s.zacc_mps2)
        reason = ""
        if acc < self.min_acc or acc > self.max_acc:
            reason = f"specific force {acc:.1f} m/s^2 out of range"
        elif (
            s.xgyro_radps > self.max_rate
            or s.xgyro_radps < -self.max_rate
            or s.ygyro_radps > self.max_rate
            or s.ygyro_radps < -self.max_rate
            or s.zgyro_radps > self.max_rate
            or s.zgyro_radps < -self.max_rate
        ):
            reason = "angular rate out of range"
        elif self.last_roll is not None:
            dt = self.dt_s
            d_roll = _wrap(s.roll_rad - self.last_roll) - s.xgyro_radps * dt
            d_pitch = (s.pitch_rad - self.last_pitch) - s.ygyro_radps * dt
            d_yaw = _wrap(s.yaw_rad - self.last_yaw) - s.zgyro_radps * dt
            worst = max(abs(d_roll), abs(d_pitch), abs(d_yaw))
            if worst > self.jump_rad:
                reason = f"attitude jump {math.degrees(worst):.1f} deg not seen by the gyros"
        self.last_roll, self.last_pitch, self.last_yaw = s.roll_rad, s.pitch_rad, s.yaw_rad
        return reason


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


class AttitudeCrossCheck:
    """Is the attitude source (the AHRS) slowly diverging? Three cross-checks, each a residual in rad:

    - rate: the AHRS attitude change the integrated body rates do not explain, leaking away over
      `attitude_rate_tau_s` (so a gyro bias stays small, a drift of D rad/s settles at D * tau);
    - gravity: AHRS roll/pitch against the gravity direction the accelerometers give (the bank of a gentle
      coordinated turn added), low-passed, updated only in steady flight (little rotation, no acceleration:
      then the specific force is -g);
    - heading: the GPS course against the course predicted from the AHRS heading, the airspeed and a wind
      estimated slowly from the two (a heading error turns the predicted course; a steady wind does not).

    `update` returns why the source is diverging now ('' while every residual is within its limit).
    `peaks` keeps each check's largest |residual| / limit so far (1.0: at its limit).
    """

    __slots__ = (
        "_cfg",
        "airspeed_f",
        "course_res",
        "dt_s",
        "grav",
        "last_fix_s",
        "peaks",
        "prev_att",
        "prev_rates",
        "rate_f",
        "rate_res",
        "speed_rate",
        "wind",
        "wind_age_s",
    )

    def __init__(self, *, dt_s: float, config: FlightComputerConfig) -> None:
        self.dt_s = dt_s
        self._cfg = config
        self.peaks = {"rate": 0.0, "gravity": 0.0, "heading": 0.0}
        self.reset()

    def reset(self) -> None:
        """Forget every residual and estimate (not the peaks): the checks start afresh."""
        self.rate_res = [0.0, 0.0, 0.0]  # roll, pitch, yaw: unexplained change, leaking
        self.rate_f = [0.0, 0.0, 0.0]  # ... smoothed
        self.grav = [0.0, 0.0]  # roll, pitch: AHRS minus the gravity direction
        self.course_res = 0.0
        self.wind: tuple[float, float] | None = None  # estimated wind, north and east (m/s)
        self.wind_age_s = 0.0  # of fixes the wind estimate has seen
        self.last_fix_s: float | None = None
        self.prev_att: tuple[float, float, float] | None = None
        self.prev_rates = (0.0, 0.0, 0.0)
        self.airspeed_f: float | None = None
        self.speed_rate = 0.0

    def update(
        self, s: SensorPacket, g: GpsPacket, *, airspeed_mps: float, gps_trusted: bool, launched: bool
    ) -> str:
        """One tick. `gps_trusted`: the GPS is judged valid; `launched`: past the launch phase."""
        cfg, dt = self._cfg, self.dt_s
        roll, pitch, yaw = s.roll_rad, s.pitch_rad, s.yaw_rad
        p, q, r = s.xgyro_radps, s.ygyro_radps, s.zgyro_radps
        sr, cr = math.sin(roll), math.cos(roll)
        cp = math.cos(pitch)
        if cp < 1e-3:
            cp = 1e-3
        qr = q * sr + r * cr  # body rates -> Euler angle rates (the AHRS angles' own kinematics)
        rates = (p + qr * math.sin(pitch) / cp, q * cr - r * sr, qr / cp)
        smooth = dt / cfg.attitude_smoothing_s
        prev_att = self.prev_att
        if prev_att is not None:
            res, res_f, prev = self.rate_res, self.rate_f, self.prev_rates
            leak = 1.0 - dt / cfg.attitude_rate_tau_s
            half_dt = 0.5 * dt
            d = roll - prev_att[0]  # trapezoidal integration of the rates
            x = res[0] * leak + (d + TWO_PI if d < -math.pi else d - TWO_PI if d > math.pi else d)
            res[0] = x = x - (rates[0] + prev[0]) * half_dt
            res_f[0] += (x - res_f[0]) * smooth
            res[1] = x = res[1] * leak + (pitch - prev_att[1]) - (rates[1] + prev[1]) * half_dt
            res_f[1] += (x - res_f[1]) * smooth
            d = yaw - prev_att[2]
            x = res[2] * leak + (d + TWO_PI if d < -math.pi else d - TWO_PI if d > math.pi else d)
            res[2] = x = x - (rates[2] + prev[2]) * half_dt
            res_f[2] += (x - res_f[2]) * smooth
        self.prev_att = (roll, pitch, yaw)
        self.prev_rates = rates

        # steady flight: no rotation, a load factor of 1, a steady airspeed
        v_f = self.airspeed_f if self.airspeed_f is not None else airspeed_mps
        filtered = v_f + (airspeed_mps - v_f) * smooth
        self.speed_rate += ((filtered - v_f) / dt - self.speed_rate) * smooth
        self.airspeed_f = filtered
        lim = cfg.steady_max_rate_radps
        if launched and -lim < p < lim and -lim < q < lim and -lim < r < lim:
            fx, fy, fz = s.xacc_mps2, s.yacc_mps2, s.zacc_mps2
            f_norm = math.sqrt(fx * fx + fy * fy + fz * fz)
            if abs(f_norm - G0_MPS2) < cfg.steady_max_load_error_mps2 and (
                abs(self.speed_rate) < cfg.steady_max_speed_rate_mps2
            ):
                k = dt / cfg.attitude_gravity_tau_s
                grav = self.grav
                # a (gentle) coordinated turn banks without any lateral specific force: tan(bank) = V psi_dot / g
                bank = math.atan2(-fy, -fz) + math.atan(airspeed_mps * rates[2] / G0_MPS2)
                grav[0] += (wrap_pi(roll - bank) - grav[0]) * k
                grav[1] += (pitch - math.atan2(fx, math.sqrt(fy * fy + fz * fz)) - grav[1]) * k

        # heading: the predicted ground velocity (air velocity along the heading + the wind) vs the GPS's
        if g.updated:
            self._course(g, yaw, airspeed_mps * cp, gps_trusted and launched)
        return self._verdict()

    def _course(self, g: GpsPacket, yaw: float, air_mps: float, usable: bool) -> None:
        cfg = self._cfg
        last, self.last_fix_s = self.last_fix_s, g.time_s
        if not usable or last is None or g.fix_type < 3 or air_mps <= 0.0:
            return
        if math.hypot(g.vn_mps, g.ve_mps) < cfg.heading_min_groundspeed_mps:
            return
        dt_fix = g.time_s - last
        an, ae = air_mps * math.cos(yaw), air_mps * math.sin(yaw)
        wn, we = g.vn_mps - an, g.ve_mps - ae
        if self.wind is None:
            self.wind, self.wind_age_s = (wn, we), 0.0
        else:
            self.wind_age_s += dt_fix
            # a running mean while the estimate is young (one gusty fix must not set it: in turbulence the
            # first fix after launch can be 10 m/s off), then a fading memory of `heading_wind_tau_s`
            kw = min(1.0, max(dt_fix / cfg.heading_wind_tau_s, dt_fix / max(self.wind_age_s, dt_fix)))
            self.wind = (self.wind[0] + (wn - self.wind[0]) * kw, self.wind[1] + (we - self.wind[1]) * kw)
        if self.wind_age_s < cfg.heading_wind_settle_s:
            return  # no course verdict before the wind is known
        err = wrap_pi(math.atan2(ae + self.wind[1], an + self.wind[0]) - math.atan2(g.ve_mps, g.vn_mps))
        self.course_res += (err - self.course_res) * min(1.0, dt_fix / cfg.heading_course_tau_s)

    def _verdict(self) -> str:
        r_rate, r_grav, r_head = self.ratios()
        peaks = self.peaks
        if r_rate > peaks["rate"]:
            peaks["rate"] = r_rate
        if r_grav > peaks["gravity"]:
            peaks["gravity"] = r_grav
        if r_head > peaks["heading"]:
            peaks["heading"] = r_head
        if r_rate <= 1.0 and r_grav <= 1.0 and r_head <= 1.0:
            return ""
        cfg = self._cfg
        if r_rate > 1.0:
            rate = max(self.rate_f, key=abs)
            axis = ("roll", "pitch", "yaw")[self.rate_f.index(rate)]
            return (
                f"{axis} {math.degrees(rate):+.1f} deg of attitude change the gyros do not explain"
                f" (limit {math.degrees(cfg.attitude_rate_limit_rad):.1f})"
            )
        if r_grav > 1.0:
            grav = max(self.grav, key=abs)
            axis = ("roll", "pitch")[self.grav.index(grav)]
            return (
                f"{axis} {math.degrees(grav):+.1f} deg off the gravity direction in steady flight"
                f" (limit {math.degrees(cfg.attitude_gravity_limit_rad):.1f})"
            )
        return (
            f"heading {math.degrees(self.course_res):+.1f} deg off the GPS course"
            f" (limit {math.degrees(cfg.heading_course_limit_rad):.1f})"
        )

    def agrees(self) -> bool:
        """Every residual within half its limit: the source can be trusted again."""
        return max(self.ratios()) < 0.5

    def ratios(self) -> tuple[float, float, float]:
        """Each check's |residual| / limit now (rate, gravity, heading)."""
        cfg = self._cfg
        a, b, c = self.rate_f
        ga, gb = self.grav
        return (
            max(abs(a), abs(b), abs(c)) / cfg.attitude_rate_limit_rad,
            max(abs(ga), abs(gb)) / cfg.attitude_gravity_limit_rad,
            abs(self.course_res) / cfg.heading_course_limit_rad,
        )

