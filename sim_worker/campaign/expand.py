"""Expand a campaign into planned runs: faults x phases x magnitudes x repetitions, plus baselines (docs/domain.md §6).

Seeds and draws, all derived from the campaign seed so the same spec always gives the same list:

- repetition r flies with seed ``repetition_seed(seed, r)`` (`SeedSequence([seed, r])`); its baseline and
  every fault run of that repetition share it, so a fault run differs from its baseline only by the fault;
- every random choice of a fault run (mode from `random_of`, a `random` channel, a random onset) comes from
  its own stream `SeedSequence([seed, DRAW_TAG, r, line, phase_index, sweep_index])`, independent of the
  flight's noise and of the other runs.

Run ids: `baseline-r<r>` and `r<r>-<line:03d>-<fault id>-<phase>[-s<sweep index>]`, e.g.
`r0-003-gps.spoofing-level` or `r1-007-imu.bias-glide-s02`; `absolute` replaces the phase for an onset
given as a time. A line with a `critical` search is not expanded here: its probes are planned one round at
a time (`probe_run`, ids ending `-c<probe index>`) by `sim_worker.campaign.critical_runs`.
"""

import math
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict

from sim_worker.campaign.load import count_runs as count_runs  # re-exported: callers count from here
from sim_worker.campaign.load import sweep_count
from sim_worker.faults import catalog
from sim_worker.specs.campaign import CampaignFault, CampaignSpec
from sim_worker.specs.common import Phase
from sim_worker.specs.faults import FaultSpec, Onset, UniformRange
from sim_worker.specs.mission import MissionSpec
from sim_worker.specs.run import RunSpec

DRAW_TAG = 0xD2A3  # separates the draw streams from the repetition seeds
WEATHER_TAG = 0xE3A7  # the weather stream of a repetition
SAMPLE_TAG = 0x5A4D  # the stream choosing a repetition's sampled fault runs
ABSOLUTE_ONSET = "absolute"  # the matrix column of faults with an onset time instead of a phase


class PlannedRun(BaseModel):
    """One run of an expanded campaign: the run spec to fly plus what it stands for in the report."""

    model_config = ConfigDict(extra="forbid")
    id: str
    run: RunSpec
    fault: dict[str, Any] | None = None  # id, location, channel, channels, params, onset...; None: baseline
    phase: str | None = None  # the phase of onset (matrix column); None for baselines
    repetition: int = 0
    baseline_id: str | None = None
    line: int | None = None  # index of the campaign's fault line
    sweep_index: int | None = None

    @property
    def is_baseline(self) -> bool:
        """True for a fault-free baseline run."""
        return self.fault is None


def repetition_seed(seed: int, repetition: int) -> int:
    """The flight seed of repetition `repetition`: shared by its baseline and all its fault runs."""
    state = np.random.SeedSequence([seed, repetition]).generate_state(1, dtype=np.uint64)[0]
    return int(state) & (2**63 - 1)


def draw_rng(seed: int, repetition: int, line: int, phase_index: int, sweep_index: int) -> np.random.Generator:
    """The stream of a fault run's random choices."""
    return np.random.default_rng(np.random.SeedSequence([seed, DRAW_TAG, repetition, line, phase_index, sweep_index]))


def repetition_mission(spec: CampaignSpec, repetition: int) -> MissionSpec:
    """The mission repetition `repetition` flies: the campaign's, with its weather draw if it has one."""
    mission = spec.mission_spec()
    w = spec.weather
    if w is None:
        return mission
    rng = np.random.default_rng(np.random.SeedSequence([spec.seed, WEATHER_TAG, repetition]))
    speed = _draw(w.wind_speed_mps, rng)
    from_rad = math.radians(_draw(w.wind_from_deg, rng))
    turbulence = w.turbulence[int(rng.integers(len(w.turbulence)))]
    # a wind from the north blows towards the south: the velocity points away from `from`
    return mission.model_copy(
        update={
            "wind_north_mps": round(-speed * math.cos(from_rad), 6),
            "wind_east_mps": round(-speed * math.sin(from_rad), 6),
            "turbulence": turbulence,
        }
    )


