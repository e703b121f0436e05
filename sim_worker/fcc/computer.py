"""The built-in flight computer: modes, guidance through the mission phases, and the control laws.

What it does is docs/domain.md §7; every number of its laws is in `FlightComputerConfig`.

It sees the aircraft only through `SensorPacket` / `GpsPacket` and answers with an `ActuatorCommand`,
exactly what an external flight computer gets and gives over MAVLink HIL.
"""

import math
from dataclasses import dataclass

from sim_worker.fcc.config import FlightComputerConfig
from sim_worker.fcc.control import PI, clamp, mix
from sim_worker.fcc.monitor import AttitudeCrossCheck, ConfirmTimer, ImuMonitor, gps_problem
from sim_worker.fcc.navigation import Navigator
from sim_worker.fcc.packets import ActuatorCommand, GpsPacket, SensorPacket
from sim_worker.specs.common import FlightMode, Phase
from sim_worker.specs.mission import MissionSpec
from sim_worker.specs.results import Detection, Event, EventKind
from sim_worker.units import DEG_TO_RAD, G0_MPS2, HPA_TO_PA, ISA_RHO0_KGPM3, isa_density_kgpm3, wrap_pi


@dataclass(frozen=True, slots=True)
class AirframeTrim:
    """What the flight computer knows of its airframe: trim at the cruise point."""

    pitch_rad: float = 0.03
    elevator_rad: float = 0.0  # symmetric ruddervator, trailing edge down positive
    throttle_norm: float = 0.4


