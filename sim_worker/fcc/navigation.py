"""Navigation: GPS/INS fusion, inertial dead reckoning when GPS is judged invalid, baro altitude.

Position is local NED metres from the launch point. Between GPS fixes (and without them) the velocity is
propagated with the accelerometers rotated by the AHRS attitude: IMU faults and the lack of GPS make it
drift exactly as an inertial solution would.
"""

import math

from sim_worker.fcc.packets import GpsPacket, SensorPacket
from sim_worker.units import G0_MPS2, ned_from_geodetic


class Navigator:
    """State estimate of the flight computer."""

    __slots__ = (
        "alt_agl_m",
        "alt_omega",
        "dt_s",
        "east_m",
        "gps_age_s",
        "ground_pressure_alt_m",
        "lat0_deg",
        "lon0_deg",
        "north_m",
        "pos_gain",
        "use_gps",
        "vd_mps",
        "ve_mps",
        "vel_gain",
        "vn_mps",
        "vz_up_mps",
    )

    def __init__(
        self,
        *,
        lat0_deg: float,
        lon0_deg: float,
        ground_pressure_alt_m: float,
        dt_s: float,
        pos_gain: float,
        vel_gain: float,
        alt_omega_radps: float,
    ) -> None:
        self.lat0_deg = lat0_deg
        self.lon0_deg = lon0_deg
        self.ground_pressure_alt_m = ground_pressure_alt_m
        self.dt_s = dt_s
        self.pos_gain = pos_gain
        self.vel_gain = vel_gain
        self.alt_omega = alt_omega_radps
        self.north_m = 0.0
        self.east_m = 0.0
        self.vn_mps = 0.0
        self.ve_mps = 0.0
        self.vd_mps = 0.0
        self.alt_agl_m = 0.0
        self.vz_up_mps = 0.0
        self.gps_age_s = 1e9
        self.use_gps = True

    def initialize(
        self, *, north_m: float, east_m: float, alt_agl_m: float, vn_mps: float, ve_mps: float, vd_mps: float
    ) -> None:
        """Set the estimate at launch (the tube knows where it is and how it was fired)."""
        self.north_m, self.east_m, self.alt_agl_m = north_m, east_m, alt_agl_m
        self.vn_mps, self.ve_mps, self.vd_mps = vn_mps, ve_mps, vd_mps
        self.vz_up_mps = -vd_mps

    def gps_ned(self, gps: GpsPacket) -> tuple[float, float]:
        """A fix's position in local metres."""
        return ned_from_geodetic(
            lat_deg=gps.lat_deg, lon_deg=gps.lon_deg, lat0_deg=self.lat0_deg, lon0_deg=self.lon0_deg
        )

    def predict(self, s: SensorPacket) -> None:
        """Propagate with the IMU: specific force rotated body -> NED, plus gravity."""
        dt = self.dt_s
        cr, sr = math.cos(s.roll_rad), math.sin(s.roll_rad)
        cp, sp = math.cos(s.pitch_rad), math.sin(s.pitch_rad)
        cy, sy = math.cos(s.yaw_rad), math.sin(s.yaw_rad)
        fx, fy, fz = s.xacc_mps2, s.yacc_mps2, s.zacc_mps2
        an = cp * cy * fx + (sr * sp * cy - cr * sy) * fy + (cr * sp * cy + sr * sy) * fz
        ae = cp * sy * fx + (sr * sp * sy + cr * cy) * fy + (cr * sp * sy - sr * cy) * fz
        ad = -sp * fx + sr * cp * fy + cr * cp * fz + G0_MPS2
        self.north_m += (self.vn_mps + 0.5 * an * dt) * dt
        self.east_m += (self.ve_mps + 0.5 * ae * dt) * dt
        self.vn_mps += an * dt
        self.ve_mps += ae * dt
        self.vd_mps += ad * dt
        # altitude: inertial vertical channel corrected by baro (2nd-order complementary filter)
        baro_agl = s.pressure_alt_m - self.ground_pressure_alt_m
        err = baro_agl - self.alt_agl_m
        w = self.alt_omega
        self.vz_up_mps += (-ad + w * w * err) * dt
        self.alt_agl_m += (self.vz_up_mps + 2.0 * w * err) * dt
        self.gps_age_s += dt

    def correct_gps(self, gps: GpsPacket, *, latency_s: float = 0.0) -> None:
        """Blend a GPS fix judged valid into the horizontal solution."""
        n, e = self.gps_ned(gps)
        # the fix is of a moment `latency_s` ago: bring it forward with its own velocity
        n += gps.vn_mps * latency_s
        e += gps.ve_mps * latency_s
        kp, kv = self.pos_gain, self.vel_gain
        self.north_m += kp * (n - self.north_m)
        self.east_m += kp * (e - self.east_m)
        self.vn_mps += kv * (gps.vn_mps - self.vn_mps)
        self.ve_mps += kv * (gps.ve_mps - self.ve_mps)
        self.vd_mps += kv * (gps.vd_mps - self.vd_mps)
        self.gps_age_s = 0.0

    def innovation_m(self, gps: GpsPacket, *, latency_s: float = 0.0) -> float:
        """Horizontal distance between a fix and the current estimate."""
        n, e = self.gps_ned(gps)
        n += gps.vn_mps * latency_s
        e += gps.ve_mps * latency_s
        return math.hypot(n - self.north_m, e - self.east_m)

