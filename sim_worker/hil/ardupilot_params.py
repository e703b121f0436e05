"""The faults that act through ArduPilot's own sensor simulation: the SIM_* parameter values they call for.

ArduPilot SITL simulates its GPS receiver, barometer and compass itself from the JSON state (position =
truth), so those faults are set in its simulation parameters over MAVLink (names from ArduPilot's
libraries/SITL/SIM_GPS.cpp and SITL.cpp, ArduPlane 4.5 and later; 4.4 and older call the GPS group
SIM_GPS_: `gps_prefix`):

| fault | parameter(s) | value while active |
|---|---|---|
| gps.spoofing | SIM_GPS1_GLTCH_X / _Y | nominal + lat/lon offset (deg) x ramp fraction |
| gps.weak/weaker_signal | SIM_GPS1_NUMSATS, _ACC, _NOISE, _ENABLE | n; eph = UERE x HDOP(n); + epv; 0 < 4 sats |
| gps.interruption | SIM_GPS1_ENABLE, SIM_GPS1_NUMSATS | 0, 0 |
| baro.bias | SIM_BARO_GLITCH | nominal + bias (m) |
| mag.bias | SIM_MAG1_OFS_X/Y/Z | nominal - 1000 x bias (mGauss: ArduPilot subtracts this offset from the field) |

`nominal` is what ArduPilot reported before the run (read over MAVLink); every parameter goes back to it when
its fault ends and at the end of the run (ArduPilot keeps PARAM_SET values across a reboot).
"""

from collections.abc import Iterable

from sim_worker.sensors.config import SensorConfig
from sim_worker.sensors.gps import hdop
from sim_worker.specs.faults import ResolvedFault

GPS_PREFIX = "SIM_GPS1_"
BARO_GLITCH = "SIM_BARO_GLITCH"
MAG_OFS = ("SIM_MAG1_OFS_X", "SIM_MAG1_OFS_Y", "SIM_MAG1_OFS_Z")
GAUSS_TO_MGAUSS = 1000.0
PARAM_FAULTS = frozenset(
    {"gps.spoofing", "gps.weak_signal", "gps.weaker_signal", "gps.interruption", "baro.bias", "mag.bias"}
)


def params_of(fault_id: str, *, gps_prefix: str = GPS_PREFIX) -> tuple[str, ...]:
    """The SIM_* parameters a fault sets (empty for faults that act on the JSON frame or the PWM)."""
    g = gps_prefix
    if fault_id == "gps.spoofing":
        return (f"{g}GLTCH_X", f"{g}GLTCH_Y")
    if fault_id in ("gps.weak_signal", "gps.weaker_signal", "gps.interruption"):
        return (f"{g}NUMSATS", f"{g}ACC", f"{g}NOISE", f"{g}ENABLE")
    if fault_id == "baro.bias":
        return (BARO_GLITCH,)
    if fault_id == "mag.bias":
        return MAG_OFS
    return ()


def desired_params(
    active: Iterable[tuple[ResolvedFault, float]],
    *,
    t_s: float,
    nominal: dict[str, float],
    config: SensorConfig,
    gps_prefix: str = GPS_PREFIX,
) -> dict[str, float]:
    """Every parameter in `nominal` at the value the active faults call for at `t_s` (nominal otherwise)."""
    g = gps_prefix
    out = dict(nominal)
    for f, t0 in active:
        p = f.params
        if f.id == "gps.spoofing":
            ramp = float(p["ramp_s"])
            k = 1.0 if ramp <= 0.0 else min(1.0, max(0.0, (t_s - t0) / ramp))
            if "lat" in f.channels:
                out[f"{g}GLTCH_X"] = nominal[f"{g}GLTCH_X"] + float(p["lat_offset_deg"]) * k
            if "lon" in f.channels:
                out[f"{g}GLTCH_Y"] = nominal[f"{g}GLTCH_Y"] + float(p["lon_offset_deg"]) * k
        elif f.id in ("gps.weak_signal", "gps.weaker_signal"):
            n = int(p["satellites"])
            out[f"{g}NUMSATS"] = float(n)
            if n < config.gps_min_sats_fix:
                out[f"{g}ENABLE"] = 0.0
            else:
                eph = config.gps_uere_m * hdop(config, n)
                out[f"{g}ACC"] = eph
                out[f"{g}NOISE"] = nominal[f"{g}NOISE"] + eph * config.gps_vdop_ratio  # altitude error, m
        elif f.id == "gps.interruption":
            out[f"{g}ENABLE"] = 0.0
            out[f"{g}NUMSATS"] = 0.0
        elif f.id == "baro.bias":
            out[BARO_GLITCH] = nominal[BARO_GLITCH] + float(p["bias_m"])
        elif f.id == "mag.bias":
            for axis, name in zip("xyz", MAG_OFS, strict=True):
                if axis in f.channels:
                    out[name] = nominal[name] - GAUSS_TO_MGAUSS * float(p[f"bias_{axis}"])
    return out
