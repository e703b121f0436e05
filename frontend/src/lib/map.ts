// Geometry of the run map: tracks out of recorded series, the strike circle, coordinate text. Pure: no
// OpenLayers here; positions are [lon_deg, lat_deg] (GeoJSON order), the map projects them.
import type { Series } from "./series";

/** The sim's flat-earth radius (sim_worker/units.py EARTH_RADIUS_M): nav estimates convert back exactly. */
export const EARTH_RADIUS_M = 6_371_000;
const DEG = Math.PI / 180;

export type LonLat = [number, number];
/** A track: runs of valid positions; a gap (no value, NaN) ends one run and starts the next. */
export type Track = LonLat[][];

/** Metres per degree of latitude and of longitude around `lat0Deg` (flat earth, as the sim computes them). */
export function metresPerDegree(lat0Deg: number): [number, number] {
  const kLat = DEG * EARTH_RADIUS_M;
  return [kLat, kLat * Math.cos(lat0Deg * DEG)];
}

/** A point `northM`/`eastM` from the reference (lat0, lon0), as [lon, lat]: the inverse of the sim's ned_from_geodetic. */
export function geodeticFromNed(northM: number, eastM: number, lat0Deg: number, lon0Deg: number): LonLat {
  const [kLat, kLon] = metresPerDegree(lat0Deg);
  return [lon0Deg + eastM / kLon, lat0Deg + northM / kLat];
}

/** North/east metres of [lon, lat] from the reference (lat0, lon0). */
export function nedFromGeodetic(p: LonLat, lat0Deg: number, lon0Deg: number): [number, number] {
  const [kLat, kLon] = metresPerDegree(lat0Deg);
  return [(p[1] - lat0Deg) * kLat, (p[0] - lon0Deg) * kLon];
}

/** A closed ring of `n` points, `radiusM` around [lon, lat] (flat earth: exact enough for a strike circle). */
export function circleRing(center: LonLat, radiusM: number, n = 72): LonLat[] {
  const [kLat, kLon] = metresPerDegree(center[1]);
  const ring: LonLat[] = [];
  for (let i = 0; i < n; i++) {
    const a = (2 * Math.PI * i) / n;
    ring.push([center[0] + (radiusM * Math.sin(a)) / kLon, center[1] + (radiusM * Math.cos(a)) / kLat]);
  }
  ring.push(ring[0]);
  return ring;
}

function finite(v: number | null | undefined): v is number {
  return v !== null && v !== undefined && Number.isFinite(v);
}

/**
 * Pair two channels into points: samples at the same index when both share a time base (full-resolution
 * reads), else `b` linearly interpolated at `a`'s times (never extrapolated: outside `b`'s span is a gap).
 */
export function pairSeries(a: Series, b: Series): { t: number[]; x: (number | null)[]; y: (number | null)[] } {
  if (a.t_s.length === b.t_s.length && a.t_s.every((t, i) => t === b.t_s[i])) return { t: a.t_s, x: a.values, y: b.values };
  const y: (number | null)[] = new Array(a.t_s.length).fill(null);
  let j = 0;
  for (let i = 0; i < a.t_s.length; i++) {
    const t = a.t_s[i];
    while (j < b.t_s.length - 2 && b.t_s[j + 1] < t) j++;
    const t0 = b.t_s[j];
    const t1 = b.t_s[j + 1];
    if (t0 === undefined || t < t0 || (t1 === undefined ? t !== t0 : t > t1)) continue;
    const v0 = b.values[j];
    if (t1 === undefined || t1 === t0) {
      y[i] = finite(v0) ? v0 : null;
      continue;
    }
    const v1 = b.values[j + 1];
    y[i] = finite(v0) && finite(v1) ? v0 + ((v1 - v0) * (t - t0)) / (t1 - t0) : null;
  }
  return { t: a.t_s, x: a.values, y };
}

/**
 * `s` with its samples set to null where `by` (a channel on the same time base) fails `keep`; a sample of `s`
 * at a time `by` lacks is dropped too (kept only what is known to be good).
 */
