// @vitest-environment jsdom
import { QueryClient, QueryClientProvider } from "@tanstack/react-query";
import { act, cleanup, render, screen, within } from "@testing-library/react";
import { MemoryRouter } from "react-router-dom";
import { afterEach, describe, expect, it, vi } from "vitest";
import type { Run, Worker } from "../api/client";
import Dashboard, { POLL_MS, poolSlots } from "./Dashboard";

// the generated client and the sign-in, answered here: the page's part is what it asks for and shows
const get = vi.hoisted(() => vi.fn());
vi.mock("../api/client", () => ({ api: { GET: get }, unwrap: (res: { data: unknown }) => res.data }));
vi.mock("../auth", () => ({ useAuth: () => ({ canOperate: true }) }));

afterEach(() => {
  cleanup();
  get.mockReset();
  vi.useRealTimers();
});

function worker(over: Partial<Worker>): Worker {
  return {
    id: 1,
    name: "pool-a",
    kind: "sim",
    bench: null,
    queue: "default",
    hostname: "h",
    pid: 1,
    concurrency: 3,
    status: "busy",
    current_run_id: null,
    started_at: "2026-12-16T06:00:00Z",
    last_heartbeat: "2026-12-16T06:00:00Z",
    alive: true,
    ...over,
  } as Worker;
}

function run(id: number, over: Partial<Run> = {}): Run {
  return { id, key: `r${id}`, campaign_id: 1, fault_id: "imu.bias", phase: "level", status: "running", outcome: null, worker_name: "pool-a", finished_at: null, ...over } as Run;
}

describe("poolSlots", () => {
  it("gives each run in flight a slot, then the free ones", () => {
    const slots = poolSlots(worker({}), [run(5), run(6), run(7, { worker_name: "pool-b" })]);
    expect(slots.map((s) => (s === null ? null : typeof s === "number" ? s : s.id))).toEqual([5, 6, null]);
    // the worker's own report of a run the list has not caught up with still takes a slot
    expect(poolSlots(worker({ concurrency: 1, current_run_id: 9 }), [])).toEqual([9]);
    // an offline worker has no free slot
    expect(poolSlots(worker({ alive: false }), [])).toEqual([]);
  });
});

describe("Dashboard", () => {
  it("shows a pool's busy and free slots with all its runs, and the recent outcomes as they come", async () => {
    vi.useFakeTimers({ shouldAdvanceTime: true });
    let recent = [run(3, { status: "completed", outcome: "nominal", finished_at: "2026-12-16T06:01:00Z" })];
    get.mockImplementation(async (path: string, opts?: { params?: { query?: Record<string, unknown> } }) => {
      const q = opts?.params?.query ?? {};
      if (path === "/api/v1/workers") return { data: [worker({})] };
      if (path === "/api/v1/campaigns") return { data: { items: [], total: 0 } };
      if (q.status === "running") return { data: { items: [run(5), run(6)], total: 2 } };
      return { data: { items: recent, total: recent.length } };
    });
    const qc = new QueryClient({ defaultOptions: { queries: { retry: false } } });
    render(
      <QueryClientProvider client={qc}>
        <MemoryRouter>
          <Dashboard />
        </MemoryRouter>
      </QueryClientProvider>,
    );
    const pool = await screen.findByLabelText("slots of pool-a");
    const slots = within(pool).getAllByRole("listitem");
    expect(slots.map((s) => s.dataset.slot)).toEqual(["busy", "busy", "free"]);
    expect(within(pool).getByRole("link", { name: "▶ r5" }).getAttribute("href")).toBe("/runs/5/live");
    expect(within(pool).getByRole("link", { name: "▶ r6" })).toBeTruthy();
    expect(screen.getByTestId("slot-count").textContent).toBe("2 / 3");
    expect(within(screen.getByTestId("flying")).getAllByRole("listitem")).toHaveLength(2);
    // recent outcomes: newest first, asked of the server so
    await screen.findByTestId("recent-runs");
    const asked = get.mock.calls.find(([p, o]) => p === "/api/v1/runs" && o?.params?.query?.status === "completed");
    expect(asked?.[1].params.query).toMatchObject({ sort: "id", order: "desc" });
    expect(within(screen.getByTestId("recent-runs")).getAllByRole("row")).toHaveLength(2);
    // a run finishes: the table shows it at the next poll, without a reload
    recent = [run(4, { status: "completed", outcome: "degraded" }), ...recent];
    await act(async () => {
      await vi.advanceTimersByTimeAsync(POLL_MS.recent + 100);
    });
    const rows = within(screen.getByTestId("recent-runs")).getAllByRole("row");
    expect(rows).toHaveLength(3);
    expect(rows[1].textContent).toContain("r4");
  });
});
