import { Link } from "react-router-dom";
import type { Run } from "../api/client";
import { fmtDuration } from "../lib/format";
import { OutcomeBadge, StatusBadge } from "./ui";

export default function RunTable({ runs, showCampaign = false }: { runs: Run[]; showCampaign?: boolean }) {
  return (
    <table className="table" data-testid="runs">
      <thead>
        <tr>
          <th>run</th>
          {showCampaign && <th>campaign</th>}
          <th>key</th>
          <th>fault</th>
          <th>phase</th>
          <th>rep</th>
          <th>status</th>
          <th>outcome</th>
          <th>wall time</th>
          <th />
        </tr>
      </thead>
      <tbody>
        {runs.map((r) => (
          <tr key={r.id}>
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
