"""Unit conversions: the one place where non-SI units meet SI.

JSBSim speaks feet, knots and slugs; MAVLink speaks degE7, mm, cm/s, hPa and gauss. Everything inside the
platform is SI with the unit in the name; convert at the edge with these constants.
"""

import math

import numpy as np

from sim_worker import portable

FT_TO_M = 0.3048
M_TO_FT = 1.0 / FT_TO_M
KT_TO_MPS = 1852.0 / 3600.0
MPS_TO_KT = 1.0 / KT_TO_MPS
LBF_TO_N = 4.4482216152605
SLUG_TO_KG = 14.59390294
KG_TO_SLUG = 1.0 / SLUG_TO_KG
KGM2_TO_SLUGFT2 = KG_TO_SLUG * M_TO_FT**2
M2_TO_FT2 = M_TO_FT**2
PSF_TO_PA = 47.880258888889
SLUGFT3_TO_KGM3 = SLUG_TO_KG / FT_TO_M**3
PA_TO_HPA = 0.01
HPA_TO_PA = 100.0
RANKINE_TO_KELVIN = 5.0 / 9.0
DEG_TO_RAD = math.pi / 180.0
RAD_TO_DEG = 180.0 / math.pi
DEGE7 = 1e7
GAUSS_PER_TESLA = 1e4
NT_TO_GAUSS = 1e-5
G0_MPS2 = 9.80665
# MAVLink wire units (HIL_GPS, HIL_STATE_QUATERNION, GLOBAL_POSITION_INT, ...)
M_TO_MM = 1000.0
MM_TO_M = 1.0 / M_TO_MM
M_TO_CM = 100.0
CM_TO_M = 1.0 / M_TO_CM
RAD_TO_CDEG = 18000.0 / math.pi
CDEG_TO_RAD = math.pi / 18000.0
S_TO_US = 1e6
US_TO_S = 1e-6
S_TO_MS = 1e3
MPS2_TO_MG = 1000.0 / G0_MPS2
MG_TO_MPS2 = G0_MPS2 / 1000.0
WATT_TO_HP = 1.0 / 745.69987
HP_TO_WATT = 745.69987

# ISA sea level, used by the barometric model and its inverse.
ISA_P0_PA = 101325.0
ISA_T0_K = 288.15
ISA_LAPSE_KPM = 0.0065
ISA_R = 287.05287
ISA_EXP = G0_MPS2 / (ISA_R * ISA_LAPSE_KPM)
ISA_RHO0_KGPM3 = ISA_P0_PA / (ISA_R * ISA_T0_K)  # sea-level density: the indicated-airspeed convention

# Mean earth radius for the small-area flat-earth conversions of the flight computer.
EARTH_RADIUS_M = 6_371_000.0


def pressure_pa_from_alt_m(alt_m: float) -> float:
    """ISA static pressure at a pressure altitude (troposphere)."""
    return ISA_P0_PA * (1.0 - ISA_LAPSE_KPM * alt_m / ISA_T0_K) ** ISA_EXP


def alt_m_from_pressure_pa(p_pa: float) -> float:
    """ISA pressure altitude from static pressure (troposphere)."""
    if p_pa <= 0.0:
        return float("nan")
    return ISA_T0_K / ISA_LAPSE_KPM * (1.0 - (p_pa / ISA_P0_PA) ** (1.0 / ISA_EXP))


def isa_density_kgpm3(alt_m: float) -> float:
    """ISA air density at a pressure altitude (troposphere)."""
    return ISA_RHO0_KGPM3 * (1.0 - ISA_LAPSE_KPM * alt_m / ISA_T0_K) ** (ISA_EXP - 1.0)


def isa_density_kgpm3_array(alt_m: np.ndarray) -> np.ndarray:
    """`isa_density_kgpm3` of a series, its altitudes clipped to -500 m .. 11 km (the troposphere formula's range)."""
    h = np.clip(alt_m, -500.0, 11000.0)
    return ISA_RHO0_KGPM3 * portable.power(1.0 - ISA_LAPSE_KPM * h / ISA_T0_K, ISA_EXP - 1.0)


def ias_mps_from_diff_pressure(diff_pressure_hpa: float) -> float:
    """Signed indicated airspeed from pitot differential pressure (incompressible, ISA sea-level density)."""
    q = diff_pressure_hpa * HPA_TO_PA
    return math.copysign(math.sqrt(2.0 * abs(q) / ISA_RHO0_KGPM3), q)


def diff_pressure_hpa_from_ias(ias_mps: float) -> float:
    """Inverse of `ias_mps_from_diff_pressure`."""
    return 0.5 * ISA_RHO0_KGPM3 * ias_mps * abs(ias_mps) * PA_TO_HPA


def wrap_pi(angle_rad: float) -> float:
    """Wrap an angle to [-pi, pi)."""
    return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi


def wrap_2pi(angle_rad: float) -> float:
    """Wrap an angle to [0, 2 pi)."""
    return angle_rad % (2.0 * math.pi)


def metres_per_degree(*, lat0_deg: float) -> tuple[float, float]:
    """Metres per degree of latitude and of longitude around `lat0_deg`, flat-earth."""
    m_per_deg_lat = DEG_TO_RAD * EARTH_RADIUS_M
    return m_per_deg_lat, m_per_deg_lat * math.cos(lat0_deg * DEG_TO_RAD)


def ned_from_geodetic(*, lat_deg: float, lon_deg: float, lat0_deg: float, lon0_deg: float) -> tuple[float, float]:
    """North/east offset in metres of a point from a reference, flat-earth (missions span a few km)."""
    k_lat, k_lon = metres_per_degree(lat0_deg=lat0_deg)
    return (lat_deg - lat0_deg) * k_lat, (lon_deg - lon0_deg) * k_lon


def geodetic_from_ned(*, north_m: float, east_m: float, lat0_deg: float, lon0_deg: float) -> tuple[float, float]:
    """Inverse of `ned_from_geodetic`."""
    k_lat, k_lon = metres_per_degree(lat0_deg=lat0_deg)
    return lat0_deg + north_m / k_lat, lon0_deg + east_m / k_lon
