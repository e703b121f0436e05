"""The import contract, read from the source (every import, at module level or inside a function):

- the simulation core (`sim_worker`) never imports the service (`backend`);
- domain modules (`backend/<domain>/` models, schemas, services) never import the orchestration
  (`backend.flows`), the task queue runtime (`backend.taskqueue`), the HTTP layer or the CLI;
- no import cycle anywhere in `sim_worker` and `backend`;
- imports are at the top of the module, except where a start-up cost is the reason (listed below).
"""

import ast
from collections.abc import Iterator
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("sim_worker", "backend")

# Function-level imports that stay, and why.
LAZY_ALLOWED = {
    # the CLIs import what a command needs when it runs: `uavsim --help` in 0.5 s instead of 4 s
    "backend.cli": "CLI start-up",
    "sim_worker.cli.main": "CLI start-up",
    "sim_worker.cli.hil": "CLI start-up",
    "sim_worker.cli.diagnose": "CLI start-up",
    "sim_worker.cli.dataset": "CLI start-up",
    "sim_worker.cli.report": "CLI start-up (matplotlib)",
    "sim_worker.cli.flights": "CLI start-up",
    # scikit-learn and skops cost a second: only when a diagnoser is loaded or trained
    "sim_worker.diagnosis.model": "skops, when a diagnoser file is read or written",
    "sim_worker.diagnosis.train": "scikit-learn, when a diagnoser is trained",
    # viser costs a second and starts a web server: only when the 3D view is on
    "backend.viewer.service": "viser, when the 3D view starts",
    # the HIL links and bench (sim_worker/hil/) are reworked by the MAVLink/SITL work in parallel
    "sim_worker.hil.bench": "pending: HIL rework",
    "sim_worker.hil.ardupilot": "pending: HIL rework",
    "sim_worker.hil.px4": "pending: HIL rework",
}
DOMAINS = (
    "auth",
    "campaigns",
    "catalog",
    "runs",
    "timeseries",
    "workers",
    "live",
    "viewer",
    "health",
    "core",
    "reports",
)
ORCHESTRATION = ("backend.flows", "backend.taskqueue", "backend.api", "backend.main", "backend.cli")


def _modules() -> dict[str, Path]:
    out = {}
    for pkg in PACKAGES:
        for path in (ROOT / pkg).rglob("*.py"):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            out[".".join(parts)] = path
    return out


MODULES = _modules()


def _resolve(name: str) -> str | None:
    """The most specific module of ours that `name` (a module or a module.attribute) names."""
    while name and name not in MODULES:
        name = name.rpartition(".")[0]
    return name or None


def _all_imports(module: str) -> Iterator[tuple[str, bool, int]]:
    """(imported name, at module level, line) for every import in `module`, ours or not."""
    path = MODULES[module]
    tree = ast.parse(path.read_text(), filename=str(path))
    is_pkg = path.name == "__init__.py"
    top_level = {id(n) for n in tree.body}
    for parent in ast.walk(tree):  # imports under `if TYPE_CHECKING:` / try at module level count as top
        if isinstance(parent, (ast.If, ast.Try)) and id(parent) in top_level:
            top_level |= {id(n) for n in ast.walk(parent)}
    for node in ast.walk(tree):
        names: list[str] = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = module.split(".") if is_pkg else module.split(".")[:-1]
                anchor = anchor[: len(anchor) - (node.level - 1)]
                base = ".".join([*anchor, base] if base else anchor)
            names = [f"{base}.{a.name}" for a in node.names]
        for n in names:
            yield n, id(node) in top_level, node.lineno


def _imports(module: str) -> Iterator[tuple[str, bool, int]]:
    """(imported module of ours, at module level, line) for every import of ours in `module`."""
    for name, top, line in _all_imports(module):
        target = _resolve(name)
        if target is not None and target != module:
            yield target, top, line


GRAPH = {m: sorted({t for t, _, _ in _imports(m)}) for m in MODULES}


def test_the_core_never_imports_the_service() -> None:
    bad = [(m, t) for m, ts in GRAPH.items() if m.startswith("sim_worker") for t in ts if t.startswith("backend")]
    assert not bad, bad


def test_domain_modules_never_import_orchestration() -> None:
    domain = [m for m in GRAPH if m.split(".")[:2] in [["backend", d] for d in DOMAINS] and not m.endswith(".views")]
    assert "backend.campaigns.service" in domain and "backend.workers.service" in domain
    bad = [(m, t) for m in domain for t in GRAPH[m] if t.startswith(ORCHESTRATION)]
    assert not bad, bad


def _cycles(graph: dict[str, list[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []
    counter = [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in graph.get(v, []):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_no_import_cycle() -> None:
    assert not _cycles(GRAPH), _cycles(GRAPH)


def test_the_cycle_finder_finds_cycles() -> None:
    """The check above can fail: a planted cycle through three modules is found."""
    planted = {**GRAPH, "backend.flows": [*GRAPH["backend.flows"], "backend.main"]}
    assert any({"backend.flows", "backend.main"} <= set(c) for c in _cycles(planted))


def test_imports_are_at_the_top() -> None:
    lazy = {(m, n, line) for m in MODULES if m not in LAZY_ALLOWED for n, top, line in _all_imports(m) if not top}
    assert not lazy, sorted(lazy)


@pytest.mark.parametrize("module", sorted(LAZY_ALLOWED))
def test_each_allowed_exception_is_still_needed(module: str) -> None:
    assert any(not top for _n, top, _line in _all_imports(module)), f"{module} has no lazy import left"
