// Time-series helpers for the analysis panels: per-channel decimated series joined onto one time base.
import type uPlot from "uplot";
import type { Schemas } from "../api/client";

export type Series = Schemas["SeriesOut"];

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
