"""Air data: pitot differential pressure (airspeed), barometer (static pressure, ISA altitude, temp)."""

import numpy as np
from scipy.constants import zero_Celsius

from sim_worker.fcc.packets import SensorPacket
from sim_worker.sensors.config import SensorConfig
from sim_worker.sensors.noise import white
from sim_worker.sensors.truth import Truth
from sim_worker.units import PA_TO_HPA, alt_m_from_pressure_pa


class AirspeedModel:
    """Pitot: differential pressure = dynamic pressure + noise, reported in hPa."""

    def __init__(self, *, config: SensorConfig, rng: np.random.Generator, n: int) -> None:
        self.dp: list[float] = white(rng, n, config.diff_pressure_noise_pa).tolist()

    def sample(self, truth: Truth, k: int, out: SensorPacket, clean: SensorPacket) -> None:
        """Write sample k of the differential pressure into both packets."""
        out.diff_pressure_hpa = clean.diff_pressure_hpa = (truth.qbar_pa + self.dp[k]) * PA_TO_HPA


class BaroModel:
    """Barometer: static pressure + noise, ISA pressure altitude of that pressure, temperature + noise."""

    def __init__(self, *, config: SensorConfig, rng: np.random.Generator, n: int) -> None:
        self.p: list[float] = white(rng, n, config.baro_noise_pa).tolist()
        self.temp: list[float] = white(rng, n, config.temperature_noise_k).tolist()

    def sample(self, truth: Truth, k: int, out: SensorPacket, clean: SensorPacket) -> None:
        """Write sample k of abs pressure, pressure altitude and temperature into both packets."""
        p = truth.pressure_pa + self.p[k]
        out.abs_pressure_hpa = clean.abs_pressure_hpa = p * PA_TO_HPA
        out.pressure_alt_m = clean.pressure_alt_m = alt_m_from_pressure_pa(p)
        out.temperature_c = clean.temperature_c = truth.temperature_k - zero_Celsius + self.temp[k]
