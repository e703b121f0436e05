"""Parameter fitting: coefficient scales fitted to a record by open-loop replay (docs/flights.md §9).

The forward model is `replay.fly_open_loop` (the plant driven by the record's commands) with the
candidate `AircraftScales`. Residuals are (model - logged) / scale per chosen channel and sample, the scale
being the channel's noise when known, else its standard deviation over the record (so every channel
weighs alike). `scipy.optimize.least_squares` (trust-region reflective, bounds) minimises them from the
default model. Confidence intervals from the Jacobian at the solution: cov = s^2 (J^T J)^-1 with
s^2 = sum(r^2) / (m - n) the residual variance; 95 % = value +- 1.96 sigma.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Mapping, Sequence

import numpy as np
from pydantic import BaseModel, ConfigDict, ValidationError
from scipy.optimize import least_squares

from sim_worker.flights.record import FlightImportError
from sim_worker.flights.replay import ReplayChannelMap, ReplayResult, departure, fly_open_loop
from sim_worker.specs.mission import MissionSpec
from sim_worker.specs.variant import PARAMETERS, AircraftScales, AircraftVariant, Interval

DEFAULT_FIT_CHANNELS: tuple[str, ...] = ("p_radps", "q_radps", "r_radps", "roll_rad", "pitch_rad")
BOUNDS: tuple[float, float] = (0.25, 4.0)  # every scale, inside AircraftScales' own 0.2..5
MAX_PARAMS = len(PARAMETERS)
Z95 = 1.96
GROUND_PENALTY = 10.0  # residual (in channel scales) of a sample after the model hit the ground


class FitResult(BaseModel):
    """A fit: estimates, their intervals and the replay before and after."""

    model_config = ConfigDict(extra="forbid")
    params: list[str]
    channels: list[str]
    channel_scale: dict[str, float]
    start: dict[str, float]
    estimate: dict[str, float]
    intervals: dict[str, Interval]
    correlation: list[list[float]]
    residual_rms_before: float  # in channel scales
    residual_rms_after: float
    n_residuals: int
    nfev: int  # least_squares' function evaluations
    replays: int  # with the finite-difference Jacobians'
    status: str
    record_sha256: str
    before: ReplayResult
    after: ReplayResult


def record_sha256(cols: Mapping[str, np.ndarray]) -> str:
    """A digest of a record's columns (names and float64 values, in name order)."""
    h = hashlib.sha256()
    for name in sorted(cols):
        a = np.asarray(cols[name])
        if a.dtype.kind in "fiub":
            h.update(name.encode())
            h.update(np.ascontiguousarray(a, dtype=np.float64).tobytes())
    return h.hexdigest()


def parse_params(text: str) -> list[str]:
    """`a,b,c` -> the named parameters; ValueError naming an unknown one."""
    names = [s.strip() for s in text.split(",") if s.strip()]
    if not names:
        raise ValueError("--params: name at least one of " + ", ".join(PARAMETERS))
    for n in names:
        if n not in PARAMETERS:
            raise ValueError(f"--params: {n!r} is not a parameter (one of {', '.join(PARAMETERS)})")
    if len(set(names)) != len(names):
        raise ValueError("--params: a parameter is named twice")
    return names


