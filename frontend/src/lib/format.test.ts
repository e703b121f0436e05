import { describe, expect, it } from "vitest";
import { fmt } from "./format";

describe("fmt", () => {
  it("never reads minus zero", () => {
    expect(fmt(-0.04)).toBe("0.0");
    expect(fmt(-0)).toBe("0.0");
    expect(fmt(-0.0004, 2)).toBe("0.00");
    expect(fmt(-0.4, 0)).toBe("0");
    expect(fmt(-0.05)).toBe("-0.1");
    expect(fmt(-1.25, 1)).toBe("-1.3");
    expect(fmt(Number.NaN)).toBe("—");
  });
});
