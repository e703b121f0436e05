import { describe, expect, it } from "vitest";
import { assignLanes, niceStep } from "./timeline";

describe("timeline layout", () => {
  it("ticks at 1, 2 or 5 times a power of ten", () => {
    expect(niceStep(300)).toBe(50);
    expect(niceStep(12)).toBe(2);
    expect(niceStep(0)).toBe(1);
  });
  it("puts overlapping labels in other lanes and drops what does not fit", () => {
    // three labels 50 px wide at 0, 10 and 20 px, one far right
    expect(assignLanes([0, 10, 20, 500], [50, 50, 50, 50], 2)).toEqual([0, 1, -1, 0]);
    expect(assignLanes([20, 0], [10, 10], 1)).toEqual([0, 0]);
  });
});
