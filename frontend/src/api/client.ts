// The typed API client. `schema.ts` is GENERATED from the backend's OpenAPI (make frontend-client), types and
// enum values both; never edit it by hand. This file only wires auth and error handling around openapi-fetch.
import createClient, { type Middleware } from "openapi-fetch";
import type { components, paths } from "./schema";

export type Schemas = components["schemas"];
export type Campaign = Schemas["CampaignOut"];
export type CampaignDetail = Schemas["CampaignDetail"];
export type CampaignReport = Schemas["CampaignReport"];
export type MatrixCell = Schemas["MatrixCell"];
export type CellRun = Schemas["CellRun"];
export type Run = Schemas["RunOut"];
export type RunDetail = Schemas["RunDetail"];
export type RunEvent = Schemas["EventOut"];
export type Worker = Schemas["WorkerOut"];
export type User = Schemas["UserOut"];
export type Timeseries = Schemas["TimeseriesOut"];
export type FaultInfo = Schemas["FaultInfo"];
export type FaultParamInfo = Schemas["FaultParamInfo"];
export type Mission = Schemas["MissionOut"];
export type Aircraft = Schemas["AircraftInfo"];
export type ViewerStatus = Schemas["ViewerStatus"];
export type ViewerView = Schemas["ViewerView"];
export type Outcome = Schemas["Outcome"];
export type RunStatus = Schemas["RunStatus"];
export type LiveMessage = Schemas["LiveViewerMessage"];
export type LiveFrame = Schemas["LiveFrame"];
export type LiveEvent = Schemas["LiveEvent"];
export type Diagnosis = Schemas["Diagnosis"];
export type RunDiagnosis = Schemas["RunDiagnosis"];
export type CampaignDiagnosis = Schemas["CampaignDiagnosis"];

// The sign-in is kept in localStorage so that every tab of the platform shares it (a shared link opens signed
// in); a sign-in or sign-out in one tab reaches the others through the `storage` event (auth.tsx).
export const TOKEN_KEY = "uavsim.token";
let token: string | null = localStorage.getItem(TOKEN_KEY);
let onUnauthorized: (() => void) | null = null;

export function getToken(): string | null {
  return token;
}
export function setToken(t: string | null): void {
  token = t;
  if (t) localStorage.setItem(TOKEN_KEY, t);
  else localStorage.removeItem(TOKEN_KEY);
}
/** Take the token another tab stored (or removed) into this tab. */
export function adoptStoredToken(): string | null {
  token = localStorage.getItem(TOKEN_KEY);
  return token;
}
export function setUnauthorizedHandler(fn: (() => void) | null): void {
  onUnauthorized = fn;
}

const auth: Middleware = {
  onRequest({ request }) {
    if (token) request.headers.set("Authorization", `Bearer ${token}`);
    return request;
  },
  onResponse({ response }) {
    if (response.status === 401 && token) onUnauthorized?.();
    return response;
  },
};

export const api = createClient<paths>({ baseUrl: "" });
api.use(auth);

/** An API error with the backend's message (and the field it names, when it names one). */
export class ApiError extends Error {
  status: number;
  field?: string;
  constructor(status: number, message: string, field?: string) {
    super(message);
    this.status = status;
    this.field = field;
  }
}

export function errorMessage(err: unknown): string {
  if (!err) return "unknown error";
  if (typeof err === "string") return err;
  if (err instanceof Error) return err.message;
  const e = err as { detail?: unknown; message?: string };
  if (typeof e.detail === "string") return e.detail;
  if (Array.isArray(e.detail))
    return e.detail.map((d: { loc?: unknown[]; msg?: string }) => `${(d.loc ?? []).join(".")}: ${d.msg}`).join("; ");
  return e.message ?? JSON.stringify(err);
}

/** Unwrap an openapi-fetch result: the data, or throw an ApiError with the backend's message. */
export function unwrap<T>(res: { data?: T; error?: unknown; response: Response }): T {
  if (res.error !== undefined || !res.response.ok) {
    const e = res.error as { field?: string } | undefined;
    throw new ApiError(res.response.status, errorMessage(res.error ?? res.response.statusText), e?.field);
  }
  return res.data as T;
}

/** Download a file from an authenticated endpoint (exports) through a blob URL. */
export async function download(path: string, filename: string): Promise<void> {
  const res = await fetch(path, { headers: token ? { Authorization: `Bearer ${token}` } : {} });
  if (!res.ok) throw new ApiError(res.status, errorMessage(await res.json().catch(() => res.statusText)));
  const blob = await res.blob();
  const cd = res.headers.get("Content-Disposition") ?? "";
  const m = /filename="?([^";]+)"?/.exec(cd);
  const url = URL.createObjectURL(blob);
  const a = document.createElement("a");
  a.href = url;
  a.download = m?.[1] ?? filename;
  document.body.appendChild(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 10_000);
}

export function wsUrl(path: string): string {
  const proto = location.protocol === "https:" ? "wss:" : "ws:";
  return `${proto}//${location.host}${path}`;
}
