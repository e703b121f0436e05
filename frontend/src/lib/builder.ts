// The campaign builder's model: form state ⇄ campaign spec (the same spec as `uavsim campaign run`),
// validation against the fault catalog as the operator types, and the run-count preview
// (mirrors sim_worker/campaign/expand.py count_runs). Tested in builder.test.ts.

import type { FaultInfo, FaultParamInfo } from "../api/client";
import { phaseValues } from "../api/schema";

export const PHASES = phaseValues;

export type OnsetKind = "campaign" | "offset" | "offset_random" | "time" | "time_random";

export interface FaultLine {
  key: string;
  random: boolean;
  id: string;
  random_of: string[];
  channelMode: "default" | "pick" | "random";
  channels: string[];
  params: Record<string, string>;
  sweep: Record<string, string>;
  phases: string[] | null;
  onsetKind: OnsetKind;
  onset: string;
  onsetMin: string;
  onsetMax: string;
  duration: string;
}

export interface BuilderState {
  name: string;
  description: string;
  aircraft: string;
  /** a fitted aircraft variant as JSON (a file of `uavsim validate fit --out v.json`); "" for none */
  variant: string;
  mission: string;
  seed: string;
  repetitions: string;
  phases: string[];
  onsetRandom: boolean;
  onset: string;
  onsetMin: string;
  onsetMax: string;
  baselines: boolean;
  pacing: "fast" | "realtime";
  queue: string;
  faults: FaultLine[];
}

export type Errors = Record<string, string>;

let keySeq = 0;
export function newKey(): string {
  keySeq += 1;
  return `f${keySeq}`;
}

export function emptyState(): BuilderState {
  return {
    name: "",
    description: "",
    aircraft: "coyote",
    variant: "",
    mission: "short",
    seed: "1",
    repetitions: "1",
    phases: ["level", "glide"],
    onsetRandom: false,
    onset: "10",
    onsetMin: "2",
    onsetMax: "30",
    baselines: true,
    pacing: "fast",
    queue: "sitl",
    faults: [],
  };
}

export function newFaultLine(id: string): FaultLine {
  return {
    key: newKey(),
    random: false,
    id,
    random_of: [],
    channelMode: "default",
    channels: [],
    params: {},
    sweep: {},
    phases: null,
    onsetKind: "campaign",
    onset: "",
    onsetMin: "",
    onsetMax: "",
    duration: "",
  };
}

/** The reference campaign: every catalog fault at its reference injection, level and glide, baselines. */
export function referenceState(catalog: FaultInfo[]): BuilderState {
  return {
    ...emptyState(),
    name: "reference",
    description: "every catalog fault at its reference injection, in the level and glide phases",
    mission: "reference",
    seed: "0",
    phases: ["level", "glide"],
    faults: catalog.map((f) => newFaultLine(f.id)),
  };
}

/** Parse a number typed in a field; NaN when not a number, null when blank. */
export function parseNum(text: string): number | null {
  const t = text.trim();
  if (t === "") return null;
  const v = Number(t);
  return Number.isFinite(v) ? v : NaN;
}

/** Check one parameter value against its catalog entry; returns an error message or null. */
export function checkParam(p: FaultParamInfo, text: string): string | null {
  const t = text.trim();
  if (t === "") return null; // the catalog default applies
  if (p.type === "choice") {
    return p.choices && !p.choices.includes(t) ? `must be one of ${p.choices.join(", ")}` : null;
  }
  const v = Number(t);
  if (!Number.isFinite(v)) return "must be a number";
  if (p.type === "int" && !Number.isInteger(v)) return "must be a whole number";
  if (p.min !== null && v < p.min) return `${v} is below the minimum ${p.min}`;
  if (p.max !== null && v > p.max) return `${v} is above the maximum ${p.max}`;
  return null;
}

export function parseList(text: string): string[] {
  return text
    .split(/[,;\s]+/)
    .map((s) => s.trim())
    .filter(Boolean);
}

