import { describe, expect, it } from "vitest";
import { fixLabel, headingDeg, headingLabel, headingTicks, horizonTransform, pitchLadder, tapeOffset, tapeTicks, vsiOffset, wrap180, wrap360 } from "./pfd";

describe("PFD maths", () => {
  it("wraps angles", () => {
    expect(wrap360(-10)).toBe(350);
    expect(wrap360(725)).toBe(5);
    expect(wrap180(190)).toBe(-170);
    expect(wrap180(180)).toBe(180);
  });
  it("heading from yaw in radians", () => {
    expect(headingDeg(0)).toBe(0);
    expect(headingDeg(Math.PI / 2)).toBe(90);
    expect(headingDeg(-Math.PI / 2)).toBe(270);
    expect(headingDeg(2 * Math.PI - 0.0001)).toBe(0);
  });
  it("horizon moves down with nose up and counter-rotates with roll", () => {
    const t = horizonTransform((30 * Math.PI) / 180, (10 * Math.PI) / 180, 4);
    expect(t.rotateDeg).toBeCloseTo(-30);
    expect(t.shiftPx).toBeCloseTo(40);
  });
  it("pitch ladder rungs around the current pitch, no zero rung, within ±90", () => {
    expect(pitchLadder(0, 20, 5)).toEqual([-20, -15, -10, -5, 5, 10, 15, 20]);
    expect(pitchLadder(85, 10, 5).every((p) => p <= 90)).toBe(true);
  });
  it("tape ticks and offsets", () => {
    expect(tapeTicks(42, 10, 5)).toEqual([35, 40, 45, 50]);
    // the altitude tape near the ground: no negative height above ground
    expect(tapeTicks(12, 125, 20, 0)).toEqual([0, 20, 40, 60, 80, 100, 120]);
    expect(tapeOffset(45, 42, 4)).toBe(-12); // above the centre
    expect(tapeOffset(40, 42, 4)).toBe(8);
  });
  it("heading tape wraps through north", () => {
    const ticks = headingTicks(5, 20, 10);
    expect(ticks.map((t) => t.deg)).toEqual([350, 0, 10, 20]);
    expect(ticks[1].offset).toBe(-5);
    expect(headingLabel(0)).toBe("N");
    expect(headingLabel(120)).toBe("12");
  });
  it("fix labels and vertical speed needle", () => {
    expect(fixLabel(3)).toBe("3D fix");
    expect(fixLabel(0)).toBe("no GPS");
    expect(vsiOffset(0, 100)).toBeCloseTo(0);
    expect(vsiOffset(20, 100)).toBe(-100);
    expect(vsiOffset(-80, 100)).toBe(100);
    expect(Math.abs(vsiOffset(5, 100))).toBeGreaterThan(25); // sqrt scale: small rates readable
  });
});