export function maskBy(s: Series | undefined, by: Series | undefined, keep: (v: number | null) => boolean): Series | undefined {
  if (!s || !by) return s;
  const ok = new Map<number, boolean>();
  by.t_s.forEach((t, i) => ok.set(t, keep(by.values[i] ?? null)));
  return { ...s, values: s.values.map((v, i) => (ok.get(s.t_s[i]) ? v : null)) };
}

/** Runs of consecutive valid points out of parallel lat/lon arrays (a missing or non-finite value is a gap). */
export function trackFromLatLon(lat: ArrayLike<number | null>, lon: ArrayLike<number | null>): Track {
  const out: Track = [];
  let cur: LonLat[] = [];
  const n = Math.min(lat.length, lon.length);
  for (let i = 0; i < n; i++) {
    const la = lat[i];
    const lo = lon[i];
    if (finite(la) && finite(lo) && Math.abs(la) <= 90 && Math.abs(lo) <= 180) cur.push([lo, la]);
    else if (cur.length) {
      out.push(cur);
      cur = [];
    }
  }
  if (cur.length) out.push(cur);
  return out;
}

/** The same out of north/east metres from the launch point (the flight computer's estimate). */
export function trackFromNed(north: ArrayLike<number | null>, east: ArrayLike<number | null>, lat0Deg: number, lon0Deg: number): Track {
  const lat: (number | null)[] = [];
  const lon: (number | null)[] = [];
  const n = Math.min(north.length, east.length);
  for (let i = 0; i < n; i++) {
    const nm = north[i];
    const em = east[i];
    if (finite(nm) && finite(em)) {
      const [lo, la] = geodeticFromNed(nm, em, lat0Deg, lon0Deg);
      lat.push(la);
      lon.push(lo);
    } else {
      lat.push(null);
      lon.push(null);
    }
  }
  return trackFromLatLon(lat, lon);
}

/** A track from two recorded channels (lat/lon in degrees, or north/east in metres with an origin). */
export function trackFromSeries(
  channels: Record<string, Series | undefined>,
  xName: string,
  yName: string,
  origin?: { lat0Deg: number; lon0Deg: number },
): Track {
  const a = channels[xName];
  const b = channels[yName];
  if (!a || !b) return [];
  const p = pairSeries(a, b);
  return origin ? trackFromNed(p.x, p.y, origin.lat0Deg, origin.lon0Deg) : trackFromLatLon(p.x, p.y);
}

export function pointCount(t: Track): number {
  return t.reduce((n, s) => n + s.length, 0);
}

/** [minLon, minLat, maxLon, maxLat] over tracks and extra points; null when there is nothing. */
export function lonLatExtent(tracks: Track[], extra: LonLat[] = []): [number, number, number, number] | null {
  let x0 = Infinity;
  let y0 = Infinity;
  let x1 = -Infinity;
  let y1 = -Infinity;
  const add = (p: LonLat) => {
    x0 = Math.min(x0, p[0]);
    y0 = Math.min(y0, p[1]);
    x1 = Math.max(x1, p[0]);
    y1 = Math.max(y1, p[1]);
  };
  for (const t of tracks) for (const s of t) for (const p of s) add(p);
  for (const p of extra) add(p);
  return Number.isFinite(x0) ? [x0, y0, x1, y1] : null;
}

/** "47.012345° N, 8.000120° E": six decimals is 0.1 m, finer than any position here means. */
export function formatLatLon(lonDeg: number, latDeg: number, digits = 6): string {
  if (!Number.isFinite(lonDeg) || !Number.isFinite(latDeg)) return "—";
  const ns = latDeg < 0 ? "S" : "N";
  const ew = lonDeg < 0 ? "W" : "E";
  return `${Math.abs(latDeg).toFixed(digits)}° ${ns}, ${Math.abs(lonDeg).toFixed(digits)}° ${ew}`;
}

/** Great-circle-free distance in metres between two nearby points (flat earth around the first). */
export function distanceM(a: LonLat, b: LonLat): number {
  const [n, e] = nedFromGeodetic(b, a[1], a[0]);
  return Math.hypot(n, e);
}
