// Any recorded signal on the run analysis: channels grouped by what they are (true state, what the sensors
// measured, what the flight computer estimated or commanded, servo positions, labels), their counterparts
// (roll_rad, imu_roll_rad; north_m, nav_north_m; cmd_ vs pos_), display units, and the page's view (panels,
// overlaid runs and flight, cursor time) as a URL query so a copied link reproduces it. Names follow
// sim_worker/engine/columns.py (docs/timeseries.md).
import type uPlot from "uplot";
import { flightModeValues, phaseValues } from "../api/schema";
import { RAD2DEG } from "./format";
import { type Series, alignSeries, unwrapSeries } from "./series";

export type Group = "true" | "measured" | "estimated" | "command" | "servo" | "label";

export const GROUPS: { group: Group; label: string }[] = [
  { group: "true", label: "true state" },
  { group: "measured", label: "measured (sensors)" },
  { group: "estimated", label: "estimated / targets (flight computer)" },
  { group: "command", label: "servo commands" },
  { group: "servo", label: "servo positions" },
  { group: "label", label: "labels" },
];

const LABELS = new Set(["phase", "mode", "fault_active"]);
const MEASURED = ["imu_", "mag_", "gps_", "air_", "baro_"];
const ESTIMATED = ["nav_", "fc_"];
/** Channels whose values are codes or counts: held between samples, never interpolated. */
const DISCRETE = new Set(["phase", "mode", "fault_active", "gps_satellites", "gps_fix_type"]);

export function groupOf(ch: string): Group {
  if (LABELS.has(ch)) return "label";
  if (MEASURED.some((p) => ch.startsWith(p))) return "measured";
  if (ESTIMATED.some((p) => ch.startsWith(p))) return "estimated";
  if (ch.startsWith("cmd_")) return "command";
  if (ch.startsWith("pos_")) return "servo";
  return "true";
}

/** The run's channels (without `t_s`) by group, in the groups' order, each group in recording order. */
export function groupChannels(channels: string[]): { group: Group; label: string; channels: string[] }[] {
  return GROUPS.map((g) => ({ ...g, channels: channels.filter((c) => c !== "t_s" && groupOf(c) === g.group) })).filter(
    (g) => g.channels.length > 0,
  );
}

/** The physical quantity a channel is of: its source prefix and a `cmd` marker removed (fc_roll_cmd_rad → roll_rad). */
export function baseQuantity(ch: string): string {
  let b = ch;
  for (const p of [...MEASURED, ...ESTIMATED, "cmd_", "pos_"]) {
    if (b.startsWith(p)) {
      b = b.slice(p.length);
      break;
    }
  }
  return b.replace("_cmd_", "_");
}

/** The channels of the same quantity (true, measured, estimated or commanded, servo), `ch` included, in group order. */
export function counterparts(ch: string, available: string[]): string[] {
  const base = baseQuantity(ch);
  const order = GROUPS.map((g) => g.group);
  return available
    .filter((c) => c !== "t_s" && baseQuantity(c) === base)
    .sort((a, b) => order.indexOf(groupOf(a)) - order.indexOf(groupOf(b)));
}

/** A panel's channels each with its counterparts beside it (true, measured, estimated...), bounded. */
export function withCounterparts(panel: string[], available: string[], max = 8): string[] {
  return [...new Set(panel.flatMap((c) => [...counterparts(c, available), c]))].slice(0, max);
}

export function isDiscrete(ch: string): boolean {
  return DISCRETE.has(ch);
}

/** A heading-like angle, unwrapped on the plots (no walls at north). */
export function isHeading(ch: string): boolean {
  return ch.endsWith("yaw_rad");
}

/** Display unit and factor from the SI suffix of the name (angles in degrees, normalised values in %). */
export function unitOf(ch: string): { unit: string; scale: number } {
  if (ch.endsWith("_radps")) return { unit: "°/s", scale: RAD2DEG };
  if (ch.endsWith("_rad")) return { unit: "°", scale: RAD2DEG };
  if (ch.endsWith("_mps2")) return { unit: "m/s²", scale: 1 };
  if (ch.endsWith("_mps")) return { unit: "m/s", scale: 1 };
  if (ch.endsWith("_m")) return { unit: "m", scale: 1 };
  if (ch.endsWith("_deg")) return { unit: "°", scale: 1 };
  if (ch.endsWith("_norm")) return { unit: "%", scale: 100 };
  if (ch.endsWith("_pa")) return { unit: "Pa", scale: 1 };
  if (ch.endsWith("_gauss")) return { unit: "G", scale: 1 };
  return { unit: "", scale: 1 };
}

