"""Magnetometer: a fixed earth field (mid-latitude site) rotated into the body frame, plus noise."""

import math

import numpy as np

from sim_worker.fcc.packets import SensorPacket
from sim_worker.sensors.config import SensorConfig
from sim_worker.sensors.noise import white
from sim_worker.sensors.truth import Truth
from sim_worker.units import DEG_TO_RAD


def earth_field_ned(config: SensorConfig) -> tuple[float, float, float]:
    """Earth field in NED (gauss) from total intensity, inclination (down positive) and declination."""
    inc, dec = config.mag_inclination_deg * DEG_TO_RAD, config.mag_declination_deg * DEG_TO_RAD
    h = config.mag_field_gauss * math.cos(inc)
    return h * math.cos(dec), h * math.sin(dec), config.mag_field_gauss * math.sin(inc)


class MagModel:
    """Body-frame field = C_bn(roll, pitch, yaw) * field_ned + noise."""

    def __init__(self, *, config: SensorConfig, rng: np.random.Generator, n: int) -> None:
        self.mn, self.me, self.md = earth_field_ned(config)
        s = config.mag_noise_gauss
        self.nx: list[float] = white(rng, n, s).tolist()
        self.ny: list[float] = white(rng, n, s).tolist()
        self.nz: list[float] = white(rng, n, s).tolist()

    def sample(self, truth: Truth, k: int, out: SensorPacket, clean: SensorPacket) -> None:
        """Write sample k of the body-axis field into both packets."""
        cr, sr = math.cos(truth.roll_rad), math.sin(truth.roll_rad)
        cp, sp = math.cos(truth.pitch_rad), math.sin(truth.pitch_rad)
        cy, sy = math.cos(truth.yaw_rad), math.sin(truth.yaw_rad)
        mn, me, md = self.mn, self.me, self.md
        h1 = cy * mn + sy * me  # field rotated by yaw: along heading
        h2 = -sy * mn + cy * me  # ... to the right
        x = cp * h1 - sp * md
        z1 = sp * h1 + cp * md
        out.xmag_gauss = clean.xmag_gauss = x + self.nx[k]
        out.ymag_gauss = clean.ymag_gauss = cr * h2 + sr * z1 + self.ny[k]
        out.zmag_gauss = clean.zmag_gauss = -sr * h2 + cr * z1 + self.nz[k]
