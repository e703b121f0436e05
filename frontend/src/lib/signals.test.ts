import { describe, expect, it } from "vitest";
import {
  DEFAULT_PANELS,
  baseQuantity,
  counterparts,
  currentQuery,
  decodeView,
  encodeView,
  flightChannelFor,
  flightChannelsFor,
  groupChannels,
  groupOf,
  panelSeries,
  shiftSeries,
  unitOf,
  withCounterparts,
} from "./signals";

// a run's stored channels as the API lists them (sim_worker/engine/columns.py), abridged
const CHANNELS = [
  "t_s", "phase", "mode", "fault_active", "north_m", "east_m", "alt_m", "alt_agl_m", "roll_rad", "yaw_rad",
  "airspeed_mps", "imu_roll_rad", "imu_yaw_rad", "gps_lat_deg", "lat_deg", "gps_alt_m", "baro_alt_m",
  "nav_north_m", "nav_alt_agl_m", "fc_airspeed_mps", "fc_roll_cmd_rad", "fc_airspeed_cmd_mps", "fc_alt_cmd_agl_m",
  "cmd_throttle_norm", "pos_throttle_norm", "cmd_left_ruddervator_rad", "pos_left_ruddervator_rad",
];

describe("signal groups", () => {
  it("tells true from measured from estimated from commanded", () => {
    expect(groupOf("roll_rad")).toBe("true");
    expect(groupOf("imu_roll_rad")).toBe("measured");
    expect(groupOf("gps_lat_deg")).toBe("measured");
    expect(groupOf("nav_north_m")).toBe("estimated");
    expect(groupOf("fc_roll_cmd_rad")).toBe("estimated");
    expect(groupOf("cmd_throttle_norm")).toBe("command");
    expect(groupOf("pos_throttle_norm")).toBe("servo");
    expect(groupOf("mode")).toBe("label");
    const g = groupChannels(CHANNELS);
    expect(g.map((x) => x.group)).toEqual(["true", "measured", "estimated", "command", "servo", "label"]);
    expect(g.flatMap((x) => x.channels).sort()).toEqual(CHANNELS.filter((c) => c !== "t_s").sort());
    expect(g[0].channels.slice(0, 3)).toEqual(["north_m", "east_m", "alt_m"]); // recording order kept
  });

  it("finds a quantity's counterparts: true, measured, estimated, target; command and servo", () => {
    expect(baseQuantity("fc_roll_cmd_rad")).toBe("roll_rad");
    expect(counterparts("roll_rad", CHANNELS)).toEqual(["roll_rad", "imu_roll_rad", "fc_roll_cmd_rad"]);
    expect(counterparts("nav_north_m", CHANNELS)).toEqual(["north_m", "nav_north_m"]);
    expect(counterparts("lat_deg", CHANNELS)).toEqual(["lat_deg", "gps_lat_deg"]);
    expect(counterparts("alt_m", CHANNELS)).toEqual(["alt_m", "gps_alt_m", "baro_alt_m"]);
    expect(counterparts("alt_agl_m", CHANNELS)).toEqual(["alt_agl_m", "nav_alt_agl_m", "fc_alt_cmd_agl_m"]);
    expect(counterparts("airspeed_mps", CHANNELS)).toEqual(["airspeed_mps", "fc_airspeed_mps", "fc_airspeed_cmd_mps"]);
    expect(counterparts("pos_left_ruddervator_rad", CHANNELS)).toEqual(["cmd_left_ruddervator_rad", "pos_left_ruddervator_rad"]);
    expect(counterparts("mode", CHANNELS)).toEqual(["mode"]);
    expect(withCounterparts(["imu_roll_rad", "airspeed_mps"], CHANNELS)).toEqual([
      "roll_rad", "imu_roll_rad", "fc_roll_cmd_rad", "airspeed_mps", "fc_airspeed_mps", "fc_airspeed_cmd_mps",
    ]);
    expect(withCounterparts(["roll_rad", "airspeed_mps"], CHANNELS, 4)).toHaveLength(4);
  });

  it("shows angles in degrees and normalised values in percent", () => {
    expect(unitOf("roll_rad").unit).toBe("°");
    expect(unitOf("roll_rad").scale).toBeCloseTo(57.2958, 3);
    expect(unitOf("p_radps").unit).toBe("°/s");
    expect(unitOf("az_mps2").unit).toBe("m/s²");
    expect(unitOf("pos_throttle_norm")).toEqual({ unit: "%", scale: 100 });
    expect(unitOf("gps_satellites")).toEqual({ unit: "", scale: 1 });
  });
});

