import { useQuery } from "@tanstack/react-query";
import { useState } from "react";
import { Link, useParams } from "react-router-dom";
import { api, unwrap } from "../api/client";
import { exportFormatValues } from "../api/schema";
import DiagnosisScores from "../components/DiagnosisScores";
import SensitivityChart from "../components/SensitivityChart";
import { ExportLinks, ReportLinks } from "../components/Downloads";
import { Empty, ErrorBox, Loading, OutcomeBadge, Section, StatusBadge } from "../components/ui";
import { metricDisplay } from "../lib/format";
import { type MatrixEntry, matrixRows, outcomeTotals } from "../lib/matrix";
import { cellRunsHref } from "../lib/runsList";
import { OUTCOMES, outcomeColors, outcomeLabel } from "../lib/outcome";

const FORMATS = exportFormatValues;

export default function CampaignReport() {
  const id = Number(useParams().id);
  const [sel, setSel] = useState<MatrixEntry | null>(null);
  const rep = useQuery({
    queryKey: ["campaign-report", id],
    queryFn: async () => unwrap(await api.GET("/api/v1/campaigns/{campaign_id}/report", { params: { path: { campaign_id: id } } })),
    refetchInterval: (q) => (q.state.data && ["running", "queued"].includes(q.state.data.status) ? 3000 : false),
  });
  const dx = useQuery({
    queryKey: ["campaign-diagnosis", id],
    queryFn: async () => unwrap(await api.GET("/api/v1/campaigns/{campaign_id}/diagnosis", { params: { path: { campaign_id: id } } })),
    refetchInterval: () => (rep.data && ["running", "queued"].includes(rep.data.status) ? 5000 : false),
  });
  if (rep.isLoading) return <Loading what="loading report" />;
  if (rep.error) return <ErrorBox error={rep.error} retry={() => rep.refetch()} />;
  const r = rep.data!;
  const rows = matrixRows(r);
  const totals = outcomeTotals(r);
  return (
    <div className="page report">
      <div className="titlebar">
        <h1>
          Damage report · campaign #{r.campaign_id} {r.name} <StatusBadge status={r.status} />
        </h1>
        <div className="actions no-print">
          <Link className="button" to={`/campaigns/${id}`}>
            campaign
          </Link>
          <button type="button" onClick={() => window.print()}>
            Print
          </button>
          <ReportLinks path={`/api/v1/campaigns/${id}/report`} ready={r.progress.completed > 0} />
          <ExportLinks path={`/api/v1/campaigns/${id}/export`} name={`campaign_${id}`} formats={FORMATS} label="export " />
        </div>
      </div>
      <Section title="Matrix: fault × phase of onset → effect">
        <div className="legend">
          {OUTCOMES.map((o) => (
            <span key={o} className="count">
              <OutcomeBadge outcome={o} /> {totals[o] ?? 0}
            </span>
          ))}
          <span className="muted">a cell shows the worst outcome of its runs; open it for the runs and figures</span>
        </div>
        {!rows.length ? (
          <Empty>This campaign has no fault runs.</Empty>
        ) : (
          <table className="matrix" data-testid="matrix">
            <thead>
              <tr>
                <th scope="col">fault</th>
                {r.phases.map((p) => (
                  <th key={p} scope="col">
                    {p}
                  </th>
                ))}
              </tr>
            </thead>
            <tbody>
              {rows.map((row) => (
                <tr key={row.fault}>
                  <th scope="row">
                    <code>{row.fault}</code>
                  </th>
                  {row.cells.map((c, i) => {
                    if (!c) return <td key={i} className="na">—</td>;
                    const col = outcomeColors(c.outcome);
                    const selected = sel?.fault === c.fault && sel?.phase === c.phase;
                    return (
                      <td key={i}>
                        <button
                          type="button"
                          className={`cell${selected ? " selected" : ""}`}
                          style={{ background: col.bg, color: col.fg }}
                          data-outcome={c.outcome ?? ""}
                          aria-label={`${c.fault} in ${c.phase}: ${outcomeLabel(c.outcome)}, ${c.nRuns} runs`}
                          onClick={() => setSel(selected ? null : c)}
                        >
                          {outcomeLabel(c.outcome)}
                          <small>
                            {c.done}/{c.nRuns} run{c.nRuns === 1 ? "" : "s"}
                          </small>
                        </button>
                      </td>
                    );
                  })}
                </tr>
              ))}
            </tbody>
          </table>
        )}
      </Section>
      {sel && (
        <Section title={`${sel.fault} · ${sel.phase}`} actions={<button type="button" className="no-print" onClick={() => setSel(null)}>close</button>}>
          <div className="grid2" data-testid="cell-detail">
            <div>
              <h3>Runs</h3>
              <table className="table compact">
                <thead>
                  <tr>
                    <th>run</th>
                    <th>params</th>
                    <th>outcome</th>
                  </tr>
                </thead>
                <tbody>
                  {sel.runs.map((x) => (
                    <tr key={x.run_id}>
                      <td>
                        <Link to={`/runs/${x.run_id}`}>run {x.run_id}</Link>
                      </td>
                      <td className="muted">{x.params ? JSON.stringify(x.params) : ""}</td>
                      <td>
                        <OutcomeBadge outcome={x.outcome} />
                      </td>
                    </tr>
                  ))}
                </tbody>
              </table>
              {sel.nRuns > sel.runs.length && (
                <p className="muted" data-testid="cell-more">
                  the first {sel.runs.length} of {sel.nRuns} runs ·{" "}
                  <Link to={cellRunsHref(id, sel.fault, sel.phase)}>
                    all {sel.nRuns} runs of this cell
                  </Link>
                </p>
              )}
            </div>
            <div>
              <h3>Figures (min / mean / max)</h3>
              <table className="table compact">
                <tbody>
                  {Object.entries(sel.cell?.figures ?? {}).map(([k, f]) => (
                    <tr key={k}>
                      <td>{metricDisplay(k, f.mean).label}</td>
                      <td>
                        {metricDisplay(k, f.min).value} / {metricDisplay(k, f.mean).value} / {metricDisplay(k, f.max).value}
                      </td>
                    </tr>
                  ))}
                </tbody>
              </table>
            </div>
          </div>
        </Section>
      )}
      {(r.curves ?? []).length > 0 && (
        <Section title="Sensitivity: share of runs worse than nominal (red) and median miss distance (blue) against the amplitude">
          <div className="sensitivity-grid">
            {(r.curves ?? []).map((c) => (
              <SensitivityChart key={`${c.fault}-${c.param}-${c.phase}`} curve={c} />
            ))}
          </div>
        </Section>
      )}
      <Section title="Damage analysis: judged fault mode against the injected one">
        {dx.isLoading ? <Loading what="loading diagnosis scores" /> : dx.error ? <ErrorBox error={dx.error} /> : dx.data ? <DiagnosisScores data={dx.data} /> : null}
      </Section>
      <Section title="Figures behind each cell">
        <table className="table compact print-full">
          <thead>
            <tr>
              <th>fault</th>
              <th>phase</th>
              <th>effect</th>
              <th>miss distance</th>
              <th>altitude lost</th>
              <th>peak roll dev</th>
              <th>detection</th>
              <th>mode changes</th>
            </tr>
          </thead>
          <tbody>
            {rows.flatMap((row) =>
              row.cells
                .filter((c): c is MatrixEntry => !!c)
                .map((c) => {
                  const f = c.cell?.figures ?? {};
                  const v = (k: string) => (f[k] ? metricDisplay(k, f[k].mean).value : "—");
                  return (
                    <tr key={`${c.fault}-${c.phase}`}>
                      <td>
                        <code>{c.fault}</code>
                      </td>
                      <td>{c.phase}</td>
                      <td>
                        <OutcomeBadge outcome={c.outcome} />
                      </td>
                      <td>{v("miss_distance_m")}</td>
                      <td>{v("altitude_lost_m")}</td>
                      <td>{v("peak_roll_dev_rad")}</td>
                      <td>{v("detection_time_s")}</td>
                      <td>{v("mode_changes")}</td>
                    </tr>
                  );
                }),
            )}
          </tbody>
        </table>
      </Section>
      <Section title="Baselines (fault-free)">
        {!r.baselines.length ? (
          <Empty>No baseline runs.</Empty>
        ) : (
          <table className="table compact">
            <tbody>
              {r.baselines.map((bl) => (
                <tr key={bl.run_id}>
                  <td>
                    <Link to={`/runs/${bl.run_id}`}>{bl.key}</Link>
                  </td>
                  <td>
                    <OutcomeBadge outcome={bl.outcome} />
                  </td>
                  <td className="muted">
                    {bl.metrics ? `miss ${metricDisplay("miss_distance_m", bl.metrics.miss_distance_m).value}, flight ${metricDisplay("flight_time_s", bl.metrics.flight_time_s).value}` : ""}
                  </td>
                </tr>
              ))}
            </tbody>
          </table>
        )}
        {r.n_baselines > r.baselines.length && (
          <p className="muted" data-testid="baselines-more">
            the first {r.baselines.length} of {r.n_baselines} baselines ·{" "}
            <Link to={cellRunsHref(id, "baseline", "-")}>all {r.n_baselines} baselines</Link>
          </p>
        )}
      </Section>
    </div>
  );
}
