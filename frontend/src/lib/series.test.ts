import { describe, expect, it } from "vitest";
import { joinSeries } from "./series";

describe("joinSeries", () => {
  it("joins per-channel time bases and scales values", () => {
    const d = joinSeries([{ t_s: [0, 2], values: [1, 2] }, { t_s: [1, 2], values: [10, null] }, undefined], [2, 1]);
    expect(d[0]).toEqual([0, 1, 2]);
    expect(d[1]).toEqual([2, null, 4]);
    expect(d[2]).toEqual([null, 10, null]);
    expect(d[3]).toEqual([null, null, null]);
  });
});
