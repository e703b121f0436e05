"""The simulated aircraft as the run engine sees it: JSBSim with cached property nodes.

Reads the true state into a `Truth` in place, writes servo commands, steps. Nothing here allocates per
step; every JSBSim property is looked up once.
"""


import math

import numpy as np

from sim_worker.model.fdm import initialize, open_exec, set_turbulence, start_gust
from sim_worker.sensors.truth import Truth
from sim_worker.specs.mission import MissionSpec
from sim_worker.specs.variant import AircraftScales
from sim_worker.units import DEG_TO_RAD, FT_TO_M, PSF_TO_PA, RANKINE_TO_KELVIN, metres_per_degree

_CMD_PROPS = (
    "fcs/front-left-aileron-cmd-rad",
    "fcs/front-right-aileron-cmd-rad",
    "fcs/left-ruddervator-cmd-rad",
    "fcs/right-ruddervator-cmd-rad",
    "fcs/throttle-cmd-norm",
)
_POS_PROPS = (
    "fcs/front-left-aileron-pos-rad",
    "fcs/front-right-aileron-pos-rad",
    "fcs/left-ruddervator-pos-rad",
    "fcs/right-ruddervator-pos-rad",
    "fcs/throttle-pos-norm",
)


TURBULENCE_TAG = 0x7A5B  # separates the turbulence stream from the sensor-noise streams of the same seed


def turbulence_seed(seed: int) -> int:
    """The seed of JSBSim's turbulence generator for a run seed."""
    return int(np.random.SeedSequence([seed, TURBULENCE_TAG]).generate_state(1, dtype=np.uint32)[0])


