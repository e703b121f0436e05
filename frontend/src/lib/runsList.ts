// The runs list's state, kept in the page URL: filters, sort and page, parsed and bounded here (a hand-edited
// or stale link falls back to defaults, never to a request the API refuses).
import type { Schemas } from "../api/client";
import { outcomeValues, phaseValues, runSortValues, runStatusValues, sortOrderValues } from "../api/schema";

export const PAGE_SIZES = [25, 50, 100, 200] as const;
const DEFAULT_SIZE = 50;
const MAX_PAGE = 1_000_000;

export interface RunsListState {
  campaign: number | null;
  faultQ: string; // part of a fault id
  faultId: string; // an exact id or "baseline" (links from other pages)
  phase: Schemas["Phase"] | "";
  outcome: Schemas["Outcome"] | "";
  status: Schemas["RunStatus"] | "";
  sort: Schemas["RunSort"];
  order: Schemas["SortOrder"];
  page: number; // 1-based
  size: number;
}

function oneOf<T extends string>(v: string | null, allowed: readonly T[]): T | "" {
  return v !== null && (allowed as readonly string[]).includes(v) ? (v as T) : "";
}

function intIn(v: string | null, lo: number, hi: number): number | null {
  if (v === null || !/^\d{1,10}$/.test(v)) return null;
  const n = Number(v);
  return n >= lo && n <= hi ? n : null;
}

/** The state a URL's query holds; anything unknown or out of range is the default. */
export function parseRunsList(sp: URLSearchParams): RunsListState {
  const size = intIn(sp.get("size"), 1, 1000);
  return {
    campaign: intIn(sp.get("campaign_id"), 1, 2_147_483_647),
    faultQ: (sp.get("fault_q") ?? "").replace(/[\x00-\x1f\x7f]/g, "").slice(0, 100),
    faultId: (sp.get("fault_id") ?? "").replace(/[\x00-\x1f\x7f]/g, "").slice(0, 100),
    phase: oneOf(sp.get("phase"), phaseValues),
    outcome: oneOf(sp.get("outcome"), outcomeValues),
    status: oneOf(sp.get("status"), runStatusValues),
    sort: oneOf(sp.get("sort"), runSortValues) || "id",
    order: oneOf(sp.get("order"), sortOrderValues) || "asc",
    page: intIn(sp.get("page"), 1, MAX_PAGE) ?? 1,
    size: size !== null && (PAGE_SIZES as readonly number[]).includes(size) ? size : DEFAULT_SIZE,
  };
}

/** The URL query of a state, defaults left out (short, shareable links). */
export function runsListQuery(s: RunsListState): URLSearchParams {
  const q = new URLSearchParams();
  if (s.campaign !== null) q.set("campaign_id", String(s.campaign));
  if (s.faultQ) q.set("fault_q", s.faultQ);
  if (s.faultId) q.set("fault_id", s.faultId);
  if (s.phase) q.set("phase", s.phase);
  if (s.outcome) q.set("outcome", s.outcome);
  if (s.status) q.set("status", s.status);
  if (s.sort !== "id") q.set("sort", s.sort);
  if (s.order !== "asc") q.set("order", s.order);
  if (s.page !== 1) q.set("page", String(s.page));
  if (s.size !== DEFAULT_SIZE) q.set("size", String(s.size));
  return q;
}

/** The runs list of one campaign report cell: its campaign, fault and phase (a cell without a phase, `-`,
 * lists the fault's runs of every phase). */
export function cellRunsHref(campaign: number, fault: string, phase: string): string {
  const base = parseRunsList(new URLSearchParams());
  const p = oneOf(phase, phaseValues);
  return `/runs?${runsListQuery({ ...base, campaign, faultId: fault, phase: p })}`;
}

/** A change of filters or page size starts again at page 1; a page change keeps the rest. */
export function updateRunsList(s: RunsListState, change: Partial<RunsListState>): RunsListState {
  const resets = Object.keys(change).some((k) => k !== "page");
  return { ...s, ...change, page: change.page ?? (resets ? 1 : s.page) };
}

/** Clicking a column header: sort on it ascending, or flip the direction when it is already the sort. */
export function toggleSort(s: RunsListState, column: Schemas["RunSort"]): RunsListState {
  const order: Schemas["SortOrder"] = s.sort === column && s.order === "asc" ? "desc" : "asc";
  return updateRunsList(s, { sort: column, order });
}

/** The API query of a state (GET /api/v1/runs). */
export function apiQuery(s: RunsListState) {
  return {
    campaign_id: s.campaign ?? undefined,
    fault_q: s.faultQ || undefined,
    fault_id: s.faultId || undefined,
    phase: s.phase || undefined,
    outcome: s.outcome || undefined,
    status: s.status || undefined,
    sort: s.sort,
    order: s.order,
    offset: (s.page - 1) * s.size,
    limit: s.size,
  };
}

export function pageCount(total: number, size: number): number {
  return Math.max(1, Math.ceil(total / size));
}
