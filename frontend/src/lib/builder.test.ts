import { describe, expect, it } from "vitest";
import type { FaultInfo } from "../api/client";
import {
  checkParam,
  countRuns,
  emptyState,
  fromSpec,
  newFaultLine,
  referenceState,
  toSpec,
  validate,
} from "./builder";

const catalog: FaultInfo[] = [
  {
    id: "imu.multiplicative",
    location: "sensor",
    sensor: "imu",
    description: "",
    reference: "",
    formula: "",
    applied: "",
    channels: { allowed: ["x", "y", "z"], default: ["x", "z"] },
    params: [
      { name: "gain_x", unit: "1", default: 1.2, min: 0, max: 3, choices: null, type: "float", description: "" },
      { name: "signal", unit: "", default: "attitude", min: null, max: null, choices: ["attitude", "rate"], type: "choice", description: "" },
    ],
    default_duration_s: null,
  },
  {
    id: "gps.weak_signal",
    location: "sensor",
    sensor: "gps",
    description: "",
    reference: "",
    formula: "",
    applied: "",
    channels: { allowed: ["satellites"], default: ["satellites"] },
    params: [{ name: "satellites", unit: "count", default: 12, min: 0, max: 30, choices: null, type: "int", description: "" }],
    default_duration_s: null,
  },
];

function base() {
  const s = emptyState();
  s.name = "t";
  s.phases = ["level", "glide"];
  return s;
}

describe("campaign builder", () => {
  it("checks parameters against the catalog as you type", () => {
    const p = catalog[0].params[0];
    expect(checkParam(p, "")).toBeNull();
    expect(checkParam(p, "1.3")).toBeNull();
    expect(checkParam(p, "5")).toBe("5 is above the maximum 3");
    expect(checkParam(p, "-1")).toBe("-1 is below the minimum 0");
    expect(checkParam(p, "abc")).toBe("must be a number");
    expect(checkParam(catalog[1].params[0], "7.5")).toBe("must be a whole number");
    expect(checkParam(catalog[0].params[1], "accel")).toMatch(/one of/);
  });
  it("names the field of each error as the backend does", () => {
    const s = base();
    s.name = "";
    const l = newFaultLine("imu.multiplicative");
    l.params.gain_x = "5";
    l.sweep.gain_x = "1, 9";
    s.faults = [l];
    const e = validate(s, catalog);
    expect(e.name).toBeDefined();
    expect(e["faults[0].params.gain_x"]).toMatch(/maximum/);
    expect(e["faults[0].sweep.gain_x"]).toMatch(/maximum/);
  });
  it("refuses a seed a browser number cannot carry exactly", () => {
    const s = base();
    s.seed = "9007199254740991";
    expect(validate(s, catalog).seed).toBeUndefined();
    s.seed = "6569863346532939966";
    expect(validate(s, catalog).seed).toMatch(/at most 9007199254740991/);
  });
  it("validates phases, repetitions, random onset and picked channels", () => {
    const s = base();
    s.phases = [];
    s.repetitions = "0";
    s.onsetRandom = true;
    s.onsetMin = "10";
    s.onsetMax = "5";
    const l = newFaultLine("imu.multiplicative");
    l.channelMode = "pick";
    s.faults = [l];
    const e = validate(s, catalog);
    expect(Object.keys(e).sort()).toEqual(["faults[0].channels", "onset_offset_s", "phases", "repetitions"]);
  });
  it("counts runs like the backend's expansion", () => {
    const s = base();
    s.repetitions = "2";
    const a = newFaultLine("imu.multiplicative");
    a.sweep.gain_x = "1.1, 1.2, 1.3";
    const b = newFaultLine("gps.weak_signal");
    b.onsetKind = "time";
    b.onset = "30";
    s.faults = [a, b];
    // 2 reps × (1 baseline + 2 phases × 3 sweeps + 1 absolute-onset run) = 16
    expect(countRuns(s)).toBe(16);
    s.baselines = false;
    expect(countRuns(s)).toBe(14);
  });
  it("builds a spec and reads it back (clone)", () => {
    const s = base();
    s.pacing = "realtime";
    const a = newFaultLine("imu.multiplicative");
    a.params.gain_x = "1.3";
    a.params.signal = "rate";
    a.channelMode = "random";
    a.onsetKind = "offset_random";
    a.onsetMin = "1";
    a.onsetMax = "4";
    const r = newFaultLine("");
    r.random = true;
    r.random_of = ["imu.multiplicative", "gps.weak_signal"];
    s.faults = [a, r];
    expect(validate(s, catalog)).toEqual({});
    const spec = toSpec(s, catalog);
    expect(spec.faults).toEqual([
      { id: "imu.multiplicative", channels: "random", params: { gain_x: 1.3, signal: "rate" }, onset_offset_s: { min: 1, max: 4 } },
      { random_of: ["imu.multiplicative", "gps.weak_signal"] },
    ]);
    expect(spec.execution).toEqual({ pacing: "realtime" });
    const back = toSpec(fromSpec(spec), catalog);
    expect(back).toEqual(spec);
  });

  it("takes a pasted aircraft variant, refuses one that is not a variant, and sends none when empty", () => {
    const s = base();
    expect("variant" in toSpec(s, catalog)).toBe(false); // the documented model: the spec says nothing
    for (const [text, msg] of [
      ["{", "not JSON"],
      ["[1]", "a variant is an object"],
      ['{"scales": {}}', "needs its name"],
      ['{"variant": "v", "scales": 3}', "scales: an object"],
    ]) {
      s.variant = text;
      expect(validate(s, catalog).variant).toContain(msg);
    }
    s.variant = '{"variant": "perturbed-fit", "base": "coyote", "scales": {"pitch_damping": 1.3}}';
    expect(validate(s, catalog)).toEqual({});
    const spec = toSpec(s, catalog);
    expect(spec.variant).toEqual({ variant: "perturbed-fit", base: "coyote", scales: { pitch_damping: 1.3 } });
    expect(toSpec(fromSpec(spec), catalog)).toEqual(spec); // a clone keeps it
  });
});

describe("referenceState", () => {
  it("holds every catalog fault at its defaults in level and glide, with a baseline", () => {
    const s = referenceState(catalog);
    expect(s.faults.map((f) => f.id)).toEqual(catalog.map((f) => f.id));
    expect(s.phases).toEqual(["level", "glide"]);
    expect(s.mission).toBe("reference");
    expect(validate(s, catalog)).toEqual({});
    expect(countRuns(s)).toBe(catalog.length * 2 + 1);
    const spec = toSpec(s, catalog) as { faults: Array<{ params?: Record<string, unknown> }> };
    expect(spec.faults.every((f) => !f.params || Object.keys(f.params).length === 0)).toBe(true);
  });
});