/** A panel's title: its units, and its channels when they are few. */
export function panelTitle(channels: string[]): string {
  const units = [...new Set(channels.map((c) => unitOf(c).unit).filter(Boolean))];
  const names = channels.length <= 3 ? channels.join(", ") : `${channels.slice(0, 2).join(", ")} +${channels.length - 2}`;
  return units.length ? `${names} (${units.join(", ")})` : names;
}

export const PALETTE = ["#4fc3f7", "#ffb74d", "#aed581", "#f06292", "#ba68c8", "#4db6ac", "#fff176", "#e57373", "#90a4ae", "#a1887f"];

/** The panels the page opens with (no view in the URL). */
export const DEFAULT_PANELS: string[][] = [
  ["roll_rad", "pitch_rad"],
  ["yaw_rad"],
  ["p_radps", "q_radps", "r_radps"],
  ["airspeed_mps"],
  ["alt_agl_m"],
  ["pos_throttle_norm"],
  ["pos_front_left_aileron_rad", "pos_front_right_aileron_rad", "pos_left_ruddervator_rad", "pos_right_ruddervator_rad"],
];

export const MAX_PANELS = 16;
export const MAX_PANEL_CHANNELS = 8;
export const MAX_OVERLAYS = 12;

export type FlightAlign = "none" | "xcorr";
export const FLIGHT_ALIGNS: FlightAlign[] = ["none", "xcorr"];
/** The channel a flight is aligned on by cross-correlation (sharp peaks: the lag is found well). */
export const FLIGHT_ALIGN_CHANNEL = "imu_q_radps";

export interface View {
  panels: string[][];
  /** other runs whose same channels are overlaid (dashed) */
  overlays: number[];
  /** replay cursor time (s), null when not set */
  t: number | null;
  /** a real flight whose matching observables are overlaid (dotted), absent when none */
  flight?: number;
  /** how the flight is put on the run's time base (absent: not at all) */
  flightAlign?: FlightAlign;
}

const NAME = /^[a-z][a-z0-9_]{0,63}$/;

/**
 * The view in a URL query: `p` once per panel (its channels comma-separated), `o` the overlaid run ids, `t` the
 * cursor time. Absent `p`: the default panels; absent `o`: the baseline (when there is one). Malformed parts are
 * dropped, counts bounded.
 */
export function decodeView(sp: URLSearchParams, baselineId: number | null = null): View {
  const raw = sp.getAll("p");
  const panels = raw.length
    ? raw
        .map((p) => [...new Set(p.split(",").map((c) => c.trim()).filter((c) => NAME.test(c)))].slice(0, MAX_PANEL_CHANNELS))
        .filter((p) => p.length > 0)
        .slice(0, MAX_PANELS)
    : DEFAULT_PANELS.map((p) => [...p]);
  const o = sp.get("o");
  const overlays =
    o === null
      ? baselineId
        ? [baselineId]
        : []
      : [...new Set(o.split(",").map(Number).filter((n) => Number.isSafeInteger(n) && n > 0))].slice(0, MAX_OVERLAYS);
  const tRaw = sp.get("t");
  const t = tRaw !== null && tRaw.trim() !== "" && Number.isFinite(Number(tRaw)) ? Number(tRaw) : null;
  const f = Number(sp.get("f") ?? "");
  if (!Number.isSafeInteger(f) || f <= 0) return { panels, overlays, t };
  const fa = sp.get("fa");
  return { panels, overlays, t, flight: f, flightAlign: FLIGHT_ALIGNS.find((a) => a === fa) ?? "none" };
}

/**
 * The query of the page's URL as it is now (HashRouter: after the `?` in the hash). Two writers (the replay's
 * time, the panels) must start from this, not from their last render's copy, or one undoes the other.
 */
export function currentQuery(hash: string = window.location.hash): URLSearchParams {
  const i = hash.indexOf("?");
  return new URLSearchParams(i < 0 ? "" : hash.slice(i + 1));
}

/** The view written into `sp` (other parameters kept); `p=` with nothing when every panel was removed. */
export function encodeView(view: View, sp: URLSearchParams = new URLSearchParams()): URLSearchParams {
  const out = new URLSearchParams(sp);
  out.delete("p");
  out.delete("o");
  out.delete("t");
  out.delete("f");
  out.delete("fa");
  if (view.panels.length === 0) out.append("p", "");
  for (const p of view.panels) out.append("p", p.join(","));
  out.set("o", view.overlays.join(","));
  if (view.t !== null) out.set("t", view.t.toFixed(2));
  if (view.flight) {
    out.set("f", String(view.flight));
    out.set("fa", view.flightAlign ?? "none");
  }
  return out;
}