def _draw(value: float | UniformRange, rng: np.random.Generator) -> float:
    if isinstance(value, UniformRange):
        return float(rng.uniform(value.min, value.max))
    return float(value)


def _fmt_params(params: dict[str, Any]) -> dict[str, Any]:
    return {k: (float(v) if isinstance(v, np.floating) else v) for k, v in params.items()}


def _fault_run(
    *,
    spec: CampaignSpec,
    line: CampaignFault,
    line_index: int,
    phase: Phase | None,
    phase_index: int,
    combo: dict[str, Any],
    sweep_index: int,
    repetition: int,
    seed: int,
    mission: MissionSpec,
    baseline_id: str | None,
    catalog: Any,
) -> PlannedRun:
    rng = draw_rng(spec.seed, repetition, line_index, phase_index, sweep_index)
    if line.random_of is not None:
        fault_id = str(line.random_of[int(rng.integers(len(line.random_of)))])
    else:
        assert line.id is not None
        fault_id = line.id
    channels: list[str] | None
    if line.channels == "random":
        allowed = list(catalog.allowed_channels(fault_id))
        channels = [allowed[int(rng.integers(len(allowed)))]]
    else:
        channels = None if line.channels is None else list(line.channels)
    if line.onset_time_s is not None:
        onset = Onset(time_s=_draw(line.onset_time_s, rng))
    else:
        assert phase is not None
        offset = line.onset_offset_s if line.onset_offset_s is not None else spec.onset_offset_s
        onset = Onset(phase=phase, offset_s=_draw(offset, rng))
    fs = FaultSpec(
        id=fault_id,
        channels=channels,
        params={**line.params, **combo},
        onset=onset,
        duration_s=line.duration_s,
    )
    resolved = catalog.resolve_fault(fs, rng=rng)
    phase_name = phase.value if phase is not None else ABSOLUTE_ONSET
    run_id = f"r{repetition}-{line_index:03d}-{fault_id}-{phase_name}"
    if line.sweep:
        run_id += f"-s{sweep_index:02d}"
    summary = {
        "id": resolved.id,
        "location": resolved.location,
        "sensor": resolved.sensor,
        "channel": ",".join(resolved.channels),
        "channels": list(resolved.channels),
        "params": _fmt_params(dict(resolved.params)),
        "onset_phase": resolved.onset_phase.value if resolved.onset_phase is not None else None,
        "onset_offset_s": resolved.onset_offset_s,
        "onset_time_s": resolved.onset_time_s,
        "duration_s": resolved.duration_s,
        "sweep": _fmt_params(combo) or None,
    }
    run = RunSpec(
        id=run_id,
        aircraft=spec.aircraft,
        aircraft_scales=spec.aircraft_scales(),
        mission=mission,
        faults=[resolved],
        seed=seed,
        execution=spec.execution,
    )
    return PlannedRun(
        id=run_id,
        run=run,
        fault=summary,
        phase=phase_name,
        repetition=repetition,
        baseline_id=baseline_id,
        line=line_index,
        sweep_index=sweep_index if line.sweep else None,
    )


def expand_campaign(spec: CampaignSpec) -> list[PlannedRun]:
    """Every run of the campaign, baselines first, in a stable order (same spec -> identical list).

    Count: repetitions x (1 baseline if `baselines`) + sum over lines of
    (phases, or 1 for an absolute onset) x (sweep combinations) x repetitions; with `sample`, each
    repetition keeps `sample` of its fault runs (a draw of the campaign seed).
    """
    out: list[PlannedRun] = []
    seeds = [repetition_seed(spec.seed, r) for r in range(spec.repetitions)]
    missions = [repetition_mission(spec, r) for r in range(spec.repetitions)]
    baseline_ids: list[str | None] = [None] * spec.repetitions
    if spec.baselines:
        for r in range(spec.repetitions):
            bid = f"baseline-r{r}"
            baseline_ids[r] = bid
            run = RunSpec(
                id=bid,
                aircraft=spec.aircraft,
                aircraft_scales=spec.aircraft_scales(),
                mission=missions[r],
                seed=seeds[r],
                execution=spec.execution,
            )
            out.append(PlannedRun(id=bid, run=run, repetition=r))
    slots = _slots(spec)
    total = sum(n for _, _, _, n in slots)
    for r in range(spec.repetitions):
        for li, pi, phase, si, combo in _pick(spec, r, slots, total):
            out.append(
                _fault_run(
                    spec=spec,
                    line=spec.faults[li],
                    line_index=li,
                    phase=phase,
                    phase_index=pi,
                    combo=combo,
                    sweep_index=si,
                    repetition=r,
                    seed=seeds[r],
                    mission=missions[r],
                    baseline_id=baseline_ids[r],
                    catalog=catalog,
                )
            )
    return out


