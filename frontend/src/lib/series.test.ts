import { describe, expect, it } from "vitest";
import { alignSeries, joinSeries, unpackArray, unpackSeries, unwrapSeries } from "./series";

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

describe("alignSeries: one time base for the hover readout", () => {
  it("gives every series a value at every cursor position within its span", () => {
    // two channels decimated (LTTB) on their own stamps: joined as they are, most cursor positions read "—"
    const a = { t_s: [0, 0.3, 0.9, 1.4, 2.0], values: [0, 3, 9, 14, 20] };
    const b = { t_s: [0, 0.5, 1.1, 2.0], values: [100, 95, 89, 80] };
    const joined = joinSeries([a, b]);
    expect((joined[1] as (number | null)[]).filter((v) => v === null).length).toBeGreaterThan(0);
    const d = alignSeries([a, b]);
    expect(d[0]).toEqual([0, 0.3, 0.5, 0.9, 1.1, 1.4, 2.0]);
    for (const col of [d[1], d[2]]) expect((col as (number | null)[]).every((v) => v !== null)).toBe(true);
    // linear between the series' own samples: a is v = 10 t, b is exact at its stamps
    (d[1] as number[]).forEach((v, i) => expect(v).toBeCloseTo(10 * d[0][i]));
    expect(d[2][2]).toBe(95);
    expect(d[2][1]).toBeCloseTo(97);
  });

  it("keeps gaps and spans, holds when asked, scales", () => {
    const a = { t_s: [0, 1, 2, 3], values: [1, null, 3, 4] };
    const b = { t_s: [1.5, 2.5], values: [10, 20] };
    const d = alignSeries([a, b], [2, 1], [false, true]);
    expect(d[0]).toEqual([0, 1, 1.5, 2, 2.5, 3]);
    expect(d[1]).toEqual([2, null, null, 6, 7, 8]);
    expect(d[2]).toEqual([null, null, 10, 10, 20, null]);
  });
});

describe("unpackArray", () => {
  // pairs written by the backend (backend/timeseries/stream.py) for the same arrays: packed, and as JSON
  it("gives the JSON form's doubles: the record grid k * period", () => {
    const packed = { dk: [0, 3, 4, 28, 4], mul: 0.02, div: 1.0, v: null };
    expect(unpackArray(packed)).toEqual([0.0, 0.06, 0.14, 0.7000000000000001, 0.78]);
  });

  it("gives the JSON form's doubles: a plan step k / scale", () => {
    const packed = { dk: [57987, -177988, 120004, -3, 999999], mul: 1.0, div: 1000000.0, v: null };
    expect(unpackArray(packed)).toEqual([0.057987, -0.120001, 3e-6, 0.0, 0.999999]);
  });

  it("passes values no step holds as they are, nulls included", () => {
    expect(unpackArray({ dk: null, mul: 1, div: 1, v: [1.5, null, 2] })).toEqual([1.5, null, 2]);
  });

  it("unpacks a channel to the JSON form's series", () => {
    const s = unpackSeries({ t_s: { dk: [0, 1, 1], mul: 0.02, div: 1, v: null }, values: { dk: null, mul: 1, div: 1, v: [null, 1, 2] } });
    expect(s).toEqual({ t_s: [0, 0.02, 0.04], values: [null, 1, 2] });
  });
});