/**
 * The flight channel a run's channel is drawn against: the same name, else the measured (or, failing that,
 * estimated) channel of the same quantity (roll_rad → imu_roll_rad, alt_m → gps_alt_m, airspeed_mps →
 * fc_airspeed_mps); never a target; null when the flight records none (a log has the observables only,
 * docs/flights.md §1).
 */
export function flightChannelFor(ch: string, flightChannels: string[]): string | null {
  if (flightChannels.includes(ch)) return ch;
  const same = counterparts(ch, flightChannels).filter((c) => !c.includes("_cmd_"));
  // a sensor's first, else the flight computer's own estimate (a log's airspeed is fc_airspeed_mps)
  return same.find((c) => groupOf(c) === "measured") ?? same.find((c) => groupOf(c) === "estimated") ?? null;
}

/** The flight channels a set of panels needs (each once). */
export function flightChannelsFor(panels: string[][], flightChannels: string[]): string[] {
  const out = new Set<string>();
  for (const ch of panels.flat()) {
    const f = flightChannelFor(ch, flightChannels);
    if (f) out.add(f);
  }
  return [...out];
}

/**
 * A flight's series on the run's time base. The compare route has the flight as A and the run as B with
 * "B's time = A's time + lag" (docs/flights.md §4): a flight sample at t is drawn at t + lag.
 */
export function shiftSeries(s: Series | undefined, lagS: number): Series | undefined {
  if (!s || lagS === 0) return s;
  return { ...s, t_s: s.t_s.map((t) => t + lagS) };
}

/** An overlaid flight: its label, its channels, its series (on its own time base) and the alignment lag. */
export interface FlightOverlay {
  label: string;
  channels: string[];
  series: SeriesMap;
  lagS: number;
}

const FLIGHT_COLOR = "#eceff1";

/** One line of a panel: what TimeChart draws (components/TimeChart.tsx `SeriesDef`). */
export interface Line {
  label: string;
  color: string;
  dash?: number[];
  width?: number;
  unit?: string;
  codes?: readonly string[];
}

/** Names of the integer-coded label channels (docs/timeseries.md "Label codes"). */
export const CODES: Record<string, readonly string[]> = { phase: phaseValues, mode: flightModeValues, fault_active: ["no", "yes"] };

export type SeriesMap = Record<string, Series | undefined>;

const DASHES = [[6, 4], [2, 3], [10, 3, 2, 3], [4, 4], [12, 6]];

/**
 * A panel's lines and data: this run's channels (solid), then the same channels of each overlaid run
 * (dashed), all on one time base (`alignSeries`), units converted, headings unwrapped.
 */
export function panelSeries(
  channels: string[],
  main: SeriesMap,
  overlays: { runId: number; label: string; series: SeriesMap }[] = [],
  flight: FlightOverlay | null = null,
): { lines: Line[]; data: uPlot.AlignedData } {
  const lines: Line[] = [];
  const list: (Series | undefined)[] = [];
  const scale: number[] = [];
  const hold: boolean[] = [];
  const add = (s: Series | undefined, ch: string, line: Line) => {
    list.push(isHeading(ch) ? unwrapSeries(s) : s);
    scale.push(unitOf(ch).scale);
    hold.push(isDiscrete(ch));
    lines.push({ ...line, unit: unitOf(ch).unit || undefined, codes: CODES[ch] });
  };
  channels.forEach((ch, i) => add(main[ch], ch, { label: ch, color: PALETTE[i % PALETTE.length] }));
  overlays.forEach((o, k) =>
    channels.forEach((ch, i) =>
      add(o.series[ch], ch, {
        label: `${ch} · ${o.label}`,
        // one channel: a colour per run (a sweep reads apart); several: the channel's colour, a dash per run
        color: channels.length === 1 ? PALETTE[(k + 1) % PALETTE.length] : PALETTE[i % PALETTE.length] + "aa",
        dash: DASHES[k % DASHES.length],
        width: 1,
      }),
    ),
  );
  if (flight) {
    // the flight's counterpart of each channel, once per panel (roll_rad and imu_roll_rad both meet imu_roll_rad)
    const drawn = new Set<string>();
    for (const ch of channels) {
      const f = flightChannelFor(ch, flight.channels);
      if (!f || drawn.has(f)) continue;
      drawn.add(f);
      add(shiftSeries(flight.series[f], flight.lagS), f, { label: `${f} · ${flight.label}`, color: FLIGHT_COLOR, dash: [1, 3], width: 1.5 });
    }
  }
  return { lines, data: alignSeries(list, scale, hold) };
}
