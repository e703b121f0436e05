// The campaign matrix (fault × phase → outcome) from the backend's campaign report.
import { worstOutcome } from "./outcome";

export interface CellRun {
  run_id: number;
  status: string;
  outcome: string | null;
  params?: Record<string, unknown>;
}
export interface Cell {
  outcome: string | null;
  outcomes: Record<string, number>;
  runs: CellRun[];
  figures: Record<string, { min: number; max: number; mean: number }>;
}
export interface CampaignReport {
  campaign_id: number;
  name: string;
  status: string;
  faults: string[];
  phases: string[];
  matrix: Record<string, Record<string, string | null>>;
  cells: Record<string, Record<string, Cell>>;
  baselines: { run_id: number; key: string; status: string; outcome: string | null; metrics: Record<string, unknown> | null }[];
  progress?: Record<string, unknown>;
}

export interface MatrixCell {
  fault: string;
  phase: string;
  outcome: string | null;
  runs: CellRun[];
  done: number;
  cell: Cell | null;
}

/** Rows of the matrix: one per fault, one cell per phase (null when the fault was not run in that phase). */
export function matrixRows(rep: CampaignReport): { fault: string; cells: (MatrixCell | null)[] }[] {
  return rep.faults.map((fault) => ({
    fault,
    cells: rep.phases.map((phase) => {
      const cell = rep.cells?.[fault]?.[phase] ?? null;
      const m = rep.matrix?.[fault]?.[phase];
      if (!cell && m === undefined) return null;
      const runs = cell?.runs ?? [];
      const outcome = m ?? cell?.outcome ?? worstOutcome(runs.map((r) => r.outcome));
      return { fault, phase, outcome, runs, done: runs.filter((r) => r.outcome).length, cell };
    }),
  }));
}

/** Outcome totals over every cell (for the legend). */
export function outcomeTotals(rep: CampaignReport): Record<string, number> {
  const t: Record<string, number> = {};
  for (const f of Object.values(rep.cells ?? {}))
    for (const c of Object.values(f)) for (const [o, n] of Object.entries(c.outcomes ?? {})) t[o] = (t[o] ?? 0) + n;
  return t;
}
