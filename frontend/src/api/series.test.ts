import { afterEach, describe, expect, it, vi } from "vitest";
import { DEFAULT_PANELS } from "../lib/signals";
import { loadChannel } from "./series";

// the generated client answered here: what is asked for, and what the page gets from the packed answer
const get = vi.hoisted(() => vi.fn());
vi.mock("./client", () => ({ api: { GET: get }, unwrap: (res: { data: unknown }) => res.data }));

afterEach(() => get.mockReset());

describe("loadChannel", () => {
  it("asks once, packed, for only the channels the default panels plot", async () => {
    const plotted = [...new Set(DEFAULT_PANELS.flat())];
    get.mockImplementation(async (_path: string, opts: { params: { query: { channels: string } } }) => ({
      data: {
        channels: Object.fromEntries(
          opts.params.query.channels.split(",").map((c, i) => [
            c,
            { t_s: { dk: [0, 3, 4, 28], mul: 0.02, div: 1, v: null }, values: { dk: [i, 1, -2, 0], mul: 1, div: 1e6, v: null } },
          ]),
        ),
      },
    }));
    const got = await Promise.all([...plotted.map((c) => loadChannel(7, c, 2000)), loadChannel(7, "nope_m", 2000)]);
    expect(get).toHaveBeenCalledTimes(1);
    const [path, opts] = get.mock.calls[0];
    expect(path).toBe("/api/v1/runs/{run_id}/timeseries/packed");
    expect(opts.params.path).toEqual({ run_id: 7 });
    expect(opts.params.query.max_points).toBe(2000);
    expect(opts.params.query.channels.split(",")).toEqual([...plotted, "nope_m"]);
    expect(plotted).toHaveLength(13);
    expect(got[0]).toEqual({ t_s: [0, 0.06, 0.14, 0.7000000000000001], values: [0, 0.000001, -0.000001, -0.000001] });
    expect(got[2]?.values).toEqual([0.000002, 0.000003, 0.000001, 0.000001]);
  });

  it("gives null for a channel the answer lacks", async () => {
    get.mockResolvedValue({ data: { channels: {} } });
    expect(await loadChannel(8, "roll_rad", 2000)).toBeNull();
  });
});
