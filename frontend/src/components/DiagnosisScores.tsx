// A campaign's diagnosis scores (GET /campaigns/{id}/diagnosis): the mode confusion matrix and per-mode recall.
import type { CampaignDiagnosis } from "../api/client";
import { confusion, pct } from "../lib/diagnosis";

export default function DiagnosisScores({ data }: { data: CampaignDiagnosis }) {
  const c = confusion(data.confusion_mode);
  const d = data.detection_delay_s;
  return (
    <div className="diagnosis-scores" data-testid="diagnosis-scores">
      <p>
        {data.with_signature} of {data.fault_runs} fault runs with a signature · component {pct(data.component_accuracy)} · mode {pct(data.mode_accuracy)} · channel{" "}
        {pct(data.channel_accuracy)} · delay p50 {d.p50 != null ? `${d.p50.toFixed(2)} s` : "—"}, p90 {d.p90 != null ? `${d.p90.toFixed(2)} s` : "—"}
      </p>
      <p className="muted" data-testid="diagnosis-misses">
        misses without a signature: {data.without_signature}
        {data.without_signature_runs.length > 0 && ` (runs ${data.without_signature_runs.join(", ")})`} · false alarms {data.false_alarms} over{" "}
        {data.fault_free_hours.toFixed(3)} fault-free hours
        {data.not_analysed > 0 && ` · ${data.not_analysed} run${data.not_analysed === 1 ? "" : "s"} not analysed yet`}
      </p>
      {c.truths.length === 0 ? (
        <p className="muted">No fault run with a signature has been judged yet.</p>
      ) : (
        <div className="grid2">
          <table className="table compact confusion" data-testid="confusion">
            <caption>true mode (rows) → judged mode (columns)</caption>
            <thead>
              <tr>
                <th scope="col" />
                {c.judged.map((j) => (
                  <th key={j} scope="col">
                    <code>{j}</code>
                  </th>
                ))}
              </tr>
            </thead>
            <tbody>
              {c.truths.map((t) => (
                <tr key={t}>
                  <th scope="row">
                    <code>{t}</code>
                  </th>
                  {c.judged.map((j) => {
                    const n = c.count(t, j);
                    return (
                      <td key={j} data-cell={`${t}|${j}`} className={n ? (t === j ? "hit" : "miss") : "muted"}>
                        {n || "·"}
                      </td>
                    );
                  })}
                </tr>
              ))}
            </tbody>
          </table>
          <table className="table compact" data-testid="per-mode">
            <thead>
              <tr>
                <th>mode</th>
                <th>runs</th>
                <th>recall</th>
                <th>channel</th>
                <th>detected</th>
              </tr>
            </thead>
            <tbody>
              {Object.entries(data.per_mode).map(([m, s]) => (
                <tr key={m} data-mode={m}>
                  <td>
                    <code>{m}</code>
                  </td>
                  <td>{s.runs}</td>
                  <td>{pct(s.recall, 0)}</td>
                  <td>{pct(s.channel_accuracy, 0)}</td>
                  <td>{pct(s.detected, 0)}</td>
                </tr>
              ))}
            </tbody>
          </table>
        </div>
      )}
    </div>
  );
}