function paramValue(p: FaultParamInfo, text: string): number | string {
  return p.type === "choice" ? text.trim() : Number(text.trim());
}

/** Number of sweep combinations of a line (1 without a sweep). */
export function sweepCombinations(line: FaultLine): number {
  let n = 1;
  for (const text of Object.values(line.sweep)) {
    const k = parseList(text).length;
    if (k > 0) n *= k;
  }
  return n;
}

/** How many runs the campaign expands into (same rule as the backend's count_runs). */
export function countRuns(s: BuilderState): number {
  const reps = Math.max(1, Math.floor(Number(s.repetitions) || 1));
  let n = 0;
  for (const line of s.faults) {
    const absolute = line.onsetKind === "time" || line.onsetKind === "time_random";
    const phases = absolute ? 1 : (line.phases ?? s.phases).length;
    n += phases * sweepCombinations(line);
  }
  return reps * (n + (s.baselines ? 1 : 0));
}

function catalogOf(catalog: FaultInfo[]): Map<string, FaultInfo> {
  return new Map(catalog.map((f) => [f.id, f]));
}

/** Validate the whole form; keys are spec paths (`faults[0].params.gain_x`) as the backend names them. */
export function validate(s: BuilderState, catalog: FaultInfo[]): Errors {
  const e: Errors = {};
  const cat = catalogOf(catalog);
  if (!s.name.trim()) e.name = "a campaign needs a name";
  else if (s.name.length > 200) e.name = "at most 200 characters";
  const seed = parseNum(s.seed);
  if (seed === null || Number.isNaN(seed) || !Number.isInteger(seed) || seed < 0) e.seed = "a whole number ≥ 0";
  // a browser number keeps 53 bits: a larger seed would be sent with other digits (the API and CLI take it)
  else if (seed > Number.MAX_SAFE_INTEGER) e.seed = `at most ${Number.MAX_SAFE_INTEGER} here (larger: API or CLI)`;
  const reps = parseNum(s.repetitions);
  if (reps === null || Number.isNaN(reps) || !Number.isInteger(reps) || reps < 1 || reps > 1000)
    e.repetitions = "a whole number from 1 to 1000";
  if (!s.phases.length) e.phases = "pick at least one phase";
  if (s.variant.trim()) {
    const v = parseVariant(s.variant);
    if (typeof v === "string") e.variant = v;
  }
  checkOnset(e, "onset_offset_s", s.onsetRandom, s.onset, s.onsetMin, s.onsetMax);
  if (!s.faults.length && !s.baselines) e.faults = "add a fault (or keep the baselines)";
  s.faults.forEach((line, i) => {
    const at = `faults[${i}]`;
    const ids = line.random ? line.random_of : [line.id];
    if (line.random && line.random_of.length === 0) e[`${at}.random_of`] = "pick at least one fault to draw from";
    for (const id of ids) if (!cat.has(id)) e[`${at}.id`] = `unknown fault ${id}`;
    const f = line.random ? undefined : cat.get(line.id);
    if (f) {
      for (const p of f.params) {
        const msg = checkParam(p, line.params[p.name] ?? "");
        if (msg) e[`${at}.params.${p.name}`] = msg;
        const sw = line.sweep[p.name];
        if (sw !== undefined && sw.trim() !== "") {
          const vals = parseList(sw);
          const bad = vals.map((v) => checkParam(p, v)).find((m) => m);
          if (bad) e[`${at}.sweep.${p.name}`] = bad;
        }
      }
      if (line.channelMode === "pick") {
        if (!line.channels.length) e[`${at}.channels`] = "pick at least one channel";
        const wrong = line.channels.filter((c) => !f.channels.allowed.includes(c));
        if (wrong.length) e[`${at}.channels`] = `not a channel of ${f.id}: ${wrong.join(", ")}`;
      }
    }
    if (line.phases !== null && line.phases.length === 0) e[`${at}.phases`] = "pick at least one phase";
    if (line.onsetKind === "offset" || line.onsetKind === "offset_random")
      checkOnset(e, `${at}.onset_offset_s`, line.onsetKind === "offset_random", line.onset, line.onsetMin, line.onsetMax);
    if (line.onsetKind === "time" || line.onsetKind === "time_random")
      checkOnset(e, `${at}.onset_time_s`, line.onsetKind === "time_random", line.onset, line.onsetMin, line.onsetMax);
    if (line.duration.trim() !== "") {
      const d = parseNum(line.duration);
      if (d === null || Number.isNaN(d) || d <= 0) e[`${at}.duration_s`] = "a duration > 0 s, or blank for permanent";
    }
  });
  return e;
}

