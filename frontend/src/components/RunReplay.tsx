// Replay of a finished run through the primary flight display and the trajectory, driven by its stored
// series at full resolution (sample and hold: the display shows stored values): play/pause, speed, scrub.
// The clock is shared with the signal panels (their cursor follows it, a click on them seeks) and its time
// is kept in the URL (`t`) when paused, so a copied link opens at the same instant. The 3D view (on demand)
// follows the same clock: its aircraft takes the recorded pose at the cursor (components/Viewer3D.tsx).
import { useEffect, useMemo, useRef, useState, useSyncExternalStore } from "react";
import { useSearchParams } from "react-router-dom";
import type { RunDetail } from "../api/client";
import { flightModeValues, phaseValues } from "../api/schema";
import { useRunSeries } from "../api/series";
import { type ClockState, ReplayClock, SPEEDS, seek, setSpeed, toggle, valuesAt } from "../lib/replay";
import { alignSeries } from "../lib/series";
import { currentQuery, decodeView } from "../lib/signals";
import Pfd, { type PfdState } from "./Pfd";
import Trajectory, { type Path } from "./Trajectory";
import Viewer3D from "./Viewer3D";
import { ErrorBox, Loading } from "./ui";

const REPLAY_CHANNELS = [
  "roll_rad",
  "pitch_rad",
  "yaw_rad",
  "airspeed_mps",
  "alt_agl_m",
  "vd_mps",
  "mode",
  "phase",
  "gps_satellites",
  "gps_fix_type",
  "fault_active",
  "pos_throttle_norm",
  "north_m",
  "east_m",
];
// full resolution up to 400 s at 50 Hz; longer runs are decimated (each channel on its own stamps)
const REPLAY_POINTS = 20_000;

/** One clock per run page. */
export function useReplayClock(runId: number): ReplayClock {
  return useMemo(() => new ReplayClock(0, 0), [runId]);
}

export function useClockState(clock: ReplayClock): ClockState {
  return useSyncExternalStore(clock.subscribe, clock.getState);
}

function pathOf(north: { t_s: number[]; values: (number | null)[] } | undefined, east: typeof north): Path | null {
  if (!north || !east || north.t_s.length === 0) return null;
  const d = alignSeries([north, east]);
  return { north: (d[1] as (number | null)[]).map((v) => v ?? NaN), east: (d[2] as (number | null)[]).map((v) => v ?? NaN) };
}

export default function RunReplay(props: {
  run: RunDetail;
  clock: ReplayClock;
  baselineId: number | null;
  target: { north_m: number; east_m: number; radius_m?: number } | null;
}) {
  const { run, clock, baselineId, target } = props;
  const channels = useMemo(() => REPLAY_CHANNELS.filter((c) => run.channels.includes(c)), [run.channels]);
  const main = useRunSeries([run.id], channels, REPLAY_POINTS, run.n_samples > 0);
  const base = useRunSeries(baselineId ? [baselineId] : [], ["north_m", "east_m"], 800);
  const s = main.byRun[run.id];
  const [sp, setSp] = useSearchParams();
  const startT = useRef(decodeView(sp).t);

  const ts = s?.roll_rad?.t_s;
  const t0 = ts?.[0] ?? 0;
  const t1 = ts?.at(-1) ?? 0;
  useEffect(() => {
    if (!ts) return;
    clock.setSpan(t0, t1);
    if (startT.current !== null) {
      const t = startT.current;
      startT.current = null;
      clock.apply((c) => seek(c, t));
    }
  }, [clock, ts, t0, t1]);

  // the animation loop: the clock ignores frames while paused
  useEffect(() => {
    let id = requestAnimationFrame(function frame(now) {
      clock.tick(now);
      id = requestAnimationFrame(frame);
    });
    return () => cancelAnimationFrame(id);
  }, [clock]);

  // the paused time into the URL (replace: no history entry per seek)
  useEffect(() => {
    let timer: ReturnType<typeof setTimeout> | undefined;
    let written: string | null = null;
    const off = clock.subscribe((c) => {
      clearTimeout(timer);
      if (c.playing || !ts) return;
      const v = c.t.toFixed(2);
      if (v === written) return;
      timer = setTimeout(() => {
        written = v;
        const n = currentQuery();
        n.set("t", v);
        setSp(n, { replace: true });
      }, 300);
    });
    return () => {
      off();
      clearTimeout(timer);
    };
  }, [clock, setSp, ts]);

  const path = useMemo(() => pathOf(s?.north_m, s?.east_m), [s?.north_m, s?.east_m]);
  const bs = baselineId ? base.byRun[baselineId] : undefined;
  const bpath = useMemo(() => pathOf(bs?.north_m, bs?.east_m), [bs?.north_m, bs?.east_m]);
  const faultName = (run.fault as { id?: string } | null)?.id ?? "fault";
  const [show3d, setShow3d] = useState(false);

  if (main.error) return <ErrorBox error={main.error} />;
  if (main.loading || !s) return <Loading what="loading the replay" />;
  if (!ts?.length) return <p className="muted">No attitude recorded: nothing to replay.</p>;
  return (
    <div className="replay" data-testid="replay">
      <ReplayBar clock={clock} />
      <div className="replay-views">
        <ReplayPfd clock={clock} series={s} faultName={faultName} />
        {path && <ReplayTrajectory clock={clock} series={s} path={path} baseline={bpath} target={target} />}
      </div>
      <div className="replay-3d no-print">
        <button type="button" data-testid="replay-3d" onClick={() => setShow3d((x) => !x)}>
          {show3d ? "Hide 3D" : "Show 3D (follows the replay)"}
        </button>
        {show3d && <Viewer3D runId={run.id} clock={clock} />}
      </div>
    </div>
  );
}

