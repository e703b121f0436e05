"""Aircraft variants: named multiplicative scales on the model's coefficients (docs/flights.md §9).

Each scale multiplies one JSBSim property the aircraft XML builds its coefficients from (1.0 = the
documented estimates of docs/aircraft.md; the default model is the all-1.0 variant, bit for bit). A fitted
variant (`sim_worker/flights/fit.py`) is a file naming its base aircraft, its scales, the record it was
fitted from and the 95 % intervals.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from sim_worker.specs.common import SPEC_CONFIG

SERVO_LAG_PER_S = 25.0  # the servos' <lag> (1/tau) in Systems/coyote_servos.xml

# parameter -> (JSBSim property, what the scale multiplies)
PARAMETERS: dict[str, tuple[str, str]] = {
    "lift_slope": ("aero/scale/lift-slope", "CL(alpha) in the lift force (slope and CL0 together)"),
    "pitch_damping": ("aero/scale/pitch-damping", "Cmq, the pitch-rate damping"),
    "elevator_power": ("aero/scale/elevator-power", "Cm_de, the elevator's pitching moment"),
    "aileron_power": ("aero/scale/aileron-power", "Cl_da, the ailerons' rolling moment"),
    "servo_lag": ("fcs/servo-lag-per-s", "the surface servos' lag time constant tau (0.04 s)"),
}
Scale = Annotated[float, Field(ge=0.2, le=5.0)]


class AircraftScales(BaseModel):
    """Multiplicative scales on the named coefficients (1.0 = unchanged)."""

    model_config = SPEC_CONFIG
    lift_slope: Scale = 1.0
    pitch_damping: Scale = 1.0
    elevator_power: Scale = 1.0
    aileron_power: Scale = 1.0
    servo_lag: Scale = 1.0

    def property_values(self) -> dict[str, float]:
        """The JSBSim property values of the scales that differ from 1.0 (the rest stay as the XML has them)."""
        out = {}
        for name, (prop, _) in PARAMETERS.items():
            s = float(getattr(self, name))
            if s != 1.0:
                out[prop] = SERVO_LAG_PER_S / s if name == "servo_lag" else s
        return out


class Interval(BaseModel):
    """A fitted scale's 95 % confidence interval (value +- 1.96 sigma)."""

    model_config = ConfigDict(extra="forbid")
    value: float
    sigma: float
    low: float
    high: float


class AircraftVariant(BaseModel):
    """A named variant of a base aircraft."""

    model_config = SPEC_CONFIG
    variant: Annotated[str, Field(min_length=1, max_length=100, pattern=r"^[A-Za-z0-9_.-]+$")]
    base: Annotated[str, Field(max_length=100)] = "coyote"
    scales: AircraftScales = Field(default_factory=AircraftScales)
    fitted_from: Annotated[str, Field(max_length=200)] | None = None  # sha256 of the record's columns
    intervals: dict[str, Interval] = Field(default_factory=dict, max_length=len(PARAMETERS))


def load_variant(path: Path) -> AircraftVariant:
    """A variant file (YAML/JSON); ValueError with one line naming the field."""
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"variant {path}: no such file")
    text = p.read_text(encoding="utf-8", errors="replace")[: 1 << 20]
    try:
        data = json.loads(text) if p.suffix.lower() == ".json" else yaml.safe_load(text)
        return AircraftVariant.model_validate(data or {})
    except ValidationError as exc:
        e = exc.errors()[0]
        raise ValueError(f"variant {path}: {'.'.join(map(str, e['loc']))}: {e['msg']}") from exc
    except (ValueError, yaml.YAMLError) as exc:
        raise ValueError(f"variant {path}: not YAML/JSON") from exc


def write_variant(variant: AircraftVariant, path: Path) -> None:
    """Write a variant file (JSON if the name ends in .json, else YAML)."""
    data = variant.model_dump(mode="json")
    p = Path(path)
    p.write_text(json.dumps(data, indent=2) if p.suffix.lower() == ".json" else yaml.safe_dump(data, sort_keys=False))
