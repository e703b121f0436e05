// Shaping the damage analysis for display (docs/diagnosis.md): the judgement's top classes, a confusion matrix.
import type { CampaignDiagnosis } from "../api/client";

/** The `n` most probable classes, most probable first (ties by name, so the order is stable). */
export function topProbabilities(p: Record<string, number> | undefined, n = 5): [string, number][] {
  return Object.entries(p ?? {})
    .filter(([, v]) => v > 0)
    .sort((a, b) => b[1] - a[1] || a[0].localeCompare(b[0]))
    .slice(0, n);
}

export interface Confusion {
  truths: string[];
  judged: string[];
  count: (truth: string, judged: string) => number;
  total: number;
}

/** Rows: true modes; columns: the judged ones (the true modes first, in the same order, then the others, `none` last). */
export function confusion(m: CampaignDiagnosis["confusion_mode"]): Confusion {
  const truths = Object.keys(m).sort();
  const others = new Set<string>();
  for (const row of Object.values(m)) for (const j of Object.keys(row)) if (!truths.includes(j)) others.add(j);
  const rest = [...others].filter((j) => j !== "none").sort();
  const judged = [...truths, ...rest, ...(others.has("none") ? ["none"] : [])];
  let total = 0;
  for (const row of Object.values(m)) for (const v of Object.values(row)) total += v;
  return { truths, judged, count: (t, j) => m[t]?.[j] ?? 0, total };
}

/** A fraction as a percentage, or a dash when there is nothing to score. */
export function pct(v: number | null | undefined, digits = 1): string {
  return v == null ? "—" : `${(100 * v).toFixed(digits)} %`;
}