export function ReplayBar({ clock }: { clock: ReplayClock }) {
  const c = useClockState(clock);
  return (
    <div className="replay-bar no-print" role="group" aria-label="replay">
      <button type="button" className="primary" data-testid="replay-play" onClick={() => clock.apply(toggle)} aria-label={c.playing ? "Pause" : "Play"}>
        {c.playing ? "❚❚ Pause" : "▶ Play"}
      </button>
      <label>
        speed{" "}
        <select data-testid="replay-speed" value={c.speed} onChange={(e) => clock.apply((x) => setSpeed(x, Number(e.target.value)))}>
          {SPEEDS.map((v) => (
            <option key={v} value={v}>
              {v}×
            </option>
          ))}
        </select>
      </label>
      <input
        type="range"
        className="replay-scrub"
        aria-label="replay time"
        data-testid="replay-scrub"
        min={c.t0}
        max={c.t1}
        step={0.02}
        value={c.t}
        onChange={(e) => clock.apply((x) => seek(x, Number(e.target.value)))}
      />
      <span className="replay-time" data-testid="replay-time" data-t={c.t.toFixed(2)}>
        {c.t.toFixed(2)} / {c.t1.toFixed(2)} s
      </span>
    </div>
  );
}

type SeriesMap = Record<string, { t_s: number[]; values: (number | null)[] } | undefined>;

function ReplayPfd({ clock, series, faultName }: { clock: ReplayClock; series: SeriesMap; faultName: string }) {
  const { t } = useClockState(clock);
  const { t_s, values: v } = valuesAt(series, t, "roll_rad");
  const n = (k: string) => v[k] ?? NaN;
  const state: PfdState = {
    t_s: t_s ?? t,
    roll_rad: n("roll_rad"),
    pitch_rad: n("pitch_rad"),
    yaw_rad: n("yaw_rad"),
    airspeed_mps: n("airspeed_mps"),
    alt_agl_m: n("alt_agl_m"),
    climb_rate_mps: -n("vd_mps"),
    mode: flightModeValues[v.mode ?? 0] ?? String(v.mode),
    phase: phaseValues[v.phase ?? 0] ?? String(v.phase),
    gps_satellites: v.gps_satellites ?? 0,
    gps_fix_type: v.gps_fix_type ?? 0,
    active_faults: v.fault_active ? [faultName] : [],
    throttle_norm: v.pos_throttle_norm ?? undefined,
  };
  return <Pfd s={state} />;
}

function ReplayTrajectory(props: {
  clock: ReplayClock;
  series: SeriesMap;
  path: Path;
  baseline: Path | null;
  target: { north_m: number; east_m: number; radius_m?: number } | null;
}) {
  const { clock, series, path, baseline, target } = props;
  const { t } = useClockState(clock);
  const { values: v } = valuesAt({ north_m: series.north_m, east_m: series.east_m, yaw_rad: series.yaw_rad }, t, "north_m");
  const marker = v.north_m !== null && v.east_m !== null ? { north_m: v.north_m, east_m: v.east_m } : null;
  return <Trajectory path={path} baseline={baseline} target={target} marker={marker} headingRad={v.yaw_rad} width={560} height={400} />;
}
