// Live buffers: columnar arrays filled from stream frames, plus derived fault markers and mode bands.
import { RAD2DEG } from "./format";
import type { LiveEvent, LiveFrame } from "../api/client";

export const SERVOS = ["front_left_aileron", "front_right_aileron", "left_ruddervator", "right_ruddervator"] as const;

export const LIVE_COLUMNS = [
  "t",
  "roll",
  "pitch",
  "yaw",
  "p",
  "q",
  "r",
  "airspeed",
  "groundspeed",
  "alt",
  "climb",
  "throttle",
  "north",
  "east",
  // the map's tracks: true, GPS-reported (NaN without a fix), the flight computer's estimate
  "lat",
  "lon",
  "gps_lat",
  "gps_lon",
  "nav_north",
  "nav_east",
  ...SERVOS.map((s) => `servo_${s}`),
] as const;
export type LiveCol = (typeof LIVE_COLUMNS)[number];

export interface LiveBuffers {
  cols: Record<LiveCol, number[]>;
  faultMarks: { t: number; label: string }[];
  detections: { t: number; label: string }[]; // the online detector's `diagnosis` events
  modeChanges: { t: number; mode: string }[];
  phaseChanges: { t: number; phase: string }[];
  lastFaults: string;
  lastMode: string;
  lastPhase: string;
}

export function newBuffers(): LiveBuffers {
  const cols = {} as Record<LiveCol, number[]>;
  for (const c of LIVE_COLUMNS) cols[c] = [];
  return { cols, faultMarks: [], detections: [], modeChanges: [], phaseChanges: [], lastFaults: "", lastMode: "", lastPhase: "" };
}

/** Append frames (angles in degrees, rates in °/s) and note fault onsets and mode/phase changes. */
export function appendFrames(b: LiveBuffers, frames: LiveFrame[], maxPoints = 20_000): void {
  const c = b.cols;
  for (const f of frames) {
    c.t.push(f.t_s);
    c.roll.push(f.roll_rad * RAD2DEG);
    c.pitch.push(f.pitch_rad * RAD2DEG);
    c.yaw.push(f.yaw_rad * RAD2DEG);
    c.p.push(f.p_radps * RAD2DEG);
    c.q.push(f.q_radps * RAD2DEG);
    c.r.push(f.r_radps * RAD2DEG);
    c.airspeed.push(f.airspeed_mps);
    c.groundspeed.push(f.groundspeed_mps);
    c.alt.push(f.alt_agl_m);
    c.climb.push(f.climb_rate_mps);
    c.throttle.push(f.throttle_norm * 100);
    c.north.push(f.north_m);
    c.east.push(f.east_m);
    c.lat.push(f.lat_deg);
    c.lon.push(f.lon_deg);
    c.gps_lat.push(f.gps_lat_deg ?? NaN);
    c.gps_lon.push(f.gps_lon_deg ?? NaN);
    c.nav_north.push(f.nav_north_m ?? NaN);
    c.nav_east.push(f.nav_east_m ?? NaN);
    for (const s of SERVOS) c[`servo_${s}` as LiveCol].push((f.servo_pos_rad?.[s] ?? NaN) * RAD2DEG);
    const faults = (f.active_faults ?? []).join(",");
    if (faults && faults !== b.lastFaults) b.faultMarks.push({ t: f.t_s, label: faults });
    b.lastFaults = faults;
    if (f.mode && f.mode !== b.lastMode) b.modeChanges.push({ t: f.t_s, mode: f.mode });
    b.lastMode = f.mode;
    if (f.phase && f.phase !== b.lastPhase) b.phaseChanges.push({ t: f.t_s, phase: f.phase });
    b.lastPhase = f.phase;
  }
  const extra = c.t.length - maxPoints;
  if (extra > 0) for (const k of LIVE_COLUMNS) c[k].splice(0, extra);
}

/** Record an event from the stream: fault onsets the frames might have missed between decimated frames, detections. */
export function noteEvent(b: LiveBuffers, e: LiveEvent): void {
  if (e.kind === "diagnosis") b.detections.push({ t: e.t_s, label: e.reason || e.name });
  if (e.kind === "fault_onset" && !b.faultMarks.some((m) => Math.abs(m.t - e.t_s) < 0.5)) b.faultMarks.push({ t: e.t_s, label: e.name });
}

export const MODE_COLORS: Record<string, string> = {
  inertial: "rgba(255, 193, 7, 0.13)",
  level_flight: "rgba(244, 67, 54, 0.15)",
  imu_hold: "rgba(156, 39, 176, 0.17)",
};

/** Shaded bands where the flight computer was in a degraded mode (anything but nominal). */
export function modeBands(changes: { t: number; mode: string }[], tEnd: number): { t0: number; t1: number; color: string; label: string }[] {
  const out: { t0: number; t1: number; color: string; label: string }[] = [];
  for (let i = 0; i < changes.length; i++) {
    const m = changes[i];
    const t1 = i + 1 < changes.length ? changes[i + 1].t : tEnd;
    if (m.mode !== "nominal") out.push({ t0: m.t, t1, color: MODE_COLORS[m.mode] ?? "rgba(120,144,156,0.15)", label: m.mode });
  }
  return out;
}
