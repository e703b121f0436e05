// Layout of the run's event timeline: a readable time axis and event labels that do not overlap.

/** A tick step of 1, 2 or 5 × 10^k giving about `target` ticks over `span`. */
export function niceStep(span: number, target = 8): number {
  if (!(span > 0)) return 1;
  const raw = span / target;
  const mag = 10 ** Math.floor(Math.log10(raw));
  const m = raw / mag;
  return (m <= 1 ? 1 : m <= 2 ? 2 : m <= 5 ? 5 : 10) * mag;
}

/**
 * The lane (row) of each label so that labels in one lane do not overlap: labels taken left to right, each into
 * the first lane whose last label ends before it starts (plus `gap`); -1 when all `lanes` are taken (the event
 * keeps its mark and tooltip).
 */
export function assignLanes(xs: number[], widths: number[], lanes: number, gap = 4): number[] {
  const order = xs.map((_, i) => i).sort((a, b) => xs[a] - xs[b]);
  const ends: number[] = new Array(lanes).fill(-Infinity);
  const out: number[] = new Array(xs.length).fill(-1);
  for (const i of order) {
    const lane = ends.findIndex((end) => end + gap <= xs[i]);
    if (lane >= 0) {
      out[i] = lane;
      ends[lane] = xs[i] + widths[i];
    }
  }
  return out;
}