def fit_record(
    cols: Mapping[str, np.ndarray],
    *,
    reference: Mapping[str, np.ndarray],
    pairs: Mapping[str, str],
    mission: MissionSpec,
    params: Sequence[str],
    channels: Sequence[str] = DEFAULT_FIT_CHANNELS,
    noise: Mapping[str, float] | None = None,
    start: AircraftScales | None = None,
    initial_state: dict | None = None,
    channel_map: ReplayChannelMap | None = None,
    aircraft: str = "coyote",
    fdm_rate_hz: float = 150.0,
    seed: int = 0,
    max_nfev: int = 30,
    label: str = "observables",
) -> FitResult:
    """Fit `params` (scales) so the open-loop replay of `cols` matches `reference` over `channels`.

    `pairs` maps model names (replay.RESPONSE_OF keys) to reference names; `noise` (per model channel, in
    its unit) scales its residuals, else the reference's standard deviation does.
    """
    if not params or len(params) > MAX_PARAMS or any(p not in PARAMETERS for p in params):
        raise ValueError(f"params: 1..{MAX_PARAMS} of {', '.join(PARAMETERS)}")
    missing = [c for c in channels if c not in pairs or pairs[c] not in reference]
    if missing:
        raise FlightImportError(f"record lacks the fit channels: {', '.join(missing)}")
    if not 1 <= max_nfev <= 500:
        raise ValueError("max_nfev: 1..500")
    start = start or AircraftScales()
    refs = [np.asarray(reference[pairs[c]], dtype=np.float64) for c in channels]
    scale = {}
    for c, x in zip(channels, refs, strict=True):
        s = float(noise[c]) if noise and c in noise else float(np.nanstd(x))
        scale[c] = max(s, 1e-6)
    digest = record_sha256(cols)

    def fly(x: np.ndarray) -> dict[str, np.ndarray]:
        sc = start.model_copy(update={p: float(v) for p, v in zip(params, x, strict=True)})
        return fly_open_loop(
            cols, mission=mission, aircraft=aircraft, fdm_rate_hz=fdm_rate_hz, seed=seed,
            channel_map=channel_map, initial_state=initial_state, scales=sc,
        )  # fmt: skip

    calls = [0]

    def residuals(x: np.ndarray) -> np.ndarray:
        calls[0] += 1
        model = fly(x)
        out = []
        for c, ref in zip(channels, refs, strict=True):
            e = (model[c] - ref) / scale[c]
            out.append(np.where(np.isfinite(e), e, GROUND_PENALTY))
        return np.concatenate(out)

    x0 = np.array([float(getattr(start, p)) for p in params])
    x0 = np.clip(x0, BOUNDS[0], BOUNDS[1])
    r0 = residuals(x0)
    sol = least_squares(
        residuals, x0, bounds=(np.full(len(params), BOUNDS[0]), np.full(len(params), BOUNDS[1])),
        method="trf", diff_step=1e-3, x_scale=np.ones(len(params)), max_nfev=max_nfev,
    )  # fmt: skip
    m, n = sol.fun.size, len(params)
    s2 = float(np.sum(sol.fun**2)) / max(1, m - n)
    jtj = sol.jac.T @ sol.jac
    try:
        cov = s2 * np.linalg.inv(jtj)
        sig = np.sqrt(np.clip(np.diag(cov), 0.0, None))
        d = np.where(sig > 0, sig, 1.0)
        corr = (cov / np.outer(d, d)).tolist()
    except np.linalg.LinAlgError:  # a parameter the record does not excite: no interval
        sig = np.full(n, math.inf)
        corr = np.eye(n).tolist()
    est = {p: float(v) for p, v in zip(params, sol.x, strict=True)}
    intervals = {
        p: Interval(value=est[p], sigma=float(sg), low=est[p] - Z95 * float(sg), high=est[p] + Z95 * float(sg))
        for p, sg in zip(params, sig, strict=True)
    }
    sel = {c: pairs[c] for c in pairs}
    before = departure(fly(x0), reference, pairs=sel, label=label)
    after = departure(fly(sol.x), reference, pairs=sel, label=label)
    return FitResult(
        params=list(params),
        channels=list(channels),
        channel_scale=scale,
        start={p: float(v) for p, v in zip(params, x0, strict=True)},
        estimate=est,
        intervals=intervals,
        correlation=corr,
        residual_rms_before=float(np.sqrt(np.mean(r0**2))),
        residual_rms_after=float(np.sqrt(np.mean(sol.fun**2))),
        n_residuals=int(m),
        nfev=int(sol.nfev),
        replays=calls[0],
        status=str(sol.message),
        record_sha256=digest,
        before=before,
        after=after,
    )


def check_variant_name(name: str) -> str:
    """`name` if it is a valid variant name, else ValueError in one line."""
    try:
        AircraftVariant(variant=name)
    except ValidationError as exc:
        raise ValueError(f"variant name {name!r}: {exc.errors()[0]['msg']}") from exc
    return name


def variant_of(
    result: FitResult, *, name: str, base: str = "coyote", start: AircraftScales | None = None
) -> AircraftVariant:
    """The aircraft variant a fit gives (the start's scales with the fitted ones replaced)."""
    sc = (start or AircraftScales()).model_copy(update=result.estimate)
    sc = AircraftScales.model_validate(sc.model_dump())
    return AircraftVariant(
        variant=name, base=base, scales=sc, fitted_from=f"sha256:{result.record_sha256}", intervals=result.intervals
    )


def report_text(result: FitResult) -> str:
    """The before/after validation report as text."""
    lines = [
        f"fit of {', '.join(result.params)} over {', '.join(result.channels)} ({result.n_residuals} residuals,"
        f" {result.nfev} evaluations, {result.replays} replays: {result.status})"
    ]
    lines.append(
        f"residual rms (channel scales): before {result.residual_rms_before:.4g}, after {result.residual_rms_after:.4g}"
    )
    for p in result.params:
        iv = result.intervals[p]
        lines.append(
            f"  {p:15s} {result.start[p]:.4f} -> {iv.value:.4f} ± {Z95 * iv.sigma:.4f}"
            f" (95 %: {iv.low:.4f} .. {iv.high:.4f})"
        )
    lines.append(f"  {'channel':24s} {'rmse before':>12s} {'rmse after':>12s} {'U before':>9s} {'U after':>9s}")
    after = {m.channel: m for m in result.after.metrics}
    for b in result.before.metrics:
        a = after.get(b.channel)
        if a is None:
            continue
        ub = "-" if b.theil_u is None else f"{b.theil_u:.4f}"
        ua = "-" if a.theil_u is None else f"{a.theil_u:.4f}"
        lines.append(f"  {b.channel:24s} {b.rmse:12.5g} {a.rmse:12.5g} {ub:>9s} {ua:>9s}")
    return "\n".join(lines)
