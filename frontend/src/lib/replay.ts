// The replay clock of a finished run: pure state transitions (play, pause, speed, seek, advance by wall
// time, stop at the end) and the sample lookup that drives the displays from the stored series.

export const SPEEDS = [0.25, 0.5, 1, 2, 5, 10, 20, 50] as const;

export interface ClockState {
  /** replay time (s, run time) */
  t: number;
  playing: boolean;
  /** run seconds per wall second */
  speed: number;
  /** the run's time span */
  t0: number;
  t1: number;
}

function clamp(t: number, lo: number, hi: number): number {
  return Number.isFinite(t) ? Math.min(hi, Math.max(lo, t)) : lo;
}

export function initClock(t0: number, t1: number, t = t0): ClockState {
  const hi = Math.max(t0, t1);
  return { t: clamp(t, t0, hi), playing: false, speed: 1, t0, t1: hi };
}

/** Start playing; from the start again when the replay had reached the end. */
export function play(s: ClockState): ClockState {
  return { ...s, playing: true, t: s.t >= s.t1 ? s.t0 : s.t };
}

export function pause(s: ClockState): ClockState {
  return { ...s, playing: false };
}

export function toggle(s: ClockState): ClockState {
  return s.playing ? pause(s) : play(s);
}

/** Jump to `t`, clamped to the run's span; playing or paused as before. */
export function seek(s: ClockState, t: number): ClockState {
  return { ...s, t: clamp(t, s.t0, s.t1) };
}

/** A speed from SPEEDS (anything else is refused and the speed kept). */
export function setSpeed(s: ClockState, speed: number): ClockState {
  return (SPEEDS as readonly number[]).includes(speed) ? { ...s, speed } : s;
}

/** The clock after `wallS` seconds of wall time: moves only while playing, stops (paused) at the end. */
export function advance(s: ClockState, wallS: number): ClockState {
  if (!s.playing || !(wallS > 0)) return s;
  const t = s.t + wallS * s.speed;
  if (t >= s.t1) return { ...s, t: s.t1, playing: false };
  return { ...s, t };
}

/** Index of the last sample at or before `t` (sample and hold: the display shows stored values); 0 before the first. */
export function sampleIndex(ts: ArrayLike<number>, t: number): number {
  let lo = 0;
  let hi = ts.length - 1;
  if (hi < 0) return -1;
  if (t < ts[0]) return 0;
  while (lo < hi) {
    const mid = (lo + hi + 1) >> 1;
    if (ts[mid] <= t) lo = mid;
    else hi = mid - 1;
  }
  return lo;
}

type Listener = (s: ClockState) => void;

/**
 * The clock as a small store (subscribe/getState) so only the displays that follow it re-render; `tick(nowMs)`
 * advances by the wall time since the previous tick (the page calls it from requestAnimationFrame).
 */
export class ReplayClock {
  private s: ClockState;
  private last: number | null = null;
  private listeners = new Set<Listener>();

  constructor(t0: number, t1: number, t = t0) {
    this.s = initClock(t0, t1, t);
  }

  getState = (): ClockState => this.s;

  subscribe = (fn: Listener): (() => void) => {
    this.listeners.add(fn);
    return () => {
      this.listeners.delete(fn);
    };
  };

  private set(next: ClockState): void {
    if (next === this.s) return;
    this.s = next;
    for (const fn of this.listeners) fn(next);
  }

  /** Apply a transition (play, pause, seek, setSpeed...); the wall-time reference restarts. */
  apply(f: (s: ClockState) => ClockState): void {
    this.last = null;
    this.set(f(this.s));
  }

  /** One animation frame at wall time `nowMs`. */
  tick(nowMs: number): void {
    if (!this.s.playing) {
      this.last = null;
      return;
    }
    const dt = this.last === null ? 0 : (nowMs - this.last) / 1000;
    this.last = nowMs;
    // a tab in the background gets no frames: do not jump ahead by the whole pause when it comes back
    this.set(advance(this.s, Math.min(dt, 0.25)));
  }

  /** The run's span changed (series loaded): keep the time within it. */
  setSpan(t0: number, t1: number): void {
    const hi = Math.max(t0, t1);
    if (t0 === this.s.t0 && hi === this.s.t1) return;
    this.set({ ...this.s, t0, t1: hi, t: clamp(this.s.t, t0, hi) });
  }
}

/**
 * Every channel's stored value at replay time `t` (sample and hold, each channel on its own stamps), and the
 * stamp of the sample shown for `timeOf` (so a display can say which stored sample it is).
 */
export function valuesAt(
  series: Record<string, { t_s: number[]; values: (number | null)[] } | undefined>,
  t: number,
  timeOf: string,
): { t_s: number | null; values: Record<string, number | null> } {
  const values: Record<string, number | null> = {};
  let stamp: number | null = null;
  for (const [name, s] of Object.entries(series)) {
    if (!s || s.t_s.length === 0) {
      values[name] = null;
      continue;
    }
    const i = sampleIndex(s.t_s, t);
    values[name] = s.values[i] ?? null;
    if (name === timeOf) stamp = s.t_s[i];
  }
  return { t_s: stamp, values };
}
