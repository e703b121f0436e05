// The campaign matrix (fault × phase → outcome) laid out from the backend's campaign report (its types are
// the API's: CampaignReport, MatrixCell, CellRun).
import type { CampaignReport, CellRun, MatrixCell } from "../api/client";
import { worstOutcome } from "./outcome";

/** One cell of the laid-out matrix: where it is, what it shows, and the report's cell behind it. */
export interface MatrixEntry {
  fault: string;
  phase: string;
  outcome: string | null;
  runs: CellRun[]; // the cell's first runs (the report lists a bounded number)
  nRuns: number;
  done: number;
  cell: MatrixCell | null;
}

/** Rows of the matrix: one per fault, one cell per phase (null when the fault was not run in that phase). */
export function matrixRows(rep: CampaignReport): { fault: string; cells: (MatrixEntry | null)[] }[] {
  return rep.faults.map((fault) => ({
    fault,
    cells: rep.phases.map((phase) => {
      const cell = rep.cells[fault]?.[phase] ?? null;
      const m = rep.matrix[fault]?.[phase];
      if (!cell && m === undefined) return null;
      const runs = cell?.runs ?? [];
      const outcome = m ?? cell?.outcome ?? worstOutcome(runs.map((r) => r.outcome));
      return { fault, phase, outcome, runs, nRuns: cell?.n_runs ?? 0, done: cell?.n_done ?? 0, cell };
    }),
  }));
}

/** Outcome totals over every cell (for the legend). */
export function outcomeTotals(rep: CampaignReport): Record<string, number> {
  const t: Record<string, number> = {};
  for (const f of Object.values(rep.cells))
    for (const c of Object.values(f)) for (const [o, n] of Object.entries(c.outcomes)) t[o] = (t[o] ?? 0) + n;
  return t;
}
