"""Open-loop replay: the JSBSim model driven by a record's recorded servo/throttle commands (docs/flights.md §5).

The model (`engine.plant.Plant`, the same aircraft a run flies) starts from the record's initial state and
gets, at each record row, the commands the channel map names (source column * scale + offset); no flight
computer closes the loop. How far its response departs from the recorded response over time is the
model's open-loop error. For a run, the initial state is its mission's launch and the reference is its true
state: a fault-free run replayed through its own `cmd_` columns must come back at numerical noise.
For a flight, the initial state is its first row (GPS position/altitude, AHRS attitude, airspeed from the
pitot; wind unknown, taken as calm) and the reference is its observables.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Annotated

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from sim_worker.engine.plant import Plant
from sim_worker.flights.compare import ChannelMetrics, channel_metrics
from sim_worker.flights.record import FlightImportError
from sim_worker.model.fdm import initialize
from sim_worker.specs.common import SERVO_CHANNELS
from sim_worker.specs.mission import MissionSpec
from sim_worker.specs.variant import AircraftScales
from sim_worker.units import RAD_TO_DEG, isa_density_kgpm3

# model response (truth names) -> the observable a flight log records it as
RESPONSE_OF: dict[str, str] = {
    "roll_rad": "imu_roll_rad",
    "pitch_rad": "imu_pitch_rad",
    "yaw_rad": "imu_yaw_rad",
    "p_radps": "imu_p_radps",
    "q_radps": "imu_q_radps",
    "r_radps": "imu_r_radps",
    "alt_m": "gps_alt_m",
    "vn_mps": "gps_vn_mps",
    "ve_mps": "gps_ve_mps",
    "vd_mps": "gps_vd_mps",
    "airspeed_mps": "fc_airspeed_mps",
}
CHECKPOINTS_S = (1.0, 2.0, 5.0, 10.0, 20.0, 60.0)


class ControlSource(BaseModel):
    """Where one control's input comes from in the record."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    source: Annotated[str, Field(min_length=1, max_length=200)]
    scale: Annotated[float, Field(ge=-100.0, le=100.0)] = 1.0
    offset: Annotated[float, Field(ge=-100.0, le=100.0)] = 0.0


def _default(ch: str) -> ControlSource:
    return ControlSource(source=f"cmd_{ch}" + ("_norm" if ch == "throttle" else "_rad"))


class ReplayChannelMap(BaseModel):
    """Which recorded channel drives which control of the model (rad for surfaces, 0..1 for throttle)."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    front_left_aileron: ControlSource = Field(default_factory=lambda: _default("front_left_aileron"))
    front_right_aileron: ControlSource = Field(default_factory=lambda: _default("front_right_aileron"))
    left_ruddervator: ControlSource = Field(default_factory=lambda: _default("left_ruddervator"))
    right_ruddervator: ControlSource = Field(default_factory=lambda: _default("right_ruddervator"))
    throttle: ControlSource = Field(default_factory=lambda: _default("throttle"))

    def controls(self) -> list[ControlSource]:
        """In the plant's command order."""
        return [getattr(self, ch.value) for ch in SERVO_CHANNELS]


def load_channel_map(path: Path | None) -> ReplayChannelMap:
    """A channel-map file (YAML/JSON) or the default (the record's cmd_ columns as they are)."""
    if path is None:
        return ReplayChannelMap()
    if not Path(path).is_file():
        raise FlightImportError(f"channel map {path}: no such file")
    text = Path(path).read_text(encoding="utf-8", errors="replace")[: 1 << 20]
    try:
        data = json.loads(text) if Path(path).suffix.lower() == ".json" else yaml.safe_load(text)
        return ReplayChannelMap.model_validate(data or {})
    except ValidationError as exc:
        e = exc.errors()[0]
        raise FlightImportError(f"channel map {path}: {'.'.join(map(str, e['loc']))}: {e['msg']}") from exc
    except (ValueError, yaml.YAMLError) as exc:
        raise FlightImportError(f"channel map {path}: not YAML/JSON") from exc


