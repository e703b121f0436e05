import { Link } from "react-router-dom";
import type { Run, Schemas } from "../api/client";
import { fmtDuration } from "../lib/format";
import { OutcomeBadge, StatusBadge } from "./ui";

type SortCol = Schemas["RunSort"];
export interface TableSort {
  sort: SortCol;
  order: Schemas["SortOrder"];
  onSort: (c: SortCol) => void;
}

/** A header cell; a button that sorts on its column when the table is sortable. */
function Th({ label, col, s }: { label: string; col?: SortCol; s?: TableSort }) {
  if (!s || !col) return <th>{label}</th>;
  const active = s.sort === col;
  return (
    <th aria-sort={active ? (s.order === "asc" ? "ascending" : "descending") : "none"}>
      <button type="button" className="th-sort" onClick={() => s.onSort(col)} data-testid={`sort-${col}`}>
        {label} <span className="muted">{active ? (s.order === "asc" ? "▲" : "▼") : "↕"}</span>
      </button>
    </th>
  );
}

export default function RunTable({ runs, showCampaign = false, sort }: { runs: Run[]; showCampaign?: boolean; sort?: TableSort }) {
  return (
    <table className="table" data-testid="runs">
      <thead>
        <tr>
          <Th label="run" col="id" s={sort} />
          {showCampaign && <Th label="campaign" col="campaign_id" s={sort} />}
          <Th label="key" col="key" s={sort} />
          <Th label="fault" col="fault_id" s={sort} />
          <Th label="phase" col="phase" s={sort} />
          <Th label="rep" col="repetition" s={sort} />
          <Th label="status" col="status" s={sort} />
          <Th label="outcome" col="outcome" s={sort} />
          <Th label="wall time" col="wall_time_s" s={sort} />
          <th />
        </tr>
      </thead>
      <tbody>
        {runs.map((r) => (
          <tr key={r.id} data-run-id={r.id}>
            <td>{r.id}</td>
            {showCampaign && (
              <td>
                <Link to={`/campaigns/${r.campaign_id}`}>#{r.campaign_id}</Link>
              </td>
            )}
            <td>
              <Link to={`/runs/${r.id}`}>{r.key}</Link>
            </td>
            <td>{r.is_baseline ? <em>baseline</em> : r.fault_id}</td>
            <td>{r.phase ?? "—"}</td>
            <td>{r.repetition}</td>
            <td>
              <StatusBadge status={r.status} />
              {r.error && <span className="muted" title={r.error}> ⚠</span>}
            </td>
            <td>
              <OutcomeBadge outcome={r.outcome} />
            </td>
            <td>{fmtDuration(r.wall_time_s)}</td>
            <td className="nowrap">
              {(r.status === "running" || r.status === "queued" || r.status === "pending") && (
                <Link to={`/runs/${r.id}/live`} className="button small">
                  live
                </Link>
              )}{" "}
              {r.status === "completed" && (
                <Link to={`/runs/${r.id}`} className="button small">
                  analysis
                </Link>
              )}
            </td>
          </tr>
        ))}
      </tbody>
    </table>
  );
}