describe("the view in the URL", () => {
  it("round-trips panels, overlays and cursor time, keeping other parameters", () => {
    const view = { panels: [["roll_rad", "imu_roll_rad"], ["airspeed_mps"]], overlays: [12, 15], t: 12.3456 };
    const sp = encodeView(view, new URLSearchParams("tab=x"));
    expect(sp.get("tab")).toBe("x");
    const back = decodeView(new URLSearchParams(sp.toString()));
    expect(back).toEqual({ ...view, t: 12.35 });
  });

  it("opens with the default panels and the baseline overlaid; an emptied view stays empty", () => {
    const d = decodeView(new URLSearchParams(""), 7);
    expect(d.panels).toEqual(DEFAULT_PANELS);
    expect(d.overlays).toEqual([7]);
    expect(d.t).toBeNull();
    const empty = decodeView(new URLSearchParams(encodeView({ panels: [], overlays: [], t: null }).toString()), 7);
    expect(empty).toEqual({ panels: [], overlays: [], t: null });
  });

  it("reads the query of a hash route", () => {
    expect(currentQuery("#/runs/4?p=roll_rad&t=2.00").getAll("p")).toEqual(["roll_rad"]);
    expect([...currentQuery("#/runs/4").keys()]).toEqual([]);
  });

  it("drops malformed parts of a hand-edited URL", () => {
    const d = decodeView(new URLSearchParams("p=roll_rad,Bad Name,roll_rad,<x>&p=,&o=3,-1,abc,3,4.5&t=abc"));
    expect(d).toEqual({ panels: [["roll_rad"]], overlays: [3], t: null });
    const many = decodeView(new URLSearchParams(Array.from({ length: 40 }, () => "p=roll_rad").join("&")));
    expect(many.panels.length).toBe(16);
  });
});

describe("panel series with overlays", () => {
  it("puts this run and the overlaid runs' same channels on one time base", () => {
    const main = { roll_rad: { t_s: [0, 1, 2], values: [0, 0.1, 0.2] }, airspeed_mps: { t_s: [0, 2], values: [20, 22] } };
    const other = { roll_rad: { t_s: [0.5, 1.5], values: [0.3, 0.5] } };
    const { lines, data } = panelSeries(["roll_rad", "airspeed_mps"], main, [{ runId: 9, label: "run 9", series: other }]);
    expect(lines.map((l) => l.label)).toEqual(["roll_rad", "airspeed_mps", "roll_rad · run 9", "airspeed_mps · run 9"]);
    expect(lines[2].dash).toBeDefined();
    expect(lines[0].unit).toBe("°");
    expect(data[0]).toEqual([0, 0.5, 1, 1.5, 2]);
    const deg = 180 / Math.PI;
    expect((data[1] as number[]).map((v) => +(v / deg).toFixed(3))).toEqual([0, 0.05, 0.1, 0.15, 0.2]);
    expect(data[2]).toEqual([20, 20.5, 21, 21.5, 22]);
    expect((data[3] as (number | null)[]).map((v) => (v === null ? null : +(v / deg).toFixed(3)))).toEqual([null, 0.3, 0.4, 0.5, null]);
    expect(data[4]).toEqual([null, null, null, null, null]); // the overlaid run has no such channel
  });

  it("holds codes (mode) instead of interpolating them", () => {
    const { data, lines } = panelSeries(["mode", "roll_rad"], { mode: { t_s: [0, 2], values: [0, 3] }, roll_rad: { t_s: [0, 1, 2], values: [0, 0, 0] } });
    expect(data[1]).toEqual([0, 0, 3]);
    // the readout names the codes (sim_worker's MODE_NAMES order)
    expect(lines[0].codes?.[3]).toBe("imu_hold");
    expect(lines[1].codes).toBeUndefined();
  });
});