function checkOnset(e: Errors, key: string, random: boolean, v: string, lo: string, hi: string): void {
  if (!random) {
    const x = parseNum(v);
    if (x === null || Number.isNaN(x) || x < 0) e[key] = "a time ≥ 0 s";
    return;
  }
  const a = parseNum(lo);
  const b = parseNum(hi);
  if (a === null || Number.isNaN(a) || a < 0) e[key] = "min: a time ≥ 0 s";
  else if (b === null || Number.isNaN(b) || b < a) e[key] = "max must be ≥ min";
}

function onsetValue(random: boolean, v: string, lo: string, hi: string): number | { min: number; max: number } {
  return random ? { min: Number(lo), max: Number(hi) } : Number(v);
}

/**
 * A pasted aircraft variant (docs/flights.md §11): the object, or what is wrong with it in one line. The
 * scales' names and bounds are the server's to check (its 422 names the field).
 */
export function parseVariant(text: string): Record<string, unknown> | string {
  let v: unknown;
  try {
    v = JSON.parse(text);
  } catch {
    return "not JSON (paste the variant file written with uavsim validate fit --out v.json)";
  }
  if (!v || typeof v !== "object" || Array.isArray(v)) return "a variant is an object: {variant, base, scales}";
  const o = v as Record<string, unknown>;
  if (typeof o.variant !== "string" || !o.variant) return "the variant needs its name (variant)";
  if (o.scales !== undefined && (typeof o.scales !== "object" || o.scales === null || Array.isArray(o.scales)))
    return "scales: an object of name → scale";
  return o;
}

/** The campaign spec (JSON) of a valid form. */
export function toSpec(s: BuilderState, catalog: FaultInfo[]): Record<string, unknown> {
  const cat = catalogOf(catalog);
  const spec: Record<string, unknown> = {
    name: s.name.trim(),
    description: s.description,
    aircraft: s.aircraft,
    ...(s.variant.trim() && typeof parseVariant(s.variant) !== "string" ? { variant: parseVariant(s.variant) } : {}),
    mission: s.mission,
    seed: Number(s.seed),
    repetitions: Number(s.repetitions),
    phases: [...s.phases],
    onset_offset_s: onsetValue(s.onsetRandom, s.onset, s.onsetMin, s.onsetMax),
    baselines: s.baselines,
    execution: { pacing: s.pacing },
    faults: s.faults.map((line) => {
      const out: Record<string, unknown> = {};
      if (line.random) out.random_of = [...line.random_of];
      else out.id = line.id;
      if (line.channelMode === "random") out.channels = "random";
      else if (line.channelMode === "pick") out.channels = [...line.channels];
      const f = line.random ? undefined : cat.get(line.id);
      const params: Record<string, number | string> = {};
      const sweep: Record<string, (number | string)[]> = {};
      for (const p of f?.params ?? []) {
        const sw = (line.sweep[p.name] ?? "").trim();
        if (sw) sweep[p.name] = parseList(sw).map((v) => paramValue(p, v));
        else if ((line.params[p.name] ?? "").trim() !== "") params[p.name] = paramValue(p, line.params[p.name]);
      }
      if (Object.keys(params).length) out.params = params;
      if (Object.keys(sweep).length) out.sweep = sweep;
      if (line.phases !== null) out.phases = [...line.phases];
      if (line.onsetKind === "offset" || line.onsetKind === "offset_random")
        out.onset_offset_s = onsetValue(line.onsetKind === "offset_random", line.onset, line.onsetMin, line.onsetMax);
      if (line.onsetKind === "time" || line.onsetKind === "time_random")
        out.onset_time_s = onsetValue(line.onsetKind === "time_random", line.onset, line.onsetMin, line.onsetMax);
      if (line.duration.trim() !== "") out.duration_s = Number(line.duration);
      return out;
    }),
  };
  return spec;
}