Slot = tuple[int, int, Phase | None, int]  # line, phase index, phase, sweep combinations of the line


def _slots(spec: CampaignSpec) -> list[Slot]:
    """(line, phase) pairs of a repetition in plan order, each with its number of sweep combinations."""
    out: list[Slot] = []
    for li, line in enumerate(spec.faults):
        if line.critical is not None:
            continue  # searched, not planned: sim_worker.campaign.critical_runs
        phases = line_phases(spec, line)
        n = sweep_count(line)
        out.extend((li, pi, phase, n) for pi, phase in enumerate(phases))
    return out


def line_phases(spec: CampaignSpec, line: CampaignFault) -> list[Phase | None]:
    """The phases a line's onsets are tied to ([None] for an absolute onset time)."""
    return [None] if line.onset_time_s is not None else list(line.phases or spec.phases)


def probe_run(
    spec: CampaignSpec, *, line_index: int, phase_index: int, amplitude: float, probe: int, repetition: int
) -> PlannedRun:
    """One run of a critical-amplitude probe: the line's fault with its searched parameter at `amplitude`.

    Every probe of a cell draws its random choices from the same stream (sweep index 0) and flies the
    repetition's seed and weather, so two probes differ by the amplitude alone. Id: `...-<phase>-cNN`.
    """
    line = spec.faults[line_index]
    assert line.critical is not None
    phase = line_phases(spec, line)[phase_index]
    planned = _fault_run(
        spec=spec,
        line=line,
        line_index=line_index,
        phase=phase,
        phase_index=phase_index,
        combo={line.critical.param: amplitude},
        sweep_index=0,
        repetition=repetition,
        seed=repetition_seed(spec.seed, repetition),
        mission=repetition_mission(spec, repetition),
        baseline_id=f"baseline-r{repetition}",
        catalog=catalog,
    )
    run_id = f"{planned.id}-c{probe:02d}"
    assert planned.fault is not None
    return planned.model_copy(
        update={
            "id": run_id,
            "run": planned.run.model_copy(update={"id": run_id}),
            "fault": {**planned.fault, "probe": probe},
        }
    )


def _combo(line: CampaignFault, index: int) -> dict[str, Any]:
    """The index-th combination of a line's sweep, in `sweep_combinations` order (last parameter fastest)."""
    combo: dict[str, Any] = {}
    for name in reversed(list(line.sweep)):
        values = line.sweep[name]
        index, k = divmod(index, len(values))
        combo[name] = values[k]
    return dict(reversed(list(combo.items())))


def _pick(spec: CampaignSpec, repetition: int, slots: list[Slot], total: int):  # type: ignore[no-untyped-def]
    """The fault runs a repetition flies, in plan order: all of them, or `sample` drawn from the campaign seed
    (only the drawn ones are ever built: a sampled design may be far larger than what is flown)."""
    if spec.sample is None or spec.sample >= total:
        chosen: Any = range(total)
    else:
        rng = np.random.default_rng(np.random.SeedSequence([spec.seed, SAMPLE_TAG, repetition]))
        chosen = np.sort(rng.choice(total, size=spec.sample, replace=False))
    it = iter(chosen)
    nxt = next(it, None)
    base = 0
    for li, pi, phase, n in slots:
        while nxt is not None and nxt < base + n:
            si = int(nxt) - base
            yield li, pi, phase, si, _combo(spec.faults[li], si)
            nxt = next(it, None)
        base += n