class FlightComputer:
    """Navigation, guidance and control at the flight-computer rate."""

    def __init__(
        self,
        *,
        mission: MissionSpec,
        rate_hz: float,
        trim: AirframeTrim,
        config: FlightComputerConfig | None = None,
        gps_latency_s: float = 0.1,
    ) -> None:
        self.cfg = cfg = config or FlightComputerConfig()
        self.mission = mission
        self.dt_s = 1.0 / rate_hz
        self.trim = trim
        self.gps_latency_s = gps_latency_s
        self.events: list[Event] = []
        self.phase = Phase.launch
        self.mode = FlightMode.nominal
        self._nav_mode = FlightMode.nominal
        self._imu_bad = False  # lost or implausible (confirmed)
        self._imu_suspect = False  # an implausible sample: surfaces held at once, not yet a mode
        self._imu_diverged = False  # the attitude cross-checks disagree (confirmed)
        self._diverged_reason = ""
        self.nav = Navigator(
            lat0_deg=mission.launch_lat_deg,
            lon0_deg=mission.launch_lon_deg,
            ground_pressure_alt_m=mission.ground_elev_m,
            dt_s=self.dt_s,
            pos_gain=cfg.nav_pos_blend_ratio,
            vel_gain=cfg.nav_vel_blend_ratio,
            alt_omega_radps=cfg.alt_omega_radps,
        )
        self.imu_monitor = ImuMonitor(
            dt_s=self.dt_s,
            min_accel_mps2=cfg.imu_min_accel_mps2,
            max_accel_mps2=cfg.imu_max_accel_mps2,
            max_rate_radps=cfg.imu_max_rate_radps,
            jump_rad=cfg.imu_jump_rad,
        )
        self._imu_bad_timer = ConfirmTimer(confirm_s=cfg.imu_confirm_s)
        self._imu_ok_timer = ConfirmTimer(confirm_s=cfg.imu_recover_s)
        self.attitude_check = AttitudeCrossCheck(dt_s=self.dt_s, config=cfg)
        self._diverged_timer = ConfirmTimer(confirm_s=cfg.attitude_confirm_s)
        self._agree_timer = ConfirmTimer(confirm_s=cfg.attitude_recover_s)
        self._gps_bad_timer = ConfirmTimer(confirm_s=cfg.gps_confirm_s)
        self._gps_ok_timer = ConfirmTimer(confirm_s=cfg.gps_recover_s)
        self._gps_reason = ""
        self._gps_good_fix = False
        self._inertial_since_s = 0.0
        self._hold_heading_rad = 0.0
        self._held = (0.0, 0.0, 0.0, 0.0)
        self._last_surfaces = (0.0, 0.0, 0.0, 0.0)
        self._phase_since_s = 0.0
        # loops
        lim = cfg.pitch_loop_limit_rad
        self.pitch_pi = PI(
            kp=cfg.pitch_kp_rad_per_rad, ki=cfg.pitch_ki_per_s, lo=-lim, hi=lim, i_max=cfg.pitch_integrator_limit_rad_s
        )
        lim = cfg.vz_pitch_limit_rad
        self.vz_pi = PI(
            kp=cfg.vz_to_pitch_rad_per_mps, ki=cfg.vz_ki_rad_per_m, lo=-lim, hi=lim, i_max=cfg.vz_integrator_limit_m
        )
        lim = cfg.speed_pitch_limit_rad
        self.speed_pitch_pi = PI(
            kp=cfg.airspeed_to_pitch_rad_per_mps,
            ki=cfg.airspeed_ki_pitch_rad_per_m,
            lo=-lim,
            hi=lim,
            i_max=cfg.speed_pitch_integrator_limit_m,
        )
        lim = cfg.throttle_loop_limit_ratio
        self.throttle_pi = PI(
            kp=cfg.throttle_kp_per_mps, ki=cfg.throttle_ki_per_m, lo=-lim, hi=lim, i_max=cfg.throttle_integrator_limit_m
        )
        # what was commanded (recorded by the engine)
        self.roll_cmd_rad = 0.0
        self.pitch_cmd_rad = 0.0
        self.airspeed_cmd_mps = mission.climb_speed_mps
        self.alt_cmd_agl_m = mission.cruise_alt_agl_m
        self.airspeed_mps = 0.0
        self.target_distance_m = math.hypot(mission.target_north_m, mission.target_east_m)
        self.gps_valid = True
        self.alt_step: tuple[float, float] | None = None  # (time, new altitude): validation step input
        self._tan_glide = math.tan(mission.glide_slope_deg * DEG_TO_RAD)
        self._pitch_slew_per_tick = cfg.pitch_cmd_slew_radps * self.dt_s

    # ------------------------------------------------------------------ set-up
    def initialize(self, *, vn_mps: float, ve_mps: float, vd_mps: float, alt_agl_m: float, t_s: float) -> None:
        """The launcher's knowledge at the moment of launch."""
        self.nav.initialize(north_m=0.0, east_m=0.0, alt_agl_m=alt_agl_m, vn_mps=vn_mps, ve_mps=ve_mps, vd_mps=vd_mps)
        self.pitch_pi.reset()
        self._phase_since_s = t_s
        self._event(t_s, EventKind.phase, self.phase.value, "launch")

    def _event(self, t_s: float, kind: EventKind, name: str, reason: str = "") -> None:
        self.events.append(Event(t_s=round(t_s, 6), kind=kind, name=name, reason=reason))

    def _set_mode(self, t_s: float) -> None:
        new = FlightMode.imu_hold if self._imu_bad or self._imu_diverged else self._nav_mode
        if new is not self.mode:
            reason = self._mode_reason(new)
            self.mode = new
            self._event(t_s, EventKind.mode, new.value, reason)

    def _mode_reason(self, new: FlightMode) -> str:
        if new is FlightMode.imu_hold:
            if not self._imu_bad:
                return f"IMU attitude diverging ({self._diverged_reason}): holding last deflections, speed control kept"
            return "IMU data lost or implausible: holding last deflections, speed control kept"
        if new is FlightMode.inertial:
            return f"GPS judged invalid: {self._gps_reason}; positioning by inertial dead reckoning"
        if new is FlightMode.level_flight:
            return "dead reckoning diverged: level-flight strategy (pitch 3 deg, heading held, throttle 0)"
        return "sensors valid again"

    def _set_phase(self, phase: Phase, t_s: float, reason: str) -> None:
        self.phase = phase
        self._phase_since_s = t_s
        self._event(t_s, EventKind.phase, phase.value, reason)

    # ------------------------------------------------------------------ the tick
    def step(self, s: SensorPacket, g: GpsPacket, cmd: ActuatorCommand) -> None:
        """One flight-computer tick: monitors, navigation, guidance, control."""
        cfg = self.cfg
        t = s.time_s
        dt = self.dt_s
        # air data
        rho = isa_density_kgpm3(s.pressure_alt_m) if s.abs_pressure_hpa > 0 else ISA_RHO0_KGPM3
        q = s.diff_pressure_hpa * HPA_TO_PA
        self.airspeed_mps = airspeed = math.sqrt(2.0 * q / rho) if q > 0.0 else 0.0

        self._monitor_imu(s, g, t, airspeed)
        imu_usable = not (self._imu_bad or self._imu_suspect or self._imu_diverged)

        # navigation: propagate with the IMU when it is usable, else coast on the velocity
        nav = self.nav
        if imu_usable:
            nav.predict(s)
        else:
            nav.north_m += nav.vn_mps * dt
            nav.east_m += nav.ve_mps * dt
            nav.gps_age_s += dt
            nav.alt_agl_m = s.pressure_alt_m - nav.ground_pressure_alt_m

        self._monitor_gps(g, t)
        if self.gps_valid and g.updated and self._gps_good_fix:
            nav.correct_gps(g, latency_s=self.gps_latency_s)
        if self._nav_mode is FlightMode.inertial and t - self._inertial_since_s >= cfg.dr_diverged_s - 1e-9:
            self._nav_mode = FlightMode.level_flight
            self._hold_heading_rad = s.yaw_rad
        self._set_mode(t)

        self._guidance(t)
        self._control(s, cmd, airspeed, t)

    # ------------------------------------------------------------------ monitors
    def _monitor_imu(self, s: SensorPacket, g: GpsPacket, t: float, airspeed: float) -> None:
        """IMU plausibility (a suspicious sample holds the surfaces at once; confirmation makes it a mode)
        and the attitude cross-checks (a confirmed disagreement: the IMU is diverged, surfaces held)."""
        imu_reason = self.imu_monitor.problem(s)
        held_already = self._imu_suspect or self._imu_bad or self._imu_diverged
        if imu_reason:
            self._imu_ok_timer.update(condition=False, t_s=t)
            if not held_already:
                self._held = self._last_surfaces
            self._imu_suspect = True
            if not self._imu_bad and self._imu_bad_timer.update(condition=True, t_s=t):
                self._imu_bad = True
                self._event(t, EventKind.detection, Detection.imu_invalid.value, imu_reason)
        else:
            self._imu_bad_timer.update(condition=False, t_s=t)
            if self._imu_bad:
                if self._imu_ok_timer.update(condition=True, t_s=t):
                    self._imu_bad = False
                    self._imu_suspect = False
                    self._event(t, EventKind.detection, Detection.imu_valid.value, "IMU plausible again")
            else:
                self._imu_suspect = False

        if self._imu_bad:  # a lost IMU is not cross-checked; once it is back, the checks start afresh
            self.attitude_check.reset()
            return
        launched = self.phase is not Phase.launch
        diverging = self.attitude_check.update(
            s, g, airspeed_mps=airspeed, gps_trusted=self.gps_valid, launched=launched
        )
        if self._imu_diverged and imu_reason:
            # the diverged source jumped (e.g. it re-aligned): the cross-checks start afresh, and it is trusted
            # again once they agree for `attitude_recover_s` without a further jump
            self.attitude_check.reset()
            self._agree_timer.update(condition=False, t_s=t)
        elif not self._imu_diverged:
            if self._diverged_timer.update(condition=bool(diverging), t_s=t):
                if not (self._imu_suspect or self._imu_bad):
                    self._held = self._last_surfaces
                self._imu_diverged = True
                self._diverged_reason = diverging
                self._event(t, EventKind.detection, Detection.imu_diverged.value, diverging)
                self._agree_timer.update(condition=False, t_s=t)
        elif self._agree_timer.update(condition=self.attitude_check.agrees(), t_s=t):
            self._imu_diverged = False
            self._diverged_timer.update(condition=False, t_s=t)
            self._event(t, EventKind.detection, Detection.imu_valid.value, "attitude cross-checks agree again")

    def _monitor_gps(self, g: GpsPacket, t: float) -> None:
        """GPS validity (docs/domain.md §7.2): invalid on an implausible jump, too few satellites, a lost fix,
        or no fix for a while, confirmed over `gps_confirm_s`; valid again after `gps_recover_s`."""
        cfg, nav = self.cfg, self.nav
        good_fix: bool | None = None
        if g.updated:
            innov = nav.innovation_m(g, latency_s=self.gps_latency_s)
            reason = gps_problem(
                g,
                innovation_m=innov,
                min_satellites=cfg.gps_min_satellites,
                min_fix_type=cfg.gps_min_fix_type,
                gate_m=cfg.gps_jump_gate_m,
                gate_eph=cfg.gps_jump_gate_eph_ratio,
            )
            if reason:
                self._gps_reason = reason
            good_fix = not reason
        elif nav.gps_age_s > cfg.gps_timeout_s and self.gps_valid:
            self._gps_reason = f"no fix for {nav.gps_age_s:.1f} s"
            good_fix = False
        self._gps_good_fix = bool(good_fix)
        if good_fix is not None:
            self._gps_bad_timer.update(condition=not good_fix, t_s=t)
            self._gps_ok_timer.update(condition=good_fix, t_s=t)
        elif not self.gps_valid:
            self._gps_bad_timer.update(condition=True, t_s=t)
        if self.gps_valid and self._gps_bad_timer.held(t):
            self.gps_valid = False
            self._event(t, EventKind.detection, Detection.gps_invalid.value, self._gps_reason)
            if self._nav_mode is FlightMode.nominal:
                self._nav_mode = FlightMode.inertial
                self._inertial_since_s = t
        elif not self.gps_valid and self._gps_ok_timer.held(t):
            self.gps_valid = True
            self._event(t, EventKind.detection, Detection.gps_valid.value, "GPS plausible again")
            if self._nav_mode is FlightMode.inertial:
                self._nav_mode = FlightMode.nominal

    # ------------------------------------------------------------------ guidance
    def _guidance(self, t: float) -> None:
        m = self.mission
        nav = self.nav
        dn = m.target_north_m - nav.north_m
        de = m.target_east_m - nav.east_m
        self.target_distance_m = dist = math.hypot(dn, de)
        phase = self.phase
        if phase is Phase.launch and t - self._phase_since_s >= m.launch_duration_s:
            self._set_phase(Phase.climb, t, "launch complete")
        elif phase is Phase.climb and nav.alt_agl_m >= m.cruise_alt_agl_m - self.cfg.level_capture_margin_m:
            self._set_phase(Phase.level, t, "cruise altitude reached")
        elif phase is Phase.level and dist <= nav.alt_agl_m / self._tan_glide:
            self._set_phase(Phase.glide, t, "glide slope intercepted")
        elif phase is Phase.glide and nav.alt_agl_m <= m.terminal_alt_agl_m:
            self._set_phase(Phase.terminal, t, "terminal altitude")

    # ------------------------------------------------------------------ control
    def _control(self, s: SensorPacket, cmd: ActuatorCommand, airspeed: float, t: float) -> None:
        cfg, m, nav, dt = self.cfg, self.mission, self.nav, self.dt_s
        trim = self.trim
        cmd.time_s = t
        phase = self.phase
        mode = self.mode
        v = airspeed if airspeed > cfg.turn_min_airspeed_mps else cfg.turn_min_airspeed_mps

        # --- lateral: course to the target (or heading hold in the level-flight strategy)
        if mode is FlightMode.level_flight:
            lim = cfg.level_flight_max_roll_rad
            roll_cmd = clamp(cfg.course_to_roll_rad_per_rad * wrap_pi(self._hold_heading_rad - s.yaw_rad), -lim, lim)
        elif phase is Phase.launch:
            roll_cmd = 0.0
        else:
            gs = math.hypot(nav.vn_mps, nav.ve_mps)
            course = math.atan2(nav.ve_mps, nav.vn_mps) if gs > cfg.course_min_groundspeed_mps else s.yaw_rad
            bearing = math.atan2(m.target_east_m - nav.east_m, m.target_north_m - nav.north_m)
            err = wrap_pi(bearing - course)
            roll_cmd = cfg.course_to_roll_rad_per_rad * err
            lim = cfg.max_roll_rad
            roll_cmd = lim if roll_cmd > lim else -lim if roll_cmd < -lim else roll_cmd

        # --- longitudinal: pitch command and throttle per phase
        throttle = trim.throttle_norm
        if mode is FlightMode.level_flight:
            pitch_cmd = cfg.level_flight_pitch_rad
            throttle = 0.0
            self.airspeed_cmd_mps = 0.0
        elif phase is Phase.launch:
            pitch_cmd = m.launch_pitch_deg * DEG_TO_RAD
            throttle = 1.0
            self.airspeed_cmd_mps = m.climb_speed_mps
        elif phase is Phase.climb:
            self.airspeed_cmd_mps = m.climb_speed_mps
            throttle = 1.0
            # speed by pitch: too fast -> pitch up
            pitch_cmd = cfg.climb_pitch_rad + self.speed_pitch_pi.step(airspeed - m.climb_speed_mps, dt)
            self.alt_cmd_agl_m = m.cruise_alt_agl_m
            self.vz_pi.reset()
        else:
            if phase is Phase.level:
                self.airspeed_cmd_mps = m.cruise_speed_mps
                alt_cmd = m.cruise_alt_agl_m
                if self.alt_step is not None and t >= self.alt_step[0]:
                    alt_cmd = self.alt_step[1]
                self.alt_cmd_agl_m = alt_cmd
                vz_cmd = clamp(cfg.alt_to_vz_per_s * (alt_cmd - nav.alt_agl_m), -cfg.max_sink_mps, cfg.max_climb_mps)
            else:
                # glide and terminal: aim the flight path at the target point on the ground
                self.airspeed_cmd_mps = m.glide_speed_mps
                dist = max(self.target_distance_m, cfg.glide_min_distance_m)
                gs = max(math.hypot(nav.vn_mps, nav.ve_mps), cfg.glide_min_groundspeed_mps)
                self.alt_cmd_agl_m = dist * self._tan_glide
                vz_cmd = -gs * nav.alt_agl_m / dist
                if phase is Phase.glide:
                    vz_cmd += cfg.alt_to_vz_per_s * (self.alt_cmd_agl_m - nav.alt_agl_m)
                vz_cmd = clamp(vz_cmd, -cfg.glide_max_sink_mps, cfg.max_climb_mps)
            pitch_cmd = trim.pitch_rad + self.vz_pi.step(vz_cmd - nav.vz_up_mps, dt)
            throttle = trim.throttle_norm + self.throttle_pi.step(self.airspeed_cmd_mps - airspeed, dt)
        pitch_cmd = clamp(pitch_cmd, cfg.min_pitch_rad, cfg.max_pitch_rad)
        if phase is not Phase.launch:
            slew = self._pitch_slew_per_tick
            prev = self.pitch_cmd_rad
            if pitch_cmd > prev + slew:
                pitch_cmd = prev + slew
            elif pitch_cmd < prev - slew:
                pitch_cmd = prev - slew
        self.roll_cmd_rad, self.pitch_cmd_rad = roll_cmd, pitch_cmd

        # --- inner loops: attitude -> surfaces
        if self._imu_bad or self._imu_suspect or self._imu_diverged:
            # docs/domain.md §7.3: hold the last deflections, keep speed control
            fl, fr, lrv, rrv = self._held
            cmd.front_left_aileron_rad, cmd.front_right_aileron_rad = fl, fr
            cmd.left_ruddervator_rad, cmd.right_ruddervator_rad = lrv, rrv
            hold_speed = self.airspeed_cmd_mps if self.airspeed_cmd_mps > 0.0 else m.cruise_speed_mps
            throttle = trim.throttle_norm + self.throttle_pi.step(hold_speed - airspeed, dt)
        else:
            aileron = cfg.roll_kp_rad_per_rad * (roll_cmd - s.roll_rad) - cfg.roll_kd_s * s.xgyro_radps
            nose_up = self.pitch_pi.step(pitch_cmd - s.pitch_rad, dt) - cfg.pitch_kd_s * s.ygyro_radps
            # coordinated-turn yaw rate removed so the damper fights only the Dutch roll
            r_turn = G0_MPS2 / v * math.sin(s.roll_rad)
            rudder = -cfg.yaw_damper_s * (s.zgyro_radps - r_turn)
            # lift needed in a bank: a little more nose up
            nose_up += cfg.bank_pitch_up_rad * (1.0 / max(math.cos(s.roll_rad), cfg.bank_pitch_up_min_cos) - 1.0)
            mix(cmd, aileron, trim.elevator_rad - nose_up, rudder, cfg.max_surface_rad)
            self._last_surfaces = (
                cmd.front_left_aileron_rad,
                cmd.front_right_aileron_rad,
                cmd.left_ruddervator_rad,
                cmd.right_ruddervator_rad,
            )
        cmd.throttle_norm = clamp(throttle, 0.0, 1.0)
