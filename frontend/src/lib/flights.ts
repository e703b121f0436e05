// Flights (docs/user-guide.md "Flights"): the upload with progress (XMLHttpRequest: fetch reports no upload
// progress), byte sizes, and which chart panels a flight's channels can fill.
import { ApiError, errorMessage, getToken, type Schemas } from "../api/client";
import { RAD2DEG } from "./format";

export type Flight = Schemas["FlightOut"];
export type FlightDetail = Schemas["FlightDetail"];

/** A byte count as B, kB, MB or GB (powers of 1024, as the upload limit is set). */
export function fmtBytes(n: number | null | undefined): string {
  if (n === null || n === undefined || !Number.isFinite(n) || n < 0) return "—";
  const units = ["B", "kB", "MB", "GB"];
  let v = n;
  let i = 0;
  while (v >= 1024 && i < units.length - 1) {
    v /= 1024;
    i += 1;
  }
  return i === 0 ? `${v} B` : `${v.toFixed(v < 10 ? 2 : 1)} ${units[i]}`;
}

/** The message of a failed upload: the server's own (`detail`) when it sent one, else the status. */
export function uploadError(status: number, body: string): ApiError {
  let parsed: unknown = null;
  try {
    parsed = JSON.parse(body);
  } catch {
    parsed = null;
  }
  const e = parsed as { field?: string } | null;
  if (parsed && typeof parsed === "object" && "detail" in parsed) return new ApiError(status, errorMessage(parsed), e?.field);
  if (status === 0) return new ApiError(0, "the upload did not reach the server (connection lost)");
  return new ApiError(status, `upload failed: HTTP ${status}${body ? ` ${body.slice(0, 200)}` : ""}`);
}

export interface UploadProgress {
  loaded: number;
  total: number;
}

export interface UploadRequest {
  file: Blob & { name?: string };
  mapping?: (Blob & { name?: string }) | null;
  name?: string;
  onProgress?: (p: UploadProgress) => void;
  /** for tests: the request object to use */
  xhr?: UploadTransport;
}

/** The part of XMLHttpRequest the upload uses (a test passes its own). */
export interface UploadTransport {
  status: number;
  responseText: string;
  upload: { onprogress: ((ev: ProgressEvent) => void) | null };
  onload: ((ev: ProgressEvent) => unknown) | null;
  onerror: ((ev: ProgressEvent) => unknown) | null;
  onabort: ((ev: ProgressEvent) => unknown) | null;
  open(method: string, url: string): void;
  setRequestHeader(name: string, value: string): void;
  send(body: FormData): void;
  abort(): void;
}

/** POST the log (and mapping) to /api/v1/flights as multipart form data; resolves with the stored flight. */
export function uploadFlight(req: UploadRequest): { promise: Promise<FlightDetail>; abort: () => void } {
  const xhr: UploadTransport = req.xhr ?? new XMLHttpRequest();
  const form = new FormData();
  form.append("file", req.file, req.file.name ?? "flight.log");
  if (req.mapping) form.append("mapping", req.mapping, req.mapping.name ?? "mapping.yaml");
  if (req.name && req.name.trim()) form.append("name", req.name.trim());
  const promise = new Promise<FlightDetail>((resolve, reject) => {
    xhr.open("POST", "/api/v1/flights");
    const token = getToken();
    if (token) xhr.setRequestHeader("Authorization", `Bearer ${token}`);
    xhr.upload.onprogress = (ev: ProgressEvent) => {
      if (ev.lengthComputable) req.onProgress?.({ loaded: ev.loaded, total: ev.total });
    };
    xhr.onload = () => {
      if (xhr.status >= 200 && xhr.status < 300) {
        try {
          resolve(JSON.parse(xhr.responseText) as FlightDetail);
        } catch {
          reject(new ApiError(xhr.status, "the server's answer is not JSON"));
        }
      } else reject(uploadError(xhr.status, xhr.responseText));
    };
    xhr.onerror = () => reject(uploadError(xhr.status, xhr.responseText ?? ""));
    xhr.onabort = () => reject(new ApiError(0, "upload cancelled"));
    xhr.send(form);
  });
  return { promise, abort: () => xhr.abort() };
}

