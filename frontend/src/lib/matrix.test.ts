import { describe, expect, it } from "vitest";
import type { CampaignReport } from "../api/client";
import { matrixRows, outcomeTotals } from "./matrix";

const progress = { total: 5, pending: 0, queued: 0, running: 0, completed: 5, failed: 0, cancelled: 0, done: 5, outcomes: {} };

const rep: CampaignReport = {
  campaign_id: 1,
  name: "x",
  status: "completed",
  progress,
  faults: ["gps.spoofing", "servo.damage"],
  phases: ["level", "glide"],
  matrix: { "gps.spoofing": { level: "mission_failed", glide: "degraded" }, "servo.damage": { level: "nominal" } },
  cells: {
    "gps.spoofing": {
      level: { outcome: "mission_failed", outcomes: { mission_failed: 1, nominal: 1 }, n_runs: 2, n_done: 2, runs: [{ run_id: 2, status: "completed", outcome: "mission_failed", params: null }, { run_id: 3, status: "completed", outcome: "nominal", params: null }], figures: {} },
      glide: { outcome: "degraded", outcomes: { degraded: 1 }, n_runs: 1, n_done: 1, runs: [{ run_id: 4, status: "completed", outcome: "degraded", params: null }], figures: {} },
    },
    // the report lists a cell's first runs only: this one has 3, of which 2 have an outcome
    "servo.damage": { level: { outcome: "nominal", outcomes: { nominal: 2 }, n_runs: 3, n_done: 2, runs: [{ run_id: 5, status: "completed", outcome: "nominal", params: null }], figures: {} } },
  },
  n_baselines: 0,
  baselines: [],
};

describe("campaign matrix", () => {
  it("lays out fault × phase with empty cells where a fault was not run", () => {
    const rows = matrixRows(rep);
    expect(rows.map((r) => r.fault)).toEqual(["gps.spoofing", "servo.damage"]);
    expect(rows[0].cells.map((c) => c?.outcome)).toEqual(["mission_failed", "degraded"]);
    expect(rows[0].cells[0]?.runs.map((r) => r.run_id)).toEqual([2, 3]);
    expect(rows[1].cells[1]).toBeNull();
  });
  it("counts a cell's runs from the report's totals, not from the runs it lists", () => {
    const [a, b] = matrixRows(rep);
    expect([a.cells[0]?.nRuns, a.cells[0]?.done]).toEqual([2, 2]);
    expect([b.cells[0]?.runs.length, b.cells[0]?.nRuns, b.cells[0]?.done]).toEqual([1, 3, 2]);
  });
  it("totals outcomes", () => {
    expect(outcomeTotals(rep)).toEqual({ mission_failed: 1, nominal: 3, degraded: 1 });
  });
});