class ReplayResult(BaseModel):
    """The model's departure from the record."""

    model_config = ConfigDict(extra="forbid")
    reference: str  # "truth" (a run) or "observables" (a flight)
    duration_s: float
    metrics: list[ChannelMetrics]
    error_at_s: dict[str, dict[str, float]]  # channel -> {"1.0": |error| at 1 s, ...}
    max_abs_error: dict[str, float]


def initial_mission(cols: Mapping[str, np.ndarray], base: MissionSpec | None = None) -> tuple[MissionSpec, dict]:
    """A mission whose launch is the record's first row, and the exact initial state for the FDM."""
    base = base or MissionSpec()
    lat = float(cols["gps_lat_deg"][0]) if "gps_lat_deg" in cols else base.launch_lat_deg
    lon = float(cols["gps_lon_deg"][0]) if "gps_lon_deg" in cols else base.launch_lon_deg
    alt = float(cols["gps_alt_m"][0]) if "gps_alt_m" in cols else float(cols["baro_alt_m"][0])
    agl = float(cols["nav_alt_agl_m"][0]) if "nav_alt_agl_m" in cols else base.launch_alt_agl_m
    if "air_diff_pressure_pa" in cols:
        q = max(0.0, float(cols["air_diff_pressure_pa"][0]))
        tas = math.sqrt(2.0 * q / isa_density_kgpm3(alt))
    else:
        tas = float(cols.get("fc_airspeed_mps", np.array([base.launch_speed_mps]))[0])
    state = {
        "lat_deg": lat,
        "lon_deg": lon,
        "alt_msl_m": alt,
        "ground_elev_m": alt - agl,
        "heading_rad": float(cols["imu_yaw_rad"][0]),
        "airspeed_mps": tas,
        "pitch_rad": float(cols["imu_pitch_rad"][0]),
        "roll_rad": float(cols["imu_roll_rad"][0]),
    }
    mission = base.model_copy(
        update={
            "launch_lat_deg": lat,
            "launch_lon_deg": lon,
            "ground_elev_m": min(5000.0, max(-400.0, alt - agl)),
            "launch_heading_deg": (state["heading_rad"] * RAD_TO_DEG) % 360.0,
            "launch_speed_mps": min(60.0, max(15.0, tas)),
            "launch_pitch_deg": min(45.0, max(0.0, state["pitch_rad"] * RAD_TO_DEG)),
            "turbulence": "none",
            "gusts": [],
            "wind_north_mps": 0.0,
            "wind_east_mps": 0.0,
        }
    )
    return mission, state


def fly_open_loop(
    cols: Mapping[str, np.ndarray],
    *,
    mission: MissionSpec,
    aircraft: str = "coyote",
    fdm_rate_hz: float = 150.0,
    seed: int = 0,
    channel_map: ReplayChannelMap | None = None,
    initial_state: dict | None = None,
    scales: AircraftScales | None = None,
) -> dict[str, np.ndarray]:
    """The model's true state at each record row, driven open loop by the mapped command channels."""
    cm = channel_map or ReplayChannelMap()
    missing = [c.source for c in cm.controls() if c.source not in cols]
    if missing:
        raise FlightImportError(f"record lacks the channels the channel map names: {', '.join(missing)}")
    t = np.asarray(cols["t_s"], dtype=np.float64)
    if t.size < 2:
        raise FlightImportError("record too short to replay")
    inputs = np.stack([np.asarray(cols[c.source], dtype=np.float64) * c.scale + c.offset for c in cm.controls()], 1)
    plant = Plant(aircraft=aircraft, mission=mission, fdm_rate_hz=fdm_rate_hz, seed=seed, scales=scales)
    if initial_state is not None:
        initialize(plant.fdm, **initial_state)
    names = list(RESPONSE_OF)
    out = np.full((t.size, len(names)), np.nan)
    tr = plant.truth
    step_s = 1.0 / fdm_rate_hz
    steps = 0
    try:
        for i in range(t.size):
            t_rel = float(t[i] - t[0])
            plant.read_truth(t_rel)
            out[i] = (tr.roll_rad, tr.pitch_rad, tr.yaw_rad, tr.p_radps, tr.q_radps, tr.r_radps, tr.alt_msl_m,
                      tr.vn_mps, tr.ve_mps, tr.vd_mps, tr.airspeed_mps)  # fmt: skip
            if tr.alt_agl_m <= 0.0 and t_rel > 1.0:
                break  # the model hit the ground: the rest of the record is not replayed
            plant.write_commands([float(x) for x in inputs[i]])
            if i + 1 < t.size:
                target = round((float(t[i + 1] - t[0])) / step_s)
                while steps < target:
                    plant.step()
                    steps += 1
    finally:
        plant.close()
    res = {n: out[:, j] for j, n in enumerate(names)}
    res["t_s"] = t
    res["yaw_rad"] = np.mod(res["yaw_rad"], 2.0 * math.pi)
    return res


