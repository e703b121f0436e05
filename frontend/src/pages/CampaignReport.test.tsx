// @vitest-environment jsdom
import { QueryClient, QueryClientProvider } from "@tanstack/react-query";
import { cleanup, fireEvent, render, screen, within } from "@testing-library/react";
import { MemoryRouter, Route, Routes } from "react-router-dom";
import { afterEach, describe, expect, it, vi } from "vitest";
import type { CampaignReport as Report } from "../api/client";
import CampaignReport from "./CampaignReport";

// the generated client, answered here: the page's part is what it shows of the report
const get = vi.hoisted(() => vi.fn());
const post = vi.hoisted(() => vi.fn(async () => ({ data: { path: "/x", token: "t", expires_in_s: 600 } })));
vi.mock("../api/client", () => ({ api: { GET: get, POST: post }, unwrap: (res: { data: unknown }) => res.data }));

afterEach(() => {
  cleanup();
  get.mockReset();
});

const progress = { total: 201, pending: 0, queued: 0, running: 0, completed: 201, failed: 0, cancelled: 0, done: 201, outcomes: {} };

// a big campaign: its one cell holds 120 runs, of which the report lists the first 2; 80 baselines, 1 listed
const report: Report = {
  campaign_id: 7,
  name: "big",
  status: "completed",
  progress,
  faults: ["imu.bias"],
  phases: ["level"],
  matrix: { "imu.bias": { level: "degraded" } },
  cells: {
    "imu.bias": {
      level: {
        outcome: "degraded",
        outcomes: { degraded: 70, nominal: 50 },
        n_runs: 120,
        n_done: 120,
        runs: [
          { run_id: 81, status: "completed", outcome: "degraded", params: null },
          { run_id: 82, status: "completed", outcome: "nominal", params: null },
        ],
        figures: {},
      },
    },
  },
  n_baselines: 80,
  baselines: [{ run_id: 1, key: "baseline-r0", status: "completed", outcome: "nominal", metrics: null }],
  curves: [],
};

describe("CampaignReport", () => {
  it("counts a cell's runs from the report and links the runs it does not list", async () => {
    get.mockImplementation(async (path: string) => ({ data: path.endsWith("/report") ? report : null }));
    const qc = new QueryClient({ defaultOptions: { queries: { retry: false } } });
    render(
      <QueryClientProvider client={qc}>
        <MemoryRouter initialEntries={["/campaigns/7/report"]}>
          <Routes>
            <Route path="/campaigns/:id/report" element={<CampaignReport />} />
          </Routes>
        </MemoryRouter>
      </QueryClientProvider>,
    );
    const cell = await screen.findByRole("button", { name: "imu.bias in level: degraded, 120 runs" });
    expect(cell.textContent).toContain("120/120 runs");
    fireEvent.click(cell);
    const detail = screen.getByTestId("cell-detail");
    expect(within(detail).getAllByRole("link", { name: /^run / }).map((a) => a.textContent)).toEqual(["run 81", "run 82"]);
    const more = screen.getByTestId("cell-more");
    expect(more.textContent).toContain("the first 2 of 120 runs");
    expect(within(more).getByRole("link").getAttribute("href")).toBe("/runs?campaign_id=7&fault_id=imu.bias&phase=level");
    const baselines = screen.getByTestId("baselines-more");
    expect(baselines.textContent).toContain("the first 1 of 80 baselines");
    expect(within(baselines).getByRole("link").getAttribute("href")).toBe("/runs?campaign_id=7&fault_id=baseline");
  });
});