/** A fraction 0..1 of an upload, 0 before the size is known. */
export function uploadFraction(p: UploadProgress | null): number {
  if (!p || p.total <= 0) return 0;
  return Math.min(1, Math.max(0, p.loaded / p.total));
}

export interface Panel {
  title: string;
  ch: string[];
  labels: string[];
  scale: number[];
  colors: string[];
  unwrap?: boolean;
}

const D = RAD2DEG;
const C = ["#4fc3f7", "#ffb74d", "#aed581", "#f06292"];
// what a ground station or log has (the observables, docs/diagnosis.md §1), not the simulator's truth
export const FLIGHT_PANELS: Panel[] = [
  { title: "AHRS roll / pitch (°)", ch: ["imu_roll_rad", "imu_pitch_rad"], labels: ["roll", "pitch"], scale: [D, D], colors: C },
  { title: "AHRS heading (°, unwrapped)", ch: ["imu_yaw_rad"], labels: ["yaw"], scale: [D], colors: ["#aed581"], unwrap: true },
  { title: "gyro rates (°/s)", ch: ["imu_p_radps", "imu_q_radps", "imu_r_radps"], labels: ["p", "q", "r"], scale: [D, D, D], colors: C },
  { title: "specific force (m/s²)", ch: ["imu_ax_mps2", "imu_ay_mps2", "imu_az_mps2"], labels: ["ax", "ay", "az"], scale: [1, 1, 1], colors: C },
  { title: "airspeed (m/s)", ch: ["fc_airspeed_mps"], labels: ["airspeed"], scale: [1], colors: ["#ba68c8"] },
  { title: "pitot differential pressure (Pa)", ch: ["air_diff_pressure_pa"], labels: ["Δp"], scale: [1], colors: ["#ba68c8"] },
  { title: "altitude (m)", ch: ["baro_alt_m", "gps_alt_m"], labels: ["baro", "GPS MSL"], scale: [1, 1], colors: ["#81c784", "#4fc3f7"] },
  { title: "GPS velocity (m/s)", ch: ["gps_vn_mps", "gps_ve_mps", "gps_vd_mps"], labels: ["north", "east", "down"], scale: [1, 1, 1], colors: C },
  { title: "throttle command (%)", ch: ["cmd_throttle_norm"], labels: ["throttle"], scale: [100], colors: ["#e57373"] },
];

/** The panels that have at least one of `channels`, each with only the channels present. */
export function flightPanels(channels: readonly string[], panels: Panel[] = FLIGHT_PANELS): Panel[] {
  const have = new Set(channels);
  const out: Panel[] = [];
  for (const p of panels) {
    const idx = p.ch.map((c, i) => (have.has(c) ? i : -1)).filter((i) => i >= 0);
    if (!idx.length) continue;
    out.push({
      ...p,
      ch: idx.map((i) => p.ch[i]),
      labels: idx.map((i) => p.labels[i]),
      scale: idx.map((i) => p.scale[i]),
      colors: idx.map((i) => p.colors[i]),
    });
  }
  return out;
}

/** Servo command channels of a flight (`cmd_*_rad`), drawn in one panel in degrees. */
export function commandPanel(channels: readonly string[]): Panel | null {
  const ch = channels.filter((c) => c.startsWith("cmd_") && c.endsWith("_rad"));
  if (!ch.length) return null;
  return {
    title: "surface commands (°)",
    ch,
    labels: ch.map((c) => c.slice(4, -4).replace(/_/g, " ")),
    scale: ch.map(() => D),
    colors: ch.map((_, i) => C[i % C.length]),
  };
}

/** The aircraft a campaign flies: its name, and a fitted variant's name and the scales it changes. */
export function aircraftText(spec: Record<string, unknown>): string {
  const v = spec.variant as { variant?: string; scales?: Record<string, number>; fitted_from?: string | null } | null | undefined;
  if (!v) return `${String(spec.aircraft)} (as documented)`;
  const changed = Object.entries(v.scales ?? {})
    .filter(([, x]) => x !== 1)
    .map(([k, x]) => `${k} ×${x}`);
  return `${String(spec.aircraft)} · variant ${v.variant}${changed.length ? ` (${changed.join(", ")})` : " (all scales 1)"}${v.fitted_from ? ` · fitted from ${v.fitted_from.slice(0, 19)}…` : ""}`;
}

