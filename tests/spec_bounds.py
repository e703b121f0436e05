"""Every number of a campaign spec, found from the models themselves, and the bad values to put there.

Used by the core tests (SpecError naming the field) and the API tests (422 naming the field): a numeric
field added to a spec model is covered without touching the tests.
"""

import types
import typing
from collections.abc import Iterator
from typing import Any

from pydantic import BaseModel

from sim_worker.specs.campaign import CampaignFault, CampaignSpec
from sim_worker.specs.faults import UniformRange

BAD_NUMBERS: dict[str, float] = {"nan": float("nan"), "inf": float("inf"), "-inf": float("-inf"), "huge": 1e308}
BAD_NUMBERS["-huge"] = -1e308

# A valid spec every field path below is set into; a sweep/param of a real catalog parameter.
FAULT_LINE: dict[str, Any] = {"id": "imu.bias"}
BASE: dict[str, Any] = {"name": "bounds", "mission": {"name": "m"}, "faults": [dict(FAULT_LINE)]}
# A valid item of each list of models a path may go through (the bad value then replaces one field of it).
LIST_ITEMS: dict[str, dict[str, Any]] = {"gusts": {"start_s": 10.0}}
# A valid value of each optional model a path may go through (the bad value then replaces one field of it).
MODEL_ITEMS: dict[str, dict[str, Any]] = {"critical": {"param": "bias_x", "lower": 0.0, "upper": 8.0, "tolerance": 1.0}}


def _args(annotation: Any) -> tuple[Any, ...]:
    origin = typing.get_origin(annotation)
    if origin is typing.Annotated:
        return _args(typing.get_args(annotation)[0])
    if origin in (typing.Union, types.UnionType):
        out: tuple[Any, ...] = ()
        for a in typing.get_args(annotation):
            out += _args(a)
        return out
    return (annotation,)


def _numeric(annotation: Any) -> bool:
    return any(a in (float, int) for a in _args(annotation))


def _models(annotation: Any) -> list[type[BaseModel]]:
    return [a for a in _args(annotation) if isinstance(a, type) and issubclass(a, BaseModel)]


def numeric_paths(model: type[BaseModel], prefix: tuple[Any, ...] = ()) -> Iterator[tuple[Any, ...]]:
    """Paths (keys and list indices) of every numeric leaf of `model`, nested models included."""
    for name, info in model.model_fields.items():
        path = (*prefix, name)
        ann = info.annotation
        if model is CampaignFault and name in ("params", "sweep"):
            continue  # values checked against the catalog: see fault_value_paths
        if _numeric(ann):
            yield path
        for sub in _models(ann):
            if sub is UniformRange:
                yield (*path, "min")
                yield (*path, "max")
            else:
                yield from numeric_paths(sub, path)
        for a in _args(ann):
            if typing.get_origin(a) is list:
                for sub in _models(typing.get_args(a)[0]):
                    yield from numeric_paths(sub, (*path, 0))


def fault_value_paths() -> list[tuple[Any, ...]]:
    """A catalog parameter as a fixed value and as a swept value."""
    return [("faults", 0, "params", "bias_x"), ("faults", 0, "sweep", "bias_x", 1)]


def all_paths() -> list[tuple[Any, ...]]:
    """Every numeric field of a campaign spec, as paths into BASE."""
    return [*numeric_paths(CampaignSpec), *fault_value_paths()]


def field_name(path: tuple[Any, ...]) -> str:
    """The dotted field name an error should give: ('faults', 0, 'duration_s') -> 'faults[0].duration_s'."""
    out = ""
    for p in path:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out


def spec_with(path: tuple[Any, ...], value: Any) -> dict[str, Any]:
    """BASE with `value` set at `path` (a range gets a valid other end, a sweep a valid first value)."""
    import copy

    data = copy.deepcopy(BASE)
    if "sweep" in path:
        data["faults"][0]["sweep"] = {path[-2]: [1.0, value]}
        return data
    node: Any = data
    for i, key in enumerate(path[:-1]):
        if isinstance(key, int):
            node = node[key]
            continue
        nxt = path[i + 1]
        node = node.setdefault(key, [] if isinstance(nxt, int) else dict(MODEL_ITEMS.get(key, {})))
        if isinstance(nxt, int) and len(node) <= nxt:
            node.append(dict(LIST_ITEMS.get(key, {})))
    if path[-1] in ("min", "max"):
        node.update({"min": 0.0, "max": 1.0})
    node[path[-1]] = value
    return data
