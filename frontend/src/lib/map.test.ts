import { describe, expect, it } from "vitest";
import {
  circleRing,
  distanceM,
  formatLatLon,
  geodeticFromNed,
  lonLatExtent,
  maskBy,
  nedFromGeodetic,
  pairSeries,
  pointCount,
  trackFromLatLon,
  trackFromSeries,
} from "./map";

describe("flat-earth conversions", () => {
  it("round-trips north/east metres through lat/lon as the sim does", () => {
    // sim_worker/units.py: 1° of latitude is 6371000·π/180 = 111194.93 m; of longitude that times cos(lat0)
    const [lon, lat] = geodeticFromNed(111194.9266, 0, 47, 8);
    expect(lat).toBeCloseTo(48, 6);
    expect(lon).toBe(8);
    const p = geodeticFromNed(7000, -250, 47, 8);
    expect(p[0]).toBeLessThan(8);
    const [n, e] = nedFromGeodetic(p, 47, 8);
    expect(n).toBeCloseTo(7000, 6);
    expect(e).toBeCloseTo(-250, 6);
    // a degree of longitude at 60° is half the one at the equator
    expect(distanceM([0, 60], [1, 60])).toBeCloseTo(111194.9266 / 2, 1);
  });
});

describe("circleRing", () => {
  it("is closed and every vertex is the radius from the centre", () => {
    const ring = circleRing([8, 47.06], 30, 36);
    expect(ring).toHaveLength(37);
    expect(ring[36]).toEqual(ring[0]);
    for (const p of ring) expect(distanceM([8, 47.06], p)).toBeCloseTo(30, 6);
    // the first vertex is due north
    expect(ring[0][0]).toBe(8);
    expect(ring[0][1]).toBeGreaterThan(47.06);
  });
});

describe("tracks", () => {
  it("splits at gaps and drops out-of-range positions", () => {
    const t = trackFromLatLon([47, 47.1, null, 47.2, NaN, 47.3, 47.4, 95], [8, 8.1, 8.2, 8.3, 8.4, 8.5, 8.6, 8.7]);
    expect(t).toEqual([[[8, 47], [8.1, 47.1]], [[8.3, 47.2]], [[8.5, 47.3], [8.6, 47.4]]]);
    expect(pointCount(t)).toBe(5);
    expect(trackFromLatLon([], [])).toEqual([]);
  });

  it("pairs channels on a shared time base index by index", () => {
    const a = { t_s: [0, 1, 2], values: [1, 2, 3] };
    const b = { t_s: [0, 1, 2], values: [10, null, 30] };
    expect(pairSeries(a, b).y).toEqual([10, null, 30]);
  });

  it("interpolates the second channel on the first's times, never beyond its span", () => {
    const a = { t_s: [0, 0.5, 1, 2.5, 4], values: [1, 2, 3, 4, 5] };
    const b = { t_s: [0.5, 1.5, 2.5], values: [10, 20, null] };
    expect(pairSeries(a, b).y).toEqual([null, 10, 15, null, null]);
  });

  it("builds the estimate's track from north/east metres about the launch point", () => {
    const channels = {
      nav_north_m: { t_s: [0, 1, 2], values: [0, 100, 200] },
      nav_east_m: { t_s: [0, 1, 2], values: [0, 0, null] },
      lat_deg: { t_s: [0, 1], values: [47, 47.001] },
    };
    const nav = trackFromSeries(channels, "nav_north_m", "nav_east_m", { lat0Deg: 47, lon0Deg: 8 });
    expect(nav).toHaveLength(1);
    expect(nav[0]).toHaveLength(2);
    expect(nav[0][0]).toEqual([8, 47]);
    expect(distanceM(nav[0][0], nav[0][1])).toBeCloseTo(100, 6);
    // a missing channel is no track, not a crash
    expect(trackFromSeries(channels, "lat_deg", "lon_deg")).toEqual([]);
  });

  it("masks the samples another channel marks bad (GPS without a fix reports 0°, 0°)", () => {
    const lat = { t_s: [0, 1, 2, 3], values: [47, 0, 47.2, 47.3] };
    const fix = { t_s: [0, 1, 2], values: [3, 1, 2] };
    expect(maskBy(lat, fix, (v) => v !== null && v >= 2)?.values).toEqual([47, null, 47.2, null]);
    expect(maskBy(lat, undefined, () => false)).toBe(lat);
  });

  it("spans the tracks and the extra points", () => {
    expect(lonLatExtent([[[[8, 47], [8.2, 47.1]]]], [[7.9, 47.3]])).toEqual([7.9, 47, 8.2, 47.3]);
    expect(lonLatExtent([[]])).toBeNull();
  });
});

describe("formatLatLon", () => {
  it("writes hemispheres instead of signs", () => {
    expect(formatLatLon(-8.5, -47.25, 2)).toBe("47.25° S, 8.50° W");
    expect(formatLatLon(8, 47)).toBe("47.000000° N, 8.000000° E");
    expect(formatLatLon(NaN, 1)).toBe("—");
  });
});
