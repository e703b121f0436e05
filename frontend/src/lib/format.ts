export const RAD2DEG = 180 / Math.PI;

export function fmt(v: number | null | undefined, digits = 1): string {
  if (v === null || v === undefined || !Number.isFinite(v)) return "—";
  const text = v.toFixed(digits);
  // a value that rounds to zero reads "0.0", not "−0.0"
  return /^-0(\.0*)?$/.test(text) ? text.slice(1) : text;
}

export function fmtTime(iso: string | null | undefined): string {
  if (!iso) return "—";
  const d = new Date(iso);
  return d.toLocaleString(undefined, { hour12: false });
}

export function fmtDuration(s: number | null | undefined): string {
  if (s === null || s === undefined || !Number.isFinite(s)) return "—";
  if (s < 60) return `${s.toFixed(1)} s`;
  const m = Math.floor(s / 60);
  return `${m} min ${Math.round(s - m * 60)} s`;
}

/** A metric for display: radians shown in degrees, with the unit from the metric's name suffix. */
export function metricDisplay(name: string, v: unknown): { label: string; value: string } {
  const label = name.replace(/_(m|s|rad|radps|mps)$/, "").replace(/_/g, " ");
  if (typeof v === "boolean") return { label, value: v ? "yes" : "no" };
  if (typeof v !== "number") return { label, value: v === null || v === undefined ? "—" : String(v) };
  if (name.endsWith("_radps")) return { label, value: `${fmt(v * RAD2DEG, 2)} °/s` };
  if (name.endsWith("_rad")) return { label, value: `${fmt(v * RAD2DEG, 2)} °` };
  if (name.endsWith("_mps")) return { label, value: `${fmt(v, 2)} m/s` };
  if (name.endsWith("_m")) return { label, value: `${fmt(v, 1)} m` };
  if (name.endsWith("_s")) return { label, value: `${fmt(v, 2)} s` };
  return { label, value: Number.isInteger(v) ? String(v) : fmt(v, 3) };
}
