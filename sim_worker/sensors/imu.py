"""IMU + AHRS model: gyro and accelerometer (white noise + Gauss-Markov bias instability), AHRS attitude."""

import math

import numpy as np

from sim_worker.fcc.packets import SensorPacket
from sim_worker.sensors.config import SensorConfig
from sim_worker.sensors.noise import gauss_markov, white
from sim_worker.sensors.truth import Truth
from sim_worker.units import DEG_TO_RAD

TWO_PI = 2.0 * math.pi


class ImuModel:
    """Pre-generated noise for n samples at `rate_hz`; `sample` writes both packets (clean and FC)."""

    def __init__(self, *, config: SensorConfig, rng: np.random.Generator, n: int, rate_hz: float) -> None:
        dt = 1.0 / rate_hz
        c = config

        def channel(sigma: float, bias_sigma: float, tau_s: float) -> list[float]:
            x = white(rng, n, sigma) + bias_sigma * gauss_markov(rng, n, dt_s=dt, tau_s=tau_s)
            out: list[float] = x.tolist()
            return out

        g, gb = c.gyro_noise_dps * DEG_TO_RAD, c.gyro_bias_dps * DEG_TO_RAD
        self.gx = channel(g, gb, c.gyro_bias_tau_s)
        self.gy = channel(g, gb, c.gyro_bias_tau_s)
        self.gz = channel(g, gb, c.gyro_bias_tau_s)
        a, ab = c.accel_noise_mps2, c.accel_bias_mps2
        self.ax = channel(a, ab, c.accel_bias_tau_s)
        self.ay = channel(a, ab, c.accel_bias_tau_s)
        self.az = channel(a, ab, c.accel_bias_tau_s)
        att, hdg = c.attitude_noise_deg * DEG_TO_RAD, c.heading_noise_deg * DEG_TO_RAD
        self.roll: list[float] = white(rng, n, att).tolist()
        self.pitch: list[float] = white(rng, n, att).tolist()
        self.yaw: list[float] = white(rng, n, hdg).tolist()

    def sample(self, truth: Truth, k: int, out: SensorPacket, clean: SensorPacket) -> None:
        """Write sample k of gyro, accel and AHRS attitude into both packets."""
        out.xgyro_radps = clean.xgyro_radps = truth.p_radps + self.gx[k]
        out.ygyro_radps = clean.ygyro_radps = truth.q_radps + self.gy[k]
        out.zgyro_radps = clean.zgyro_radps = truth.r_radps + self.gz[k]
        out.xacc_mps2 = clean.xacc_mps2 = truth.ax_mps2 + self.ax[k]
        out.yacc_mps2 = clean.yacc_mps2 = truth.ay_mps2 + self.ay[k]
        out.zacc_mps2 = clean.zacc_mps2 = truth.az_mps2 + self.az[k]
        out.roll_rad = clean.roll_rad = truth.roll_rad + self.roll[k]
        out.pitch_rad = clean.pitch_rad = truth.pitch_rad + self.pitch[k]
        out.yaw_rad = clean.yaw_rad = (truth.yaw_rad + self.yaw[k]) % TWO_PI
