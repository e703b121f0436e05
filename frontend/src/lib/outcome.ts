// Outcome classes of the damage assessment, from the API (the enum is listed from best to worst: its order
// is the severity).
import type { Outcome } from "../api/client";
import { outcomeValues } from "../api/schema";

export const OUTCOMES = outcomeValues;

export const OUTCOME_LABEL: Record<string, string> = {
  nominal: "nominal",
  degraded: "degraded",
  mission_failed: "mission failed",
  lost_control: "lost control",
  error: "run error",
};

// Colour-blind-safe-ish ramp green → amber → orange → red, grey for errors; text colour for contrast.
export const OUTCOME_COLOR: Record<string, { bg: string; fg: string }> = {
  nominal: { bg: "#2e7d32", fg: "#ffffff" },
  degraded: { bg: "#f9a825", fg: "#1b1b1b" },
  mission_failed: { bg: "#ef6c00", fg: "#ffffff" },
  lost_control: { bg: "#c62828", fg: "#ffffff" },
  error: { bg: "#616161", fg: "#ffffff" },
};
const PENDING = { bg: "#37474f", fg: "#cfd8dc" };

export function severity(o: string | null | undefined): number {
  const i = OUTCOMES.findIndex((x: Outcome) => x === o);
  return i < 0 ? -1 : i;
}

/** The worst of several outcomes (what a matrix cell shows when it holds several runs). */
export function worstOutcome(outcomes: (string | null | undefined)[]): string | null {
  let best: string | null = null;
  for (const o of outcomes) if (o && severity(o) > severity(best)) best = o;
  return best;
}

/** Cell colours of an outcome; runs without an outcome yet (queued/running) are neutral. */
export function outcomeColors(o: string | null | undefined): { bg: string; fg: string } {
  return (o && OUTCOME_COLOR[o]) || PENDING;
}

export function outcomeLabel(o: string | null | undefined): string {
  return o ? (OUTCOME_LABEL[o] ?? o) : "—";
}