type Range = number | { min: number; max: number } | null | undefined;
function rangeFields(r: Range): { random: boolean; v: string; lo: string; hi: string } {
  if (r === null || r === undefined) return { random: false, v: "", lo: "", hi: "" };
  if (typeof r === "number") return { random: false, v: String(r), lo: "", hi: "" };
  return { random: true, v: "", lo: String(r.min), hi: String(r.max) };
}

/** Form state from a stored spec (clone / edit a copy). */
export function fromSpec(spec: Record<string, unknown>, queue = "sitl"): BuilderState {
  const s = emptyState();
  s.name = String(spec.name ?? "");
  s.description = String(spec.description ?? "");
  s.aircraft = String(spec.aircraft ?? "coyote");
  s.variant = spec.variant && typeof spec.variant === "object" ? JSON.stringify(spec.variant, null, 2) : "";
  s.mission = typeof spec.mission === "string" ? spec.mission : "reference";
  s.seed = String(spec.seed ?? 0);
  s.repetitions = String(spec.repetitions ?? 1);
  s.phases = Array.isArray(spec.phases) ? (spec.phases as string[]) : s.phases;
  const on = rangeFields(spec.onset_offset_s as Range);
  s.onsetRandom = on.random;
  s.onset = on.v || "10";
  s.onsetMin = on.lo || "2";
  s.onsetMax = on.hi || "30";
  s.baselines = spec.baselines !== false;
  const ex = (spec.execution ?? {}) as { pacing?: string };
  s.pacing = ex.pacing === "realtime" ? "realtime" : "fast";
  s.queue = queue;
  const faults = Array.isArray(spec.faults) ? (spec.faults as Record<string, unknown>[]) : [];
  s.faults = faults.map((f) => {
    const line = newFaultLine(String(f.id ?? ""));
    if (Array.isArray(f.random_of) && f.random_of.length) {
      line.random = true;
      line.random_of = f.random_of as string[];
      line.id = "";
    }
    if (f.channels === "random") line.channelMode = "random";
    else if (Array.isArray(f.channels)) {
      line.channelMode = "pick";
      line.channels = f.channels as string[];
    }
    for (const [k, v] of Object.entries((f.params ?? {}) as Record<string, unknown>)) line.params[k] = String(v);
    for (const [k, v] of Object.entries((f.sweep ?? {}) as Record<string, unknown[]>)) line.sweep[k] = v.join(", ");
    line.phases = Array.isArray(f.phases) ? (f.phases as string[]) : null;
    if (f.onset_time_s !== null && f.onset_time_s !== undefined) {
      const r = rangeFields(f.onset_time_s as Range);
      line.onsetKind = r.random ? "time_random" : "time";
      Object.assign(line, { onset: r.v, onsetMin: r.lo, onsetMax: r.hi });
    } else if (f.onset_offset_s !== null && f.onset_offset_s !== undefined) {
      const r = rangeFields(f.onset_offset_s as Range);
      line.onsetKind = r.random ? "offset_random" : "offset";
      Object.assign(line, { onset: r.v, onsetMin: r.lo, onsetMax: r.hi });
    }
    line.duration = f.duration_s === null || f.duration_s === undefined ? "" : String(f.duration_s);
    return line;
  });
  return s;
}
