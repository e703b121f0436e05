// Maths of the primary flight display: pure functions, tested in pfd.test.ts.
import { RAD2DEG } from "./format";

/** Angle in degrees wrapped to [0, 360). */
export function wrap360(deg: number): number {
  const w = deg % 360;
  return w < 0 ? w + 360 : w;
}

/** Angle in degrees wrapped to (-180, 180]. */
export function wrap180(deg: number): number {
  const w = wrap360(deg);
  return w > 180 ? w - 360 : w;
}

/** Heading in whole degrees (0..359) from a yaw angle in radians (NED: yaw = heading). */
export function headingDeg(yawRad: number): number {
  return Math.round(wrap360(yawRad * RAD2DEG)) % 360;
}

/**
 * Horizon transform of the attitude indicator: the sky/ground group is rotated by -roll about the centre
 * and shifted down by pitch * pxPerDeg (nose up: the horizon goes down).
 */
export function horizonTransform(rollRad: number, pitchRad: number, pxPerDeg: number): { rotateDeg: number; shiftPx: number } {
  return { rotateDeg: -rollRad * RAD2DEG, shiftPx: pitchRad * RAD2DEG * pxPerDeg };
}

/** Pitch-ladder rungs (degrees) to draw around the current pitch: every `step` within ±`span`. */
export function pitchLadder(pitchDeg: number, span = 25, step = 5): number[] {
  const out: number[] = [];
  const lo = Math.ceil((pitchDeg - span) / step) * step;
  for (let p = lo; p <= pitchDeg + span; p += step) if (p !== 0 && p >= -90 && p <= 90) out.push(p);
  return out;
}

export const ROLL_SCALE_TICKS = [-60, -45, -30, -20, -10, 0, 10, 20, 30, 45, 60];

/** Tick values of a vertical tape (airspeed, altitude) visible around `value`, every `step`. */
export function tapeTicks(value: number, halfRange: number, step: number, min = -Infinity): number[] {
  const out: number[] = [];
  const lo = Math.max(Math.ceil((value - halfRange) / step) * step, Math.ceil(min / step) * step);
  for (let v = lo; v <= value + halfRange + 1e-9; v += step) out.push(Math.round(v * 1000) / 1000);
  return out;
}

/** Screen offset (px, positive downwards) of tape value `v` when the tape is centred on `value`. */
export function tapeOffset(v: number, value: number, pxPerUnit: number): number {
  return (value - v) * pxPerUnit;
}

/** Heading-tape ticks (degrees, wrapped) around `hdg` with their offset in degrees from `hdg`. */
export function headingTicks(hdg: number, halfRange = 40, step = 10): { deg: number; offset: number }[] {
  const out: { deg: number; offset: number }[] = [];
  const lo = Math.ceil((hdg - halfRange) / step) * step;
  for (let d = lo; d <= hdg + halfRange; d += step) out.push({ deg: wrap360(d), offset: d - hdg });
  return out;
}

export function headingLabel(deg: number): string {
  const names: Record<number, string> = { 0: "N", 90: "E", 180: "S", 270: "W" };
  return names[deg] ?? String(deg / 10).padStart(2, "0");
}

/** GPS fix type (MAVLink GPS_FIX_TYPE) as text. */
export function fixLabel(fix: number): string {
  return ["no GPS", "no fix", "2D fix", "3D fix", "DGPS", "RTK float", "RTK fixed"][fix] ?? `fix ${fix}`;
}

/** Vertical-speed indicator needle: climb rate (m/s) → offset, non-linear so small rates are readable. */
export function vsiOffset(climbMps: number, halfHeightPx: number, fullScaleMps = 20): number {
  const x = Math.max(-1, Math.min(1, climbMps / fullScaleMps));
  return -Math.sign(x) * Math.sqrt(Math.abs(x)) * halfHeightPx;
}
