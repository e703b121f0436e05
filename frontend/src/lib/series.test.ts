import { describe, expect, it } from "vitest";
import { joinSeries, unwrapSeries } from "./series";

describe("joinSeries", () => {
  it("joins per-channel time bases and scales values", () => {
    const d = joinSeries([{ t_s: [0, 2], values: [1, 2] }, { t_s: [1, 2], values: [10, null] }, undefined], [2, 1]);
    expect(d[0]).toEqual([0, 1, 2]);
    expect(d[1]).toEqual([2, null, 4]);
    expect(d[2]).toEqual([null, 10, null]);
    expect(d[3]).toEqual([null, null, null]);
  });
});

describe("unwrapSeries", () => {
  it("takes a heading through north as a small step, not a wall", () => {
    const deg = Math.PI / 180;
    const s = { t_s: [0, 1, 2, 3, 4, 5], values: [178 * deg, -179 * deg, null, -170 * deg, 179 * deg, 1 * deg] };
    const out = unwrapSeries(s as never)!.values.map((v) => (v === null ? null : Math.round(v / deg)));
    expect(out).toEqual([178, 181, null, 190, 179, 1]);
    expect(unwrapSeries(undefined)).toBeUndefined();
  });
});
