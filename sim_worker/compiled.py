"""The compiled run engine: the per-tick modules built to C by mypyc, their Python source kept as the reference.

The tick (flight computer, sensor models, fault effects, plant I/O, the loop and its recorder) is plain typed
Python. `make compiled` (scripts/build_compiled.py) builds these modules with mypyc into extension modules beside
their sources; Python then loads the extension first. Both run the same source with the same IEEE double
operations, so they fly the same run bit for bit (docs/architecture.md "Compiled engine";
tests/test_compiled.py). The source is used instead when:

- `UAVSIM_PURE_PYTHON=1` is set (the reference, and a way to profile or debug the tick line by line);
- nothing was built (no manifest), or it was built for another interpreter;
- any listed source differs from what was built (an edit since `make compiled`), or a built module is missing: the
  whole set falls back, as one compiled module calls the others' compiled classes directly, and a warning says why.
"""

import hashlib
import importlib
import importlib.abc
import importlib.machinery
import importlib.util
import json
import os
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path
from types import ModuleType

PURE_ENV = "UAVSIM_PURE_PYTHON"
PACKAGE_DIR = Path(__file__).resolve().parent
MANIFEST = PACKAGE_DIR / "_compiled.json"  # written by the build, after every module is in place
GROUP = "sim_worker._engine"  # mypyc's shared library of the set: sim_worker/_engine__mypyc.*.so

# What runs every tick (the profile of the reference mission, docs/architecture.md "Compiled engine"). A class
# subclassed elsewhere in Python (BuiltinLink) stays out: a compiled class cannot be subclassed by interpreted code.
MODULES: tuple[str, ...] = (
    "sim_worker.units",
    "sim_worker.fcc.packets",
    "sim_worker.fcc.control",
    "sim_worker.fcc.monitor",
    "sim_worker.fcc.navigation",
    "sim_worker.fcc.computer",
    "sim_worker.sensors.truth",
    "sim_worker.sensors.imu",
    "sim_worker.sensors.mag",
    "sim_worker.sensors.air_data",
    "sim_worker.sensors.gps",
    "sim_worker.sensors.suite",
    "sim_worker.faults.effects",
    "sim_worker.faults.injector",
    "sim_worker.engine.plant",
    "sim_worker.engine.run",
)


def source_path(module: str) -> Path:
    """The Python source of one of `MODULES`."""
    return PACKAGE_DIR.joinpath(*module.split(".")[1:]).with_suffix(".py")


def source_digests() -> dict[str, str]:
    """SHA-256 of each module's source, as the manifest records them."""
    return {m: hashlib.sha256(source_path(m).read_bytes()).hexdigest() for m in MODULES}


def missing_builds() -> list[str]:
    """The modules (and mypyc's shared library `GROUP`) with no extension module for this interpreter."""
    tag = sys.implementation.cache_tag
    missing = [m for m in MODULES if not any(source_path(m).parent.glob(f"{source_path(m).stem}.{tag}-*.so"))]
    group = GROUP.split(".")[-1] + "__mypyc"
    return missing + ([GROUP] if not any(PACKAGE_DIR.glob(f"{group}.{tag}-*.so")) else [])


def manifest_for(*, digests: dict[str, str]) -> dict[str, object]:
    """The manifest the build writes: the interpreter it built for and the sources it built."""
    return {"cache_tag": sys.implementation.cache_tag, "sources": digests}


def why_pure(
    *, env: str | None, manifest: dict[str, object] | None, digests: dict[str, str], missing: Sequence[str] = ()
) -> str | None:
    """Why the Python source must run instead of the built modules; None when the built ones are current."""
    if env not in (None, "", "0"):
        return f"{PURE_ENV}={env}"
    if manifest is None:
        return "not built (make compiled)"
    if manifest.get("cache_tag") != sys.implementation.cache_tag:
        return f"built for {manifest.get('cache_tag')}, this is {sys.implementation.cache_tag}"
    built = manifest.get("sources")
    stale = sorted(m for m in digests if not isinstance(built, dict) or built.get(m) != digests[m])
    if stale:
        return f"source changed since the build: {', '.join(stale)} (make compiled)"
    if missing:  # a half set would give two classes of one name, compiled and not
        return f"built modules missing: {', '.join(missing)} (make compiled)"
    return None


class _SourceFirst(importlib.abc.MetaPathFinder):
    """Loads `MODULES` from their .py files, ahead of the extension modules beside them."""

    def find_spec(
        self, fullname: str, path: Sequence[str] | None, target: ModuleType | None = None
    ) -> importlib.machinery.ModuleSpec | None:
        if fullname not in MODULES:
            return None
        return importlib.util.spec_from_file_location(fullname, source_path(fullname))


REASON: str | None = None  # why the source runs (None: the compiled modules do); set once, at import


def install() -> None:
    """Decide, once per process and before any of `MODULES` is imported, which of the two runs."""
    global REASON
    try:
        manifest = json.loads(MANIFEST.read_text())
    except (OSError, ValueError):
        manifest = None
    REASON = why_pure(
        env=os.environ.get(PURE_ENV), manifest=manifest, digests=source_digests(), missing=missing_builds()
    )
    if REASON is None:
        return
    sys.meta_path.insert(0, _SourceFirst())
    if manifest is not None and os.environ.get(PURE_ENV) in (None, "", "0"):
        warnings.warn(f"compiled run engine not used: {REASON}", RuntimeWarning, stacklevel=2)


def active() -> bool:
    """Whether the loaded tick modules are the compiled ones (all of them, checked on the modules themselves)."""
    return all(not (importlib.import_module(m).__file__ or "").endswith(".py") for m in MODULES)


def describe() -> str:
    """One phrase for a start-up line: which of the two this process flies."""
    return "compiled (mypyc)" if REASON is None else f"from the Python source ({REASON})"
