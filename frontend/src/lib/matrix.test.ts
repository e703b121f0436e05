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
      level: { outcome: "mission_failed", outcomes: { mission_failed: 1, nominal: 1 }, runs: [{ run_id: 2, status: "completed", outcome: "mission_failed", params: null }, { run_id: 3, status: "completed", outcome: "nominal", params: null }], figures: {} },
      glide: { outcome: "degraded", outcomes: { degraded: 1 }, runs: [{ run_id: 4, status: "completed", outcome: "degraded", params: null }], figures: {} },
    },
    "servo.damage": { level: { outcome: "nominal", outcomes: { nominal: 1 }, runs: [{ run_id: 5, status: "completed", outcome: "nominal", params: null }], figures: {} } },
  },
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
  it("totals outcomes", () => {
    expect(outcomeTotals(rep)).toEqual({ mission_failed: 1, nominal: 2, degraded: 1 });
  });
});
