"""The column-mapping file: which source column is which observable, in which unit (docs/flights.md §3).

YAML or JSON. For CSV/Parquet it is required (`time` and `columns`); for the binary logs it is optional and
only says how servo PWM outputs map to surfaces (`servos`, a `hil.channels.ChannelMap`). A value becomes
SI as `convert(raw * scale + offset, unit -> the observable's unit)`.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Annotated, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from sim_worker.diagnosis.observables import OBSERVABLE_BY_NAME
from sim_worker.flights.raw import FlightImportError
from sim_worker.hil.channels import ChannelMap
from sim_worker.units import G0_MPS2, KT_TO_MPS

# unit -> (family, factor to the family's base)
UNITS: dict[str, tuple[str, float]] = {
    "rad": ("angle", 1.0),
    "deg": ("angle", math.pi / 180.0),
    "cdeg": ("angle", math.pi / 18000.0),
    "degE7": ("angle", math.pi / 180.0 * 1e-7),
    "rad/s": ("rate", 1.0),
    "deg/s": ("rate", math.pi / 180.0),
    "mrad/s": ("rate", 1e-3),
    "m": ("length", 1.0),
    "cm": ("length", 0.01),
    "mm": ("length", 0.001),
    "ft": ("length", 0.3048),
    "km": ("length", 1000.0),
    "m/s": ("speed", 1.0),
    "cm/s": ("speed", 0.01),
    "km/h": ("speed", 1.0 / 3.6),
    "kt": ("speed", KT_TO_MPS),
    "ft/s": ("speed", 0.3048),
    "m/s^2": ("accel", 1.0),
    "g": ("accel", G0_MPS2),
    "mg": ("accel", G0_MPS2 * 1e-3),
    "Pa": ("pressure", 1.0),
    "hPa": ("pressure", 100.0),
    "mbar": ("pressure", 100.0),
    "kPa": ("pressure", 1000.0),
    "gauss": ("field", 1.0),
    "mgauss": ("field", 1e-3),
    "T": ("field", 1e4),
    "uT": ("field", 1e-2),
    "nT": ("field", 1e-5),
    "1": ("ratio", 1.0),
    "%": ("ratio", 0.01),
    "code": ("code", 1.0),
    "count": ("count", 1.0),
    "s": ("time", 1.0),
    "ms": ("time", 1e-3),
    "us": ("time", 1e-6),
}
_UNIT_OF_OBSERVABLE = {"m/s^2": "m/s^2"}  # the observables' own unit strings are keys of UNITS
Unit = Annotated[str, Field(min_length=1, max_length=16)]
Name = Annotated[str, Field(min_length=1, max_length=200)]


def unit_factor(src: str, dst: str) -> float:
    """Multiply a value in `src` by this to get it in `dst` (same family only)."""
    fs, ks = UNITS[src]
    fd, kd = UNITS[dst]
    if fs != fd:
        raise ValueError(f"unit {src!r} is a {fs}, the observable wants {dst!r} (a {fd})")
    return ks / kd


class ColumnMap(BaseModel):
    """One source column -> one observable."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    source: Name
    observable: Name
    unit: Unit | None = None  # default: the observable's own unit
    scale: Annotated[float, Field(ge=-1e9, le=1e9)] = 1.0
    offset: Annotated[float, Field(ge=-1e9, le=1e9)] = 0.0

    @field_validator("observable")
    @classmethod
    def _known(cls, v: str) -> str:
        if v not in OBSERVABLE_BY_NAME or v == "t_s":
            raise ValueError(f"{v!r} is not an observable (see docs/flights.md for the names)")
        return v

    @model_validator(mode="after")
    def _unit_fits(self) -> ColumnMap:
        if self.unit is not None:
            if self.unit not in UNITS:
                raise ValueError(f"unknown unit {self.unit!r}; known: {', '.join(UNITS)}")
            unit_factor(self.unit, OBSERVABLE_BY_NAME[self.observable].unit)
        return self

    def factor(self) -> float:
        """unit -> the observable's unit."""
        dst = OBSERVABLE_BY_NAME[self.observable].unit
        return 1.0 if self.unit is None else unit_factor(self.unit, dst)


class TimeColumn(BaseModel):
    """The source's time column."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    source: Name
    unit: Literal["s", "ms", "us"] = "s"


class MappingFile(BaseModel):
    """A column-mapping file."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    time: TimeColumn | None = None
    columns: Annotated[list[ColumnMap], Field(max_length=200)] = Field(default_factory=list)
    servos: ChannelMap = Field(default_factory=ChannelMap)

    @model_validator(mode="after")
    def _distinct(self) -> MappingFile:
        seen = [c.observable for c in self.columns]
        dup = sorted({o for o in seen if seen.count(o) > 1})
        if dup:
            raise ValueError(f"observable mapped twice: {', '.join(dup)}")
        return self


def load_mapping(path: Path | None) -> MappingFile:
    """Read and validate a mapping file (the default when None); errors as FlightImportError."""
    if path is None:
        return MappingFile()
    path = Path(path)
    if not path.is_file():
        raise FlightImportError(f"mapping {path}: no such file")
    if path.stat().st_size > 1 << 20:
        raise FlightImportError(f"mapping {path}: larger than 1 MiB")
    text = path.read_text(encoding="utf-8", errors="replace")
    try:
        data = json.loads(text) if path.suffix.lower() == ".json" else yaml.safe_load(text)
    except (ValueError, yaml.YAMLError) as exc:
        raise FlightImportError(f"mapping {path}: not YAML/JSON ({' '.join(str(exc).split())[:200]})") from exc
    try:
        return MappingFile.model_validate(data if data is not None else {})
    except ValidationError as exc:
        e = exc.errors()[0]
        where = ".".join(str(p) for p in e["loc"]) or "(top level)"
        raise FlightImportError(f"mapping {path}: {where}: {e['msg']}") from exc