describe("a real flight overlaid", () => {
  // a flight's channels as an imported log has them: observables only (docs/flights.md §1)
  const FLIGHT = ["t_s", "imu_roll_rad", "imu_pitch_rad", "imu_yaw_rad", "imu_q_radps", "gps_alt_m", "baro_alt_m", "fc_airspeed_mps"];

  it("meets each run channel with the flight's measured one of the same quantity", () => {
    expect(flightChannelFor("imu_roll_rad", FLIGHT)).toBe("imu_roll_rad");
    expect(flightChannelFor("roll_rad", FLIGHT)).toBe("imu_roll_rad");
    expect(flightChannelFor("q_radps", FLIGHT)).toBe("imu_q_radps");
    expect(flightChannelFor("alt_m", FLIGHT)).toBe("gps_alt_m");
    expect(flightChannelFor("airspeed_mps", FLIGHT)).toBe("fc_airspeed_mps"); // the log's own airspeed
    expect(flightChannelFor("p_radps", FLIGHT)).toBeNull();
    expect(flightChannelFor("pos_throttle_norm", FLIGHT)).toBeNull();
    expect(flightChannelsFor([["roll_rad", "imu_roll_rad"], ["p_radps", "q_radps"]], FLIGHT)).toEqual(["imu_roll_rad", "imu_q_radps"]);
  });

  it("moves the flight onto the run's time base by the compare route's lag (run t = flight t + lag)", () => {
    const s = { t_s: [0, 1, 2], values: [1, 2, 3] };
    expect(shiftSeries(s, 2.5)?.t_s).toEqual([2.5, 3.5, 4.5]);
    expect(shiftSeries(s, 2.5)?.values).toEqual([1, 2, 3]);
    expect(shiftSeries(s, 0)).toBe(s);
    expect(shiftSeries(undefined, 1)).toBeUndefined();
  });

  it("draws the flight's matching channel once per panel, dotted and shifted, beside the run's", () => {
    const main = { roll_rad: { t_s: [0, 1, 2, 3], values: [0, 0.1, 0.2, 0.3] }, imu_roll_rad: { t_s: [0, 1, 2, 3], values: [0, 0.1, 0.2, 0.3] } };
    const flight = { label: "flight 4", channels: FLIGHT, lagS: 1, series: { imu_roll_rad: { t_s: [0, 1, 2], values: [0.5, 0.6, 0.7] } } };
    const { lines, data } = panelSeries(["roll_rad", "imu_roll_rad"], main, [], flight);
    expect(lines.map((l) => l.label)).toEqual(["roll_rad", "imu_roll_rad", "imu_roll_rad · flight 4"]);
    expect(lines[2].dash).toEqual([1, 3]);
    expect(lines[2].unit).toBe("°");
    expect(data[0]).toEqual([0, 1, 2, 3]);
    const deg = 180 / Math.PI;
    // the flight's t = 0 sample is drawn at the run's t = 1
    expect((data[3] as (number | null)[]).map((v) => (v === null ? null : +(v / deg).toFixed(3)))).toEqual([null, 0.5, 0.6, 0.7]);
    const none = panelSeries(["p_radps"], { p_radps: { t_s: [0, 1], values: [0, 0] } }, [], flight);
    expect(none.lines.map((l) => l.label)).toEqual(["p_radps"]); // the flight has no roll-rate gyro: nothing drawn
  });

  it("keeps the flight and its alignment in the URL; without one the view has neither", () => {
    const view = { panels: [["roll_rad"]], overlays: [], t: null, flight: 4, flightAlign: "xcorr" as const };
    const sp = encodeView(view);
    expect(sp.get("f")).toBe("4");
    expect(sp.get("fa")).toBe("xcorr");
    expect(decodeView(new URLSearchParams(sp.toString()))).toEqual(view);
    expect(decodeView(new URLSearchParams("f=4&fa=bogus")).flightAlign).toBe("none");
    const gone = encodeView({ panels: [["roll_rad"]], overlays: [], t: null }, sp);
    expect(gone.has("f") || gone.has("fa")).toBe(false);
    expect("flight" in decodeView(new URLSearchParams("f=-3"))).toBe(false);
  });
});
