// Time-series helpers for the analysis panels: per-channel decimated series joined onto one time base.
import type uPlot from "uplot";
import type { Schemas } from "../api/client";

export type Series = Schemas["SeriesOut"];
export type PackedArray = Schemas["PackedArray"];

/**
 * A packed array's values (GET /runs/{id}/timeseries/packed): `(k * mul) / div` with `k` the running sum of
 * `dk`, the same double the JSON form sends (integers below 2^53 add exactly); or `v` as it is.
 */
export function unpackArray(a: PackedArray): (number | null)[] {
  if (a.dk === null) return a.v ?? [];
  const out = new Array<number>(a.dk.length);
  let k = 0;
  for (let i = 0; i < a.dk.length; i++) {
    k += a.dk[i];
    out[i] = (k * a.mul) / a.div;
  }
  return out;
}

/** A packed channel as the JSON form's series. */
export function unpackSeries(p: Schemas["PackedSeries"]): Series {
  return { t_s: unpackArray(p.t_s).map((t) => t ?? Number.NaN), values: unpackArray(p.values) };
}

/**
 * Outer-join several (t, v) series onto the union of their time stamps; a series has null where it has no
 * sample (uPlot draws across with spanGaps). `scale` converts units (e.g. rad → deg).
 */
export function joinSeries(list: (Series | undefined)[], scale: number[] = []): uPlot.AlignedData {
  const times = new Set<number>();
  for (const s of list) if (s) for (const t of s.t_s) times.add(t);
  const xs = Float64Array.from(times).sort();
  const index = new Map<number, number>();
  xs.forEach((t, i) => index.set(t, i));
  const ys = list.map((s, k) => {
    const col: (number | null)[] = new Array(xs.length).fill(null);
    if (s) {
      const f = scale[k] ?? 1;
      for (let i = 0; i < s.t_s.length; i++) {
        const v = s.values[i];
        col[index.get(s.t_s[i])!] = v === null || v === undefined ? null : v * f;
      }
    }
    return col;
  });
  const data: uPlot.AlignedData = [Array.from(xs), ...ys];
  return data;
}

/**
 * An angle series made continuous: a step of more than half a turn between samples is taken as a wrap
 * (heading from 359° to 1° is +2°, not −358°), so a plot draws no walls. Nulls are kept and do not reset it.
 */
export function unwrapSeries(s: Series | undefined, period = 2 * Math.PI): Series | undefined {
  if (!s) return s;
  const out: (number | null)[] = new Array(s.values.length);
  let prev: number | null = null;
  let offset = 0;
  for (let i = 0; i < s.values.length; i++) {
    const v = s.values[i];
    if (v === null || v === undefined) {
      out[i] = null;
      continue;
    }
    if (prev !== null) offset -= period * Math.round((v + offset - prev) / period);
    out[i] = v + offset;
    prev = out[i];
  }
  return { ...s, values: out };
}

/**
 * Several (t, v) series on one shared time base, the union of their stamps, each series interpolated linearly
 * (or held, for `hold[k]`: codes and counts) at the other series' stamps within its own span. Each channel is
 * decimated on its own stamps; aligned this way, the readout at any cursor position has a value for every
 * series, and the drawn lines are the same (an interpolated point lies on the segment). Null outside a series'
 * span and next to a null sample (a gap stays a gap). `scale` converts units.
 */
export function alignSeries(list: (Series | undefined)[], scale: number[] = [], hold: boolean[] = []): uPlot.AlignedData {
  const times = new Set<number>();
  for (const s of list) if (s) for (const t of s.t_s) times.add(t);
  const xs = Float64Array.from(times).sort();
  const ys = list.map((s, k) => {
    const col: (number | null)[] = new Array(xs.length).fill(null);
    if (!s || s.t_s.length === 0) return col;
    const f = scale[k] ?? 1;
    const t = s.t_s;
    const v = s.values;
    const last = t.length - 1;
    let j = 0;
    for (let i = 0; i < xs.length; i++) {
      const x = xs[i];
      if (x < t[0] || x > t[last]) continue;
      while (j < last && t[j + 1] <= x) j++;
      const v0 = v[j];
      if (t[j] === x || hold[k]) {
        col[i] = v0 === null || v0 === undefined ? null : v0 * f;
        continue;
      }
      const v1 = v[j + 1];
      if (v0 === null || v0 === undefined || v1 === null || v1 === undefined) continue;
      col[i] = (v0 + ((v1 - v0) * (x - t[j])) / (t[j + 1] - t[j])) * f;
    }
    return col;
  });
  return [Array.from(xs), ...ys];
}

