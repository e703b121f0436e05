// Model validation on a flight's page: compare it (A, the reference) with a run or another flight (B) through
// GET /flights/{id}/compare, and show per channel RMSE, max error, correlation and Theil's U, with links to
// the comparison's validation report (HTML, PDF).
import { useMutation } from "@tanstack/react-query";
import { useState } from "react";
import { api, type Schemas, unwrap } from "../api/client";
import { fmt } from "../lib/format";
import { ReportLinks } from "./Downloads";
import { ErrorBox } from "./ui";

export type Comparison = Schemas["Comparison"];

/** A metric in the channel's own unit: angles and rates shown in degrees. */
export function metricText(channel: string, v: number): string {
  if (channel.endsWith("_radps")) return `${fmt((v * 180) / Math.PI, 3)} °/s`;
  if (channel.endsWith("_rad")) return `${fmt((v * 180) / Math.PI, 3)} °`;
  const unit = /_(m|mps|mps2|pa)$/.exec(channel)?.[1];
  const units: Record<string, string> = { m: "m", mps: "m/s", mps2: "m/s²", pa: "Pa" };
  return unit ? `${fmt(v, 3)} ${units[unit]}` : fmt(v, 4);
}

export function ComparisonTable({ c }: { c: Comparison }) {
  return (
    <>
      <p className="muted" data-testid="comparison-head">
        A = {c.a} · B = {c.b} · alignment {c.alignment}
        {c.alignment !== "none" ? ` (B = A ${c.lag_s >= 0 ? "+" : "−"} ${fmt(Math.abs(c.lag_s), 2)} s)` : ""} · {fmt(c.overlap_s, 1)} s
        overlap at {fmt(c.rate_hz, 1)} Hz
      </p>
      <table className="table compact" data-testid="comparison">
        <thead>
          <tr>
            <th>channel</th>
            <th>samples</th>
            <th>RMSE</th>
            <th>max error</th>
            <th>correlation r</th>
            <th title="Theil's inequality coefficient: 0 a perfect match, 1 the worst">Theil's U</th>
          </tr>
        </thead>
        <tbody>
          {c.channels.map((m) => (
            <tr key={m.channel}>
              <td>
                <code>{m.channel}</code>
              </td>
              <td>{m.n}</td>
              <td>{metricText(m.channel, m.rmse)}</td>
              <td>{metricText(m.channel, m.max_abs_error)}</td>
              <td>{m.correlation === null || m.correlation === undefined ? "—" : fmt(m.correlation, 4)}</td>
              <td>{m.theil_u === null || m.theil_u === undefined ? "—" : fmt(m.theil_u, 4)}</td>
            </tr>
          ))}
        </tbody>
      </table>
    </>
  );
}

export interface CompareQuery {
  against: "run" | "flight";
  id: number;
  align: "none" | "event" | "channel";
  alignValue: string;
}

/** The query parameters of GET /flights/{id}/compare for a form's choice. */
export function compareParams(q: CompareQuery): Record<string, string | number> {
  const out: Record<string, string | number> = q.against === "run" ? { run_id: q.id } : { flight_id: q.id };
  if (q.align === "event" && q.alignValue.trim()) out.align_event = q.alignValue.trim();
  if (q.align === "channel" && q.alignValue.trim()) out.align_channel = q.alignValue.trim();
  return out;
}

export default function FlightCompare({ flightId }: { flightId: number }) {
  const [q, setQ] = useState<CompareQuery>({ against: "run", id: 0, align: "none", alignValue: "" });
  const run = useMutation({
    mutationFn: async (query: CompareQuery) =>
      unwrap(
        await api.GET("/api/v1/flights/{flight_id}/compare", {
          params: { path: { flight_id: flightId }, query: compareParams(query) },
        }),
      ),
  });
  return (
    <div>
      <form
        className="inline"
        onSubmit={(e) => {
          e.preventDefault();
          run.mutate(q);
        }}
      >
        <label className="inline">
          compare with
          <select aria-label="compare with" value={q.against} onChange={(e) => setQ({ ...q, against: e.target.value as CompareQuery["against"] })}>
            <option value="run">run</option>
            <option value="flight">flight</option>
          </select>
        </label>
        <input aria-label="id to compare with" type="number" min={1} value={q.id || ""} onChange={(e) => setQ({ ...q, id: Number(e.target.value) })} placeholder="id" />
        <label className="inline">
          align
          <select aria-label="alignment" value={q.align} onChange={(e) => setQ({ ...q, align: e.target.value as CompareQuery["align"] })}>
            <option value="none">not (same t = 0)</option>
            <option value="event">on an event</option>
            <option value="channel">by cross-correlation of</option>
          </select>
        </label>
        {q.align !== "none" && (
          <input
            aria-label="alignment event or channel"
            value={q.alignValue}
            onChange={(e) => setQ({ ...q, alignValue: e.target.value })}
            placeholder={q.align === "event" ? "e.g. level or mode:inertial" : "e.g. imu_q_radps"}
          />
        )}
        <button type="submit" className="primary" disabled={!q.id || run.isPending}>
          Compare
        </button>
      </form>
      {run.error && <ErrorBox error={run.error} />}
      {run.data && <ComparisonTable c={run.data} />}
      {run.data && run.variables && (
        <div className="exports no-print" data-testid="validation-report">
          validation report:{" "}
          <ReportLinks
            path={`/api/v1/flights/${flightId}/compare/report`}
            ready={true}
            query={Object.fromEntries(Object.entries(compareParams(run.variables)).map(([k, v]) => [k, String(v)]))}
          />
        </div>
      )}
    </div>
  );
}
