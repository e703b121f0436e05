"""Load and validate campaign specs (YAML or JSON): every problem becomes ONE `SpecError` naming the field.

`load_campaign(path)` reads, parses, validates against the pydantic contract and then against the fault
catalog; `validate_campaign(spec)` does the catalog checks alone, for specs that arrive as JSON bodies.
"""

import itertools
import json
import math
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import yaml
from pydantic import BaseModel, ValidationError

from sim_worker.faults import catalog
from sim_worker.faults.errors import FaultSpecError
from sim_worker.specs.campaign import CampaignFault, CampaignSpec
from sim_worker.specs.faults import FaultSpec, Onset, ParamValue

M = TypeVar("M", bound=BaseModel)

# Runs one campaign may expand into (the platform's UAVSIM_MAX_CAMPAIGN_RUNS, the CLI's --max-runs). Counted
# from the spec before anything is expanded or resolved, so a 10^9-run sweep is refused in milliseconds.
MAX_RUNS_PER_CAMPAIGN = 10_000


class SpecError(ValueError):
    """A bad spec: `field` is the dotted path of the offending field (may be empty), `source` the file."""

    def __init__(self, field: str, message: str, *, source: str | None = None) -> None:
        self.field = field
        self.message = message
        self.source = source
        super().__init__(self.line())

    def line(self) -> str:
        """The one-line form: `source: field: message` (parts that are unknown are left out)."""
        parts = [p for p in (self.source, self.field) if p]
        return ": ".join([*parts, self.message])

    def with_source(self, source: str) -> "SpecError":
        """The same error, attributed to a file."""
        return SpecError(self.field, self.message, source=source)


# --------------------------------------------------------------------------------------- pydantic errors

_UNION_TAG_CHARS = set("[]()-'\", ")


def _is_union_tag(part: str) -> bool:
    """Pydantic puts the union member's type name in the location (`float`, `UniformRange`, ...)."""
    if part in {"float", "int", "str", "bool", "list", "dict", "none"}:
        return True
    if any(c in _UNION_TAG_CHARS for c in part):  # list[str], constrained-float, literal['random'], ...
        return True
    return part[:1].isupper()  # model names; field names are snake_case


def loc_to_field(loc: Iterable[int | str]) -> str:
    """('faults', 2, 'params', 'gain_x') -> 'faults[2].params.gain_x'."""
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        elif _is_union_tag(part):
            continue
        else:
            out += f".{part}" if out else part
    return out


def _short(value: Any) -> str:
    text = json.dumps(value, default=str) if not isinstance(value, str) else repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _is_type_mismatch(kind: str) -> bool:
    return kind.endswith(("_type", "_parsing")) or kind in ("literal_error", "is_instance_of")


def spec_error_from_validation(exc: ValidationError) -> SpecError:
    """The first (most specific) error of a pydantic ValidationError as a SpecError."""
    errors = exc.errors(include_url=False)
    # a union field reports one error per member: prefer the member the input looked like (not a type
    # mismatch), then the error that goes deepest into the spec (it names the field precisely)
    best = max(errors, key=lambda e: (not _is_type_mismatch(str(e.get("type", ""))), len(e["loc"])))
    field = loc_to_field(best["loc"])
    msg = str(best["msg"])
    kind = str(best.get("type", ""))
    if msg.startswith("Value error, "):
        msg = msg[len("Value error, ") :]
    if msg.startswith("Assertion failed, "):
        msg = msg[len("Assertion failed, ") :]
    if kind == "extra_forbidden":
        msg = "unknown field"
    elif kind == "missing":
        msg = "field required"
    elif "input" in best and not isinstance(best["input"], dict | list) and kind not in ("value_error",):
        msg = f"{msg} (got {_short(best['input'])})"
    # model validators that name their own field ("mission: unknown mission ...")
    head, sep, rest = msg.partition(": ")
    if sep and head.replace("_", "").replace(".", "").isalnum() and " " not in head:
        field = f"{field}.{head}" if field else head
        msg = rest
    more = len(errors) - 1
    if more > 0 and kind != "union_tag_invalid":
        # union members each report an error for the same field; count distinct fields only
        def related(f: str) -> bool:
            return f == field or f.startswith(field) or field.startswith(f)

        distinct = {f for f in (loc_to_field(e["loc"]) for e in errors) if not related(f)}
        if distinct:
            msg += f" (and {len(distinct)} more problem{'s' if len(distinct) > 1 else ''})"
    return SpecError(field, msg)