def departure(
    model: Mapping[str, np.ndarray], reference: Mapping[str, np.ndarray], *, pairs: Mapping[str, str], label: str
) -> ReplayResult:
    """Error curves of the model against the reference (pairs: model name -> reference name) and metrics."""
    t = np.asarray(model["t_s"]) - float(model["t_s"][0])
    metrics, at, peak = [], {}, {}
    for m_name, r_name in pairs.items():
        if m_name not in model or r_name not in reference:
            continue
        x = np.asarray(reference[r_name], dtype=np.float64)
        y = np.asarray(model[m_name], dtype=np.float64)
        ok = np.isfinite(y)
        if not np.any(ok):
            continue
        e = y - x
        if m_name == "yaw_rad":
            e = np.remainder(e + math.pi, 2 * math.pi) - math.pi
            y = x + e
        metrics.append(channel_metrics(r_name, x[ok], y[ok]))
        peak[r_name] = float(np.nanmax(np.abs(e)))
        at[r_name] = {f"{c:g}": float(abs(np.interp(c, t[ok], e[ok]))) for c in CHECKPOINTS_S if c <= t[ok][-1]}
    return ReplayResult(reference=label, duration_s=float(t[-1]), metrics=metrics, error_at_s=at, max_abs_error=peak)


def replay_run(
    cols: Mapping[str, np.ndarray],
    *,
    mission: MissionSpec,
    aircraft: str = "coyote",
    fdm_rate_hz: float = 150.0,
    seed: int = 0,
    channel_map: ReplayChannelMap | None = None,
) -> tuple[ReplayResult, dict[str, np.ndarray]]:
    """Replay a simulated run from its mission's launch; the reference is its true state."""
    model = fly_open_loop(
        cols, mission=mission, aircraft=aircraft, fdm_rate_hz=fdm_rate_hz, seed=seed, channel_map=channel_map
    )
    truth = {n: np.asarray(cols[n]) for n in RESPONSE_OF if n in cols}
    truth["alt_m"] = np.asarray(cols["alt_m"])
    return departure(model, truth, pairs={n: n for n in RESPONSE_OF}, label="truth"), model


def replay_flight(
    cols: Mapping[str, np.ndarray],
    *,
    aircraft: str = "coyote",
    fdm_rate_hz: float = 150.0,
    channel_map: ReplayChannelMap | None = None,
) -> tuple[ReplayResult, dict[str, np.ndarray]]:
    """Replay a flight from its first row; the reference is its observables."""
    mission, state = initial_mission(cols)
    model = fly_open_loop(
        cols, mission=mission, aircraft=aircraft, fdm_rate_hz=fdm_rate_hz, channel_map=channel_map, initial_state=state
    )
    return departure(model, cols, pairs=RESPONSE_OF, label="observables"), model
