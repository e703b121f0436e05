import { describe, expect, it } from "vitest";
import { outcomeColors, outcomeLabel, severity, worstOutcome } from "./outcome";

describe("matrix colouring", () => {
  it("orders outcomes by severity", () => {
    expect(severity("nominal")).toBeLessThan(severity("degraded"));
    expect(severity("mission_failed")).toBeLessThan(severity("lost_control"));
    expect(severity(null)).toBe(-1);
  });
  it("a cell shows the worst of its runs", () => {
    expect(worstOutcome(["nominal", "lost_control", "degraded"])).toBe("lost_control");
    expect(worstOutcome([null, undefined])).toBeNull();
  });
  it("colours are distinct per class and neutral while pending", () => {
    const bgs = ["nominal", "degraded", "mission_failed", "lost_control", "error"].map((o) => outcomeColors(o).bg);
    expect(new Set(bgs).size).toBe(5);
    expect(outcomeColors(null).bg).toBe(outcomeColors("unheard-of").bg);
    expect(outcomeLabel("mission_failed")).toBe("mission failed");
  });
});