def parse_model(model: type[M], data: Any) -> M:
    """Validate `data` into `model`, raising SpecError instead of ValidationError."""
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise spec_error_from_validation(exc) from None


# --------------------------------------------------------------------------------------- catalog checks


def sweep_combinations(line: CampaignFault) -> list[dict[str, ParamValue]]:
    """The cartesian product of a line's sweep values, in the order written ([{}] when not sweeping)."""
    if not line.sweep:
        return [{}]
    names = list(line.sweep)
    return [
        dict(zip(names, combo, strict=True)) for combo in itertools.product(*(line.sweep[n] for n in names))
    ]


def sweep_count(line: CampaignFault) -> int:
    """How many parameter sets a line's sweep gives (1 when not sweeping), without building them."""
    return math.prod(len(v) for v in line.sweep.values()) if line.sweep else 1


def line_runs(spec: CampaignSpec, line: CampaignFault) -> int:
    """Fault runs of one line per repetition: phases (1 for an absolute onset) x sweep combinations, or x the
    most probes its critical-amplitude search may fly."""
    phases = 1 if line.onset_time_s is not None else len(line.phases or spec.phases)
    if line.critical is not None:
        return phases * line.critical.probe_bound()
    return phases * sweep_count(line)


def count_runs(spec: CampaignSpec) -> int:
    """How many runs the campaign may fly at most, without resolving or building anything: what
    `expand_campaign` plans, plus the most its critical-amplitude searches may fly."""
    faults = sum(line_runs(spec, line) for line in spec.faults if line.critical is None)
    if spec.sample is not None:
        faults = min(faults, spec.sample)  # a sampled design flies `sample` of its runs per repetition
    faults += sum(line_runs(spec, line) for line in spec.faults if line.critical is not None)
    return spec.repetitions * (faults + (1 if spec.baselines else 0))


def check_run_count(spec: CampaignSpec, *, max_runs: int = MAX_RUNS_PER_CAMPAIGN) -> int:
    """The run count of `spec`; SpecError naming the field that makes it exceed `max_runs`."""
    n = count_runs(spec)
    if n <= max_runs:
        return n
    message = f"the campaign expands into {n:,} runs, more than the maximum of {max_runs:,} per campaign"
    sizes = [(line_runs(spec, line) * spec.repetitions, i, line) for i, line in enumerate(spec.faults)]
    biggest, i, line = max(sizes, key=lambda t: t[0], default=(0, -1, None))
    if line is not None and biggest > max_runs:
        part = "critical.max_probes" if line.critical is not None else "sweep" if sweep_count(line) > 1 else "phases"
        raise SpecError(f"faults[{i}].{part}", f"{message} ({biggest:,} from this line)")
    if spec.repetitions > 1:
        raise SpecError("repetitions", f"{message} ({n // spec.repetitions:,} per repetition)")
    raise SpecError("faults", message)


def _catalog_field(prefix: str, err_field: str, line: CampaignFault, combo: dict[str, ParamValue]) -> str:
    """Map a catalog error's field onto the campaign spec (a swept value points at its sweep entry)."""
    rel = err_field.removeprefix(prefix).lstrip(".")
    name = rel.removeprefix("params.")
    if rel.startswith("params.") and name in combo and name in line.sweep:
        k = line.sweep[name].index(combo[name])
        return f"{prefix}.sweep.{name}[{k}]"
    if rel.startswith("onset"):
        return prefix + (".onset_offset_s" if "offset" in rel else ".onset_time_s")
    return f"{prefix}.{rel}" if rel else prefix


def _check_fault(prefix: str, id_field: str, fault_id: str, line: CampaignFault, catalog: Any) -> None:
    if fault_id not in catalog.CATALOG:
        known = ", ".join(catalog.CATALOG)
        raise SpecError(id_field, f"unknown fault {fault_id!r} (known: {known})")
    allowed = list(catalog.allowed_channels(fault_id))
    if line.channels == "random":
        if not allowed:
            raise SpecError(f"{prefix}.channels", f"{fault_id} has no channels to draw from")
        channels: list[str] | None = [allowed[0]]
    else:
        channels = line.channels
        if channels is not None:
            for k, ch in enumerate(channels):
                if ch not in allowed:
                    raise SpecError(
                        f"{prefix}.channels[{k}]",
                        f"{ch!r} is not a channel of {fault_id} (allowed: {', '.join(allowed)})",
                    )
    if line.critical is not None:
        _check_critical(prefix, fault_id, line, channels, catalog)
        return
    for combo in sweep_combinations(line):
        fs = FaultSpec(
            id=fault_id,
            channels=channels,
            params={**line.params, **combo},
            onset=Onset(time_s=0.0),
            duration_s=line.duration_s,
        )
        try:
            catalog.resolve_fault(fs, rng=np.random.default_rng(0), path=prefix)
        except FaultSpecError as exc:
            raise SpecError(_catalog_field(prefix, exc.field, line, combo), exc.message) from None


