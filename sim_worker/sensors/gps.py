"""GNSS receiver model: accuracy from the satellite count (DOP), correlated position error, fix quality.

eph = UERE * HDOP(n), HDOP(n) = a + b / (n - 3) (calibrated: 15 sats -> 0.9, 12 -> 1.17, 7 -> 2.5, 4 -> 9.7),
epv = eph * VDOP/HDOP. The position error is a unit Gauss-Markov process (correlation time ~1 min) per
axis scaled by the current DOP, so it wanders like real plain GNSS and grows when satellites are lost.
n < min_sats_fix: no fix (fix_type 1); n < min_sats_3d: 2D fix (altitude held, epv unknown); else 3D.
"""

import math

import numpy as np

from sim_worker.fcc.packets import GpsPacket
from sim_worker.sensors.config import SensorConfig
from sim_worker.sensors.noise import gauss_markov, telegraph
from sim_worker.units import DEG_TO_RAD, EARTH_RADIUS_M, RAD_TO_DEG

TWO_PI = 2.0 * math.pi
UNKNOWN_ERR_M = 99.99  # eph/epv reported when unknown
FIX_NONE, FIX_2D, FIX_3D = 1, 2, 3
INV_SQRT2 = 1.0 / math.sqrt(2.0)
MAX_SATS = 64


def hdop(config: SensorConfig, n: int) -> float:
    """Horizontal dilution of precision for n satellites (inf when no position can be solved)."""
    if n <= 3:
        return math.inf
    return config.gps_hdop_a + config.gps_hdop_b / (n - 3)


class GpsModel:
    """Receiver with pre-generated noise for n fixes; `fill` writes one fix into a packet."""

    def __init__(
        self, *, config: SensorConfig, rng: np.random.Generator, n: int, rate_hz: float, lat0_deg: float
    ) -> None:
        c = config
        dt = 1.0 / rate_hz
        tau = c.gps_error_tau_s
        self.en: list[float] = gauss_markov(rng, n, dt_s=dt, tau_s=tau).tolist()
        self.ee: list[float] = gauss_markov(rng, n, dt_s=dt, tau_s=tau).tolist()
        self.ed: list[float] = gauss_markov(rng, n, dt_s=dt, tau_s=tau).tolist()
        self.wn: list[float] = rng.standard_normal(n).tolist()
        self.we: list[float] = rng.standard_normal(n).tolist()
        self.wd: list[float] = rng.standard_normal(n).tolist()
        wander = telegraph(rng, n, dt_s=dt, dwell_s=c.gps_satellites_dwell_s, spread=c.gps_satellites_wander)
        self.sats: list[int] = [max(0, c.gps_satellites + w) for w in wander]
        self.deg_per_m_lat = RAD_TO_DEG / EARTH_RADIUS_M
        self.deg_per_m_lon = RAD_TO_DEG / (EARTH_RADIUS_M * math.cos(lat0_deg * DEG_TO_RAD))
        # per satellite count: (fix_type, eph, epv, per-axis horizontal sigma, vertical sigma, velocity sigma)
        self.table: list[tuple[int, float, float, float, float, float]] = []
        for k in range(MAX_SATS + 1):
            h = hdop(c, k)
            if k < c.gps_min_sats_fix or not math.isfinite(h):
                self.table.append((FIX_NONE, UNKNOWN_ERR_M, UNKNOWN_ERR_M, 0.0, 0.0, 0.0))
                continue
            eph = c.gps_uere_m * h
            epv = eph * c.gps_vdop_ratio
            fix = FIX_3D if k >= c.gps_min_sats_3d else FIX_2D
            self.table.append(
                (
                    fix,
                    eph,
                    epv if fix == FIX_3D else UNKNOWN_ERR_M,
                    eph * INV_SQRT2,
                    epv,
                    c.gps_vel_uere_mps * h,
                )
            )

    def fill(self, p: GpsPacket, snap: list[float], m: int, n_sats: int, t_fix_s: float) -> None:
        """Write fix m of the state `snap` (lat, lon, alt, vn, ve, vd) seen with n_sats satellites."""
        fix, eph, epv, sh, sv, sw = self.table[n_sats if n_sats < MAX_SATS else MAX_SATS]
        p.time_s = t_fix_s
        p.updated = True
        p.satellites_visible = n_sats
        p.fix_type = fix
        p.eph_m = eph
        p.epv_m = epv
        if fix == FIX_NONE:
            p.lat_deg = p.lon_deg = p.alt_m = 0.0
            p.vel_mps = p.vn_mps = p.ve_mps = p.vd_mps = p.cog_rad = 0.0
            return
        p.lat_deg = snap[0] + sh * self.en[m] * self.deg_per_m_lat
        p.lon_deg = snap[1] + sh * self.ee[m] * self.deg_per_m_lon
        if fix == FIX_3D:
            p.alt_m = snap[2] + sv * self.ed[m]
        vn = snap[3] + sw * self.wn[m]
        ve = snap[4] + sw * self.we[m]
        p.vn_mps = vn
        p.ve_mps = ve
        p.vd_mps = snap[5] + sw * self.wd[m]
        p.vel_mps = math.hypot(vn, ve)
        p.cog_rad = math.atan2(ve, vn) % TWO_PI


def copy_gps(src: GpsPacket, dst: GpsPacket) -> None:
    """Copy every field of a GPS packet."""
    dst.time_s = src.time_s
    dst.fix_type = src.fix_type
    dst.lat_deg = src.lat_deg
    dst.lon_deg = src.lon_deg
    dst.alt_m = src.alt_m
    dst.eph_m = src.eph_m
    dst.epv_m = src.epv_m
    dst.vel_mps = src.vel_mps
    dst.vn_mps = src.vn_mps
    dst.ve_mps = src.ve_mps
    dst.vd_mps = src.vd_mps
    dst.cog_rad = src.cog_rad
    dst.satellites_visible = src.satellites_visible
    dst.updated = src.updated
