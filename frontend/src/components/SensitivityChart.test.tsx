import { cleanup, render, screen } from "@testing-library/react";
import { afterEach, describe, expect, it } from "vitest";
import SensitivityChart, { type Curve } from "./SensitivityChart";

afterEach(cleanup);

const curve: Curve = {
  fault: "servo.damage",
  param: "gain",
  phase: "glide",
  amplitude: [0.3, 0.6, 0.9],
  runs: [5, 5, 5],
  worse_than_nominal: [1, 0.4, 0],
  miss_distance_m: [900, null, 3],
};

describe("SensitivityChart", () => {
  it("draws one point per amplitude at its share, higher share higher up", () => {
    const { container } = render(<SensitivityChart curve={curve} />);
    expect(screen.getByText("servo.damage · gain · glide")).toBeTruthy();
    const dots = [...container.querySelectorAll("circle")];
    expect(dots).toHaveLength(3);
    const cy = dots.map((d) => Number(d.getAttribute("cy")));
    expect(cy[0]).toBeLessThan(cy[1]);
    expect(cy[1]).toBeLessThan(cy[2]);
    expect(dots[1].querySelector("title")?.textContent).toBe("gain 0.6: 5 runs, 40% worse than nominal, median miss — m");
    // the miss line skips the amplitude without a median
    const miss = container.querySelectorAll("polyline")[0].getAttribute("points")!.trim().split(" ");
    expect(miss).toHaveLength(2);
  });
});