def _check_critical(prefix: str, fault_id: str, line: CampaignFault, channels: list[str] | None, catalog: Any) -> None:
    """The searched parameter is a numeric parameter of the fault, and both ends of the range are in its range."""
    assert line.critical is not None
    search = line.critical
    field = f"{prefix}.critical"
    params = {p.name: p for p in catalog.CATALOG[fault_id].params}
    pdef = params.get(search.param)
    if pdef is None:
        raise SpecError(
            f"{field}.param", f"{search.param!r} is not a parameter of {fault_id} (known: {', '.join(params)})"
        )
    if pdef.choices is not None or pdef.integer:
        raise SpecError(f"{field}.param", f"{search.param} is not a continuous parameter; a search bisects a float")
    for end in ("lower", "upper"):
        fs = FaultSpec(
            id=fault_id,
            channels=channels,
            params={**line.params, search.param: getattr(search, end)},
            onset=Onset(time_s=0.0),
            duration_s=line.duration_s,
        )
        try:
            catalog.resolve_fault(fs, rng=np.random.default_rng(0), path=prefix)
        except FaultSpecError as exc:
            rel = exc.field.removeprefix(prefix).lstrip(".")
            where = f"{field}.{end}" if rel == f"params.{search.param}" else f"{prefix}.{rel}" if rel else prefix
            raise SpecError(where, exc.message) from None


def validate_campaign(spec: CampaignSpec) -> None:
    """Check every fault line against the catalog (ids, channels, each swept parameter set).

    Raises SpecError naming the field, e.g. `faults[2].params.gain_x: 5.0 is above the maximum 3.0`.
    """
    for i, line in enumerate(spec.faults):
        prefix = f"faults[{i}]"
        for name in line.sweep:
            if name in line.params:
                raise SpecError(f"{prefix}.sweep.{name}", "is both in params and in sweep; give it once")
        if line.id is not None:
            _check_fault(prefix, f"{prefix}.id", line.id, line, catalog)
        else:
            ids: Sequence[str] = line.random_of or []
            for j, fid in enumerate(ids):
                _check_fault(prefix, f"{prefix}.random_of[{j}]", fid, line, catalog)


# --------------------------------------------------------------------------------------- files


def read_spec_file(path: str | Path) -> Any:
    """Parse a YAML or JSON file into plain data; SpecError (with the file as source) on failure."""
    p = Path(path)
    src = str(path)
    if not p.exists():
        raise SpecError("", "file not found", source=src)
    if p.is_dir():
        raise SpecError("", "is a directory, expected a YAML or JSON file", source=src)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise SpecError("", f"cannot read: {exc}", source=src) from None
    try:
        if p.suffix.lower() == ".json":
            return json.loads(text)
        return yaml.safe_load(text)
    except json.JSONDecodeError as exc:
        raise SpecError(
            f"line {exc.lineno} column {exc.colno}", f"invalid JSON: {exc.msg}", source=src
        ) from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1} column {mark.column + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise SpecError(where, f"invalid YAML: {problem}", source=src) from None


def campaign_from_data(data: Any, *, max_runs: int = MAX_RUNS_PER_CAMPAIGN) -> CampaignSpec:
    """Validate plain data (a parsed file or a JSON body) into a CampaignSpec: contract, run count (before
    anything is expanded), catalog checks."""
    if not isinstance(data, dict):
        kind = "empty" if data is None else type(data).__name__
        raise SpecError("", f"expected a mapping with name, faults, ... at the top level, got {kind}")
    spec = parse_model(CampaignSpec, data)
    check_run_count(spec, max_runs=max_runs)
    validate_campaign(spec)
    return spec


def load_campaign(path: str | Path, *, max_runs: int = MAX_RUNS_PER_CAMPAIGN) -> CampaignSpec:
    """Read a campaign spec from YAML or JSON. Any problem raises ONE SpecError naming the file and field."""
    data = read_spec_file(path)
    try:
        return campaign_from_data(data, max_runs=max_runs)
    except SpecError as exc:
        raise exc.with_source(str(path)) from None
