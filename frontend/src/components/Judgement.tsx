// The damage analysis's judgement of one run (GET /runs/{id}/diagnosis): what failed, how sure, why, what next.
import type { RunDiagnosis } from "../api/client";
import { pct, topProbabilities } from "../lib/diagnosis";

function num(v: number | null | undefined, digits = 3): string {
  if (v == null || !Number.isFinite(v)) return "—";
  return Math.abs(v) >= 1000 || (Math.abs(v) < 0.001 && v !== 0) ? v.toExponential(2) : v.toFixed(digits);
}

export default function Judgement({ data }: { data: RunDiagnosis }) {
  const d = data.diagnosis;
  if (!d) return <p className="error" data-testid="judgement">The analysis could not judge this run: {data.error ?? "no judgement"}</p>;
  const delay = d.detected && d.detection_time_s != null && data.onset_s != null ? d.detection_time_s - data.onset_s : null;
  const probs = topProbabilities(d.probabilities);
  return (
    <div className="judgement" data-testid="judgement" data-detected={d.detected ? "yes" : "no"} data-mode={d.mode ?? ""}>
      <p className="big">
        {d.detected ? (
          <>
            <strong>{d.component}</strong> · <code>{d.mode ?? "?"}</code>
            {d.channel ? <> on {d.channel.split(",").join(", ")}</> : null} · seen at {num(d.detection_time_s, 2)} s
            {delay != null && <span className="muted"> ({delay >= 0 ? "+" : ""}{delay.toFixed(2)} s after the onset)</span>}
          </>
        ) : (
          <>no fault detected</>
        )}
      </p>
      {d.summary && <p data-testid="judgement-sentence">{d.summary}</p>}
      <p className="muted">
        diagnoser {d.diagnoser || "—"}
        {d.layers?.agree != null && <> · rules {d.layers.rules ?? "—"}, classifier {d.layers.classifier ?? "—"} ({d.layers.agree ? "agree" : "disagree"})</>}
        {data.signature && <> · differs from its baseline in {data.signature.length} observable{data.signature.length === 1 ? "" : "s"}</>}
      </p>
      {probs.length > 0 && (
        <table className="table compact" data-testid="probabilities">
          <thead>
            <tr>
              <th>mode</th>
              <th>probability</th>
            </tr>
          </thead>
          <tbody>
            {probs.map(([m, p]) => (
              <tr key={m}>
                <td>
                  <code>{m}</code>
                </td>
                <td>
                  <span className="bar" style={{ display: "inline-block", width: `${Math.round(80 * p)}px`, height: "0.7em", background: "#4fc3f7" }} /> {pct(p)}
                </td>
              </tr>
            ))}
          </tbody>
        </table>
      )}
      {(d.evidence ?? []).length > 0 && (
        <table className="table compact" data-testid="evidence">
          <thead>
            <tr>
              <th>evidence</th>
              <th>value</th>
              <th>fault-free</th>
              <th>ratio</th>
              <th />
            </tr>
          </thead>
          <tbody>
            {(d.evidence ?? []).map((e, i) => (
              <tr key={`${e.feature}-${i}`}>
                <td>
                  <code>{e.feature}</code>
                </td>
                <td>
                  {num(e.value)} {e.unit}
                </td>
                <td className="muted">
                  {num(e.reference)} {e.reference != null ? e.unit : ""}
                </td>
                <td>{e.ratio != null ? `${e.ratio.toFixed(1)}×` : "—"}</td>
                <td className="muted">{e.text}</td>
              </tr>
            ))}
          </tbody>
        </table>
      )}
      {(d.candidates ?? []).length > 0 && (
        <div data-testid="candidates">
          <h3>Candidate causes</h3>
          <ol>
            {(d.candidates ?? []).map((c, i) => (
              <li key={`${c.mode}-${c.channel}-${i}`}>
                <code>{c.mode}</code>
                {c.channel ? ` on ${c.channel}` : ""} · {pct(c.score, 0)}
                {(c.evidence_for ?? []).length > 0 && <span className="muted"> · for: {(c.evidence_for ?? []).join("; ")}</span>}
                {(c.evidence_against ?? []).length > 0 && <span className="muted"> · against: {(c.evidence_against ?? []).join("; ")}</span>}
              </li>
            ))}
          </ol>
        </div>
      )}
      {d.trend && (
        <p data-testid="trend">
          trend: {d.trend.quantity} {num(d.trend.value)} {d.trend.unit}, growing {num(d.trend.rate_per_s)} {d.trend.unit}/s (95 %: {num(d.trend.rate_ci95[0])} … {num(d.trend.rate_ci95[1])})
          {d.trend.time_to_limit_s != null ? `, reaches ${num(d.trend.limit)} ${d.trend.unit} in ${d.trend.time_to_limit_s.toFixed(0)} s` : ", never reaches its limit"}
        </p>
      )}
      {d.prediction && (
        <p data-testid="prediction">
          prediction at {d.prediction.made_at_s.toFixed(1)} s: impact at {d.prediction.impact_time_s.toFixed(1)} s, {Math.round(d.prediction.impact_north_m)} m N /{" "}
          {Math.round(d.prediction.impact_east_m)} m E, {Math.round(d.prediction.miss_distance_m)} m from the target; target{" "}
          {d.prediction.target_reachable ? "still reachable" : "out of reach"}; can still glide about {(d.prediction.glide_range_m / 1000).toFixed(1)} km
          {d.prediction.basis ? <span className="muted"> ({d.prediction.basis})</span> : null}
        </p>
      )}
    </div>
  );
}
