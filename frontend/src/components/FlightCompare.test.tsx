// @vitest-environment jsdom
import { cleanup, render, screen } from "@testing-library/react";
import { afterEach, describe, expect, it } from "vitest";
import { type Comparison, ComparisonTable, compareParams, metricText } from "./FlightCompare";

afterEach(cleanup);

describe("compareParams", () => {
  it("names the other record and the alignment asked for", () => {
    expect(compareParams({ against: "run", id: 4, align: "none", alignValue: "level" })).toEqual({ run_id: 4 });
    expect(compareParams({ against: "flight", id: 2, align: "event", alignValue: " level " })).toEqual({ flight_id: 2, align_event: "level" });
    expect(compareParams({ against: "run", id: 4, align: "channel", alignValue: "imu_q_radps" })).toEqual({ run_id: 4, align_channel: "imu_q_radps" });
    expect(compareParams({ against: "run", id: 4, align: "channel", alignValue: "  " })).toEqual({ run_id: 4 });
  });
});

describe("metricText", () => {
  it("shows angles and rates in degrees, others in their SI unit", () => {
    expect(metricText("imu_roll_rad", Math.PI / 180)).toBe("1.000 °");
    expect(metricText("imu_q_radps", Math.PI / 90)).toBe("2.000 °/s");
    expect(metricText("baro_alt_m", 1.5)).toBe("1.500 m");
    expect(metricText("imu_az_mps2", 0.25)).toBe("0.250 m/s²");
    expect(metricText("gps_satellites", 1)).toBe("1.0000");
  });
});

describe("ComparisonTable", () => {
  it("shows the alignment and one row per channel, null figures as dashes", () => {
    const c: Comparison = {
      a: "flight 1 (x)",
      b: "run 7",
      alignment: "xcorr",
      lag_s: -2,
      overlap_s: 18,
      rate_hz: 50,
      channels: [
        { channel: "imu_pitch_rad", n: 900, rmse: 0.001, max_abs_error: 0.004, correlation: 0.99, theil_u: 0.01 },
        { channel: "baro_alt_m", n: 900, rmse: 0, max_abs_error: 0, correlation: null, theil_u: null },
      ],
    };
    render(<ComparisonTable c={c} />);
    expect(screen.getByTestId("comparison-head").textContent).toContain("B = A − 2.00 s");
    const rows = screen.getByTestId("comparison").querySelectorAll("tbody tr");
    expect(rows.length).toBe(2);
    expect(rows[0].textContent).toContain("0.9900");
    expect(rows[1].textContent).toContain("—");
  });
});
