"""When a flown run is not a flight outcome: its state went non-finite, or a planned fault never started.

`assess_run` calls `check_run` first, so the CLI runner, the platform's workers and the HIL bench all refuse
such a run the same way: outcome `error` with the reason, never a damage class (docs/analysis.md).
"""

import numpy as np

from sim_worker.engine.columns import PHASE_NAMES, POS_COLUMNS, TRUE_COLUMNS
from sim_worker.engine.result import RunResult
from sim_worker.specs.faults import ResolvedFault

# The plant's state as recorded: true state, battery, actual servo positions. (What the flight computer saw
# or estimated may legitimately be anything an injected fault makes of it; the aircraft's state may not.)
STATE_COLUMNS: tuple[str, ...] = ("t_s", *TRUE_COLUMNS, *POS_COLUMNS)
REFUSED = "not a flight outcome"


class RunRefused(Exception):
    """A run that must be reported as `error` with `reason` instead of being assessed."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


def non_finite_state(run: RunResult) -> str | None:
    """The reason when a state channel holds NaN or an infinity (first channel, first time), else None."""
    t = run.columns.get("t_s")
    bad: list[tuple[float, str]] = []
    for name in STATE_COLUMNS:
        col = run.columns.get(name)
        if col is None or col.size == 0:
            continue
        finite = np.isfinite(col)
        if not finite.all():
            i = int(np.argmin(finite))
            t_i = float(t[i]) if t is not None and i < t.size and np.isfinite(t[i]) else float("nan")
            bad.append((t_i, name))
    if not bad:
        return None
    bad.sort(key=lambda b: (not np.isfinite(b[0]), b[0]))
    t0, first = bad[0]
    more = f" (and {len(bad) - 1} more: {', '.join(n for _, n in bad[1:4])}{', ...' if len(bad) > 4 else ''})"
    when = f"from t = {t0:.2f} s" if np.isfinite(t0) else "at a non-finite time"
    return f"{REFUSED}: state channel {first} is not finite {when}{more if len(bad) > 1 else ''}"


def _planned_at(f: ResolvedFault) -> str:
    if f.onset_time_s is not None:
        return f"at t = {f.onset_time_s:g} s"
    phase = f.onset_phase.value if f.onset_phase is not None else "?"
    return f"in phase {phase} + {f.onset_offset_s:g} s"


def _last_phase(run: RunResult) -> str:
    phase = run.columns.get("phase")
    if phase is None or phase.size == 0 or not np.isfinite(phase[-1]):
        return "?"
    code = int(phase[-1])
    return PHASE_NAMES[code] if 0 <= code < len(PHASE_NAMES) else "?"


def fault_never_active(run: RunResult) -> str | None:
    """The reason when a fault of the run's spec has no onset event (a cancelled run is not judged)."""
    if run.end_reason == "cancelled":
        return None
    started = {e.data.get("index") for e in run.events if e.kind == "fault_onset"}
    started_ids = {e.name for e in run.events if e.kind == "fault_onset" and "index" not in e.data}
    for i, f in enumerate(run.spec.faults):
        if i in started or f.id in started_ids:
            continue
        return (
            f"{REFUSED}: fault {f.id} planned {_planned_at(f)} never became active (the run ended at "
            f"t = {run.end_time_s:.2f} s, {run.end_reason or 'unknown'}, in phase {_last_phase(run)})"
        )
    return None


def refusal(run: RunResult) -> str | None:
    """Why `run` is not a flight outcome, or None when it is one."""
    return non_finite_state(run) or fault_never_active(run)


def check_run(run: RunResult) -> None:
    """Raise RunRefused when `run` is not a flight outcome."""
    reason = refusal(run)
    if reason is not None:
        raise RunRefused(reason)