class Plant:
    """JSBSim aircraft + atmosphere, launched as the mission says."""

    def __init__(
        self,
        *,
        aircraft: str,
        mission: MissionSpec,
        fdm_rate_hz: float,
        seed: int = 0,
        scales: AircraftScales | None = None,
    ) -> None:
        self.mission = mission
        self.fdm = fdm = open_exec(aircraft=aircraft, rate_hz=fdm_rate_hz)
        # a variant's coefficient scales, before the initial conditions (only those != 1.0 are written)
        for prop, value in (scales.property_values() if scales is not None else {}).items():
            if fdm.get_property_manager().get_node(prop, False) is None:
                raise KeyError(f"aircraft {aircraft!r} has no scale property {prop!r}")
            fdm[prop] = value
        launch_alt = mission.ground_elev_m + mission.launch_alt_agl_m
        pitch = mission.launch_pitch_deg * DEG_TO_RAD
        initialize(
            fdm,
            lat_deg=mission.launch_lat_deg,
            lon_deg=mission.launch_lon_deg,
            alt_msl_m=launch_alt,
            ground_elev_m=mission.ground_elev_m,
            heading_rad=mission.launch_heading_deg * DEG_TO_RAD,
            airspeed_mps=mission.launch_speed_mps,
            pitch_rad=pitch,
            alpha_rad=0.0,
            wind_north_mps=mission.wind_north_mps,
            wind_east_mps=mission.wind_east_mps,
        )
        set_turbulence(fdm, level=mission.turbulence, seed=turbulence_seed(seed))
        self._gusts = sorted(mission.gusts, key=lambda g: g.start_s)
        self.next_gust_s = self._gusts[0].start_s if self._gusts else math.inf
        pm = fdm.get_property_manager()

        def node(path: str):  # type: ignore[no-untyped-def]
            n = pm.get_node(path, False)
            if n is None:
                raise KeyError(f"JSBSim property {path!r} not found in aircraft {aircraft!r}")
            return n

        self._cmd = [node(p) for p in _CMD_PROPS]
        self._pos = [node(p).get_double_value for p in _POS_PROPS]
        self._cmd_set = [n.set_double_value for n in self._cmd]
        g = [
            node(p).get_double_value
            for p in (
                "position/lat-geod-deg",
                "position/long-gc-deg",
                "position/h-sl-meters",
                "position/h-agl-ft",
                "velocities/v-north-fps",
                "velocities/v-east-fps",
                "velocities/v-down-fps",
                "attitude/phi-rad",
                "attitude/theta-rad",
                "attitude/psi-rad",
                "velocities/p-rad_sec",
                "velocities/q-rad_sec",
                "velocities/r-rad_sec",
                "accelerations/a-pilot-x-ft_sec2",
                "accelerations/a-pilot-y-ft_sec2",
                "accelerations/a-pilot-z-ft_sec2",
                "velocities/vtrue-fps",
                "atmosphere/P-psf",
                "aero/qbar-psf",
                "atmosphere/T-R",
                "aero/alpha-rad",
                "aero/beta-rad",
            )
        ]
        (
            self._lat,
            self._lon,
            self._hsl,
            self._hagl,
            self._vn,
            self._ve,
            self._vd,
            self._phi,
            self._theta,
            self._psi,
            self._p,
            self._q,
            self._r,
            self._ax,
            self._ay,
            self._az,
            self._vt,
            self._pres,
            self._qbar,
            self._temp,
            self._alpha,
            self._beta,
        ) = g
        soc = pm.get_node("systems/battery/soc-norm", False)
        self._soc = soc.get_double_value if soc is not None else (lambda: 1.0)
        self._run = fdm.run
        self.truth = Truth()
        self.lat0_deg = mission.launch_lat_deg
        self.lon0_deg = mission.launch_lon_deg
        self._m_per_deg_lat, self._m_per_deg_lon = metres_per_degree(lat0_deg=self.lat0_deg)

    def start_due_gusts(self, t_s: float) -> None:
        """Start the gusts whose time has come (the engine calls this once `t_s >= next_gust_s`)."""
        while self._gusts and self._gusts[0].start_s <= t_s:
            g = self._gusts.pop(0)
            start_gust(
                self.fdm,
                rise_s=g.rise_s,
                hold_s=g.hold_s,
                decay_s=g.decay_s,
                north_mps=g.north_mps,
                east_mps=g.east_mps,
                down_mps=g.down_mps,
            )
        self.next_gust_s = self._gusts[0].start_s if self._gusts else math.inf

    def read_truth(self, t_s: float) -> None:
        """Refresh `self.truth` from the FDM."""
        tr = self.truth
        tr.t_s = t_s
        tr.lat_deg = lat = self._lat()
        tr.lon_deg = lon = self._lon()
        # units.ned_from_geodetic with its factors computed once: this runs every tick
        tr.north_m = (lat - self.lat0_deg) * self._m_per_deg_lat
        tr.east_m = (lon - self.lon0_deg) * self._m_per_deg_lon
        tr.alt_msl_m = self._hsl()
        tr.alt_agl_m = self._hagl() * FT_TO_M
        tr.vn_mps = self._vn() * FT_TO_M
        tr.ve_mps = self._ve() * FT_TO_M
        tr.vd_mps = self._vd() * FT_TO_M
        tr.roll_rad = self._phi()
        tr.pitch_rad = self._theta()
        tr.yaw_rad = self._psi()
        tr.p_radps = self._p()
        tr.q_radps = self._q()
        tr.r_radps = self._r()
        tr.ax_mps2 = self._ax() * FT_TO_M
        tr.ay_mps2 = self._ay() * FT_TO_M
        tr.az_mps2 = self._az() * FT_TO_M
        tr.airspeed_mps = self._vt() * FT_TO_M
        tr.pressure_pa = self._pres() * PSF_TO_PA
        tr.qbar_pa = self._qbar() * PSF_TO_PA
        tr.temperature_k = self._temp() * RANKINE_TO_KELVIN

    @property
    def alpha_rad(self) -> float:
        """Angle of attack."""
        return float(self._alpha())

    @property
    def beta_rad(self) -> float:
        """Sideslip angle."""
        return float(self._beta())

    @property
    def battery_soc(self) -> float:
        """Battery state of charge, 0..1."""
        return float(self._soc())

    def read_positions(self, out: list[float]) -> None:
        """Actual servo positions (rad; throttle 0..1) into `out`."""
        p = self._pos
        out[0], out[1], out[2], out[3], out[4] = p[0](), p[1](), p[2](), p[3](), p[4]()

    def write_commands(self, commands: list[float]) -> None:
        """Servo inputs (after fault injection)."""
        s = self._cmd_set
        s[0](commands[0])
        s[1](commands[1])
        s[2](commands[2])
        s[3](commands[3])
        s[4](commands[4])

    def step(self) -> None:
        """Advance the FDM one step."""
        self._run()

    def close(self) -> None:
        """Release the FDM."""
        self.fdm = None  # type: ignore[assignment]
