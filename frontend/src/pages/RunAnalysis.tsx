import { useQuery } from "@tanstack/react-query";
import { useMemo } from "react";
import { Link, useParams } from "react-router-dom";
import { ExportLinks, ReportLinks } from "../components/Downloads";
import { type Diagnosis, type RunDiagnosis, type RunEvent, api, unwrap } from "../api/client";
import { exportFormatValues } from "../api/schema";
import { useRun } from "../api/queries";
import Judgement from "../components/Judgement";
import RunMap, { type MissionGeo } from "../components/RunMap";
import RunReplay, { useReplayClock } from "../components/RunReplay";
import SignalPanels from "../components/SignalPanels";
import type { Band, Marker } from "../components/TimeChart";
import { Empty, ErrorBox, Loading, OutcomeBadge, Section, StatusBadge } from "../components/ui";
import { fmtDuration, fmtTime, metricDisplay } from "../lib/format";
import { MODE_COLORS } from "../lib/live";
import { assignLanes, niceStep } from "../lib/timeline";

const FORMATS = exportFormatValues;
const EVENT_COLOR: Record<string, string> = { fault_onset: "#ff5252", fault_end: "#ff8a80", detection: "#ffd54f", mode: "#4dd0e1", phase: "#90a4ae", end: "#e0e0e0" };

export default function RunAnalysis() {
  const id = Number(useParams().id);
  const run = useRun(id);
  const r = run.data;
  const clock = useReplayClock(id);
  const report = useQuery({
    queryKey: ["run-report", id],
    queryFn: async () => unwrap(await api.GET("/api/v1/runs/{run_id}/report", { params: { path: { run_id: id } } })) as Record<string, unknown>,
    enabled: r?.status === "completed",
  });
  const dx = useQuery({
    queryKey: ["run-diagnosis", id],
    // openapi-fetch widens the schema's tuples (a trend's interval) to arrays: the schema's own type
    queryFn: async () => unwrap(await api.GET("/api/v1/runs/{run_id}/diagnosis", { params: { path: { run_id: id } } })) as RunDiagnosis,
    enabled: r?.status === "completed",
  });
  const bid = r?.baseline_run_id ?? null;

  const events: RunEvent[] = useMemo(() => r?.events ?? [], [r]);
  const tEnd = events.find((e) => e.kind === "end")?.t_s ?? events.at(-1)?.t_s ?? 0;
  const markers: Marker[] = useMemo(
    () =>
      events
        .filter((e) => e.kind === "fault_onset" || e.kind === "detection" || e.kind === "fault_end")
        .map((e) => ({ t: e.t_s, label: e.kind === "fault_onset" ? `fault ${e.name}` : e.name, color: EVENT_COLOR[e.kind] }))
        .concat(judgedMarker(dx.data?.diagnosis)),
    [events, dx.data],
  );
  const bands: Band[] = useMemo(() => {
    const modes = events.filter((e) => e.kind === "mode");
    return modes
      .map((m, i) => ({ t0: m.t_s, t1: modes[i + 1]?.t_s ?? tEnd, color: MODE_COLORS[m.name] ?? "rgba(120,144,156,0.15)", label: m.name }))
      .filter((b) => b.label !== "nominal");
  }, [events, tEnd]);

  if (run.isLoading) return <Loading what="loading run" />;
  if (run.error) return <ErrorBox error={run.error} retry={() => run.refetch()} />;
  if (!r) return null;
  const mission = (r.spec as { mission?: MissionGeo }).mission;
  const rep = report.data as { metrics?: Record<string, unknown>; baseline?: { run_id: number; outcome: string; metrics: Record<string, unknown> } | null } | undefined;
  const metrics = (rep?.metrics ?? r.metrics ?? {}) as Record<string, unknown>;
  const bmetrics = (rep?.baseline?.metrics ?? {}) as Record<string, unknown>;
  const replayable = r.n_samples > 0 && r.status !== "running" && r.status !== "queued";
  const fault = r.fault as { id?: string; channels?: string[]; params?: Record<string, unknown>; onset_phase?: string; onset_offset_s?: number; onset_time_s?: number } | null;

  return (
    <div className="page analysis">
      <div className="titlebar">
        <h1>
          Run {r.id} · {r.key} <StatusBadge status={r.status} /> <OutcomeBadge outcome={r.outcome} />
        </h1>
        <div className="actions no-print">
          <Link className="button" to={`/campaigns/${r.campaign_id}`}>
            campaign #{r.campaign_id}
          </Link>
          <Link className="button" to={`/campaigns/${r.campaign_id}/report`}>
            campaign report
          </Link>
          {(r.status === "running" || r.status === "queued") && (
            <Link className="button primary" to={`/runs/${r.id}/live`}>
              live
            </Link>
          )}
          <button type="button" onClick={() => window.print()}>
            Print damage report
          </button>
        </div>
      </div>
      <div className="grid2">
        <Section title="Damage assessment">
          <div className="assessment" data-testid="assessment">
            <p className="big">
              <OutcomeBadge outcome={r.outcome} /> {r.end_reason ? <span className="muted">ended by {r.end_reason}</span> : null}
            </p>
            {r.error && <ErrorBox error={r.error} />}
            <table className="table compact">
              <thead>
                <tr>
                  <th>figure</th>
                  <th>this run</th>
                  <th>baseline{rep?.baseline ? ` (run ${rep.baseline.run_id})` : ""}</th>
                </tr>
              </thead>
              <tbody>
                {Object.keys(metrics).length === 0 && (
                  <tr>
                    <td colSpan={3} className="muted">
                      no figures yet
                    </td>
                  </tr>
                )}
                {Object.entries(metrics).map(([k, v]) => {
                  const a = metricDisplay(k, v);
                  return (
                    <tr key={k}>
                      <td>{a.label}</td>
                      <td>{a.value}</td>
                      <td className="muted">{k in bmetrics ? metricDisplay(k, bmetrics[k]).value : "—"}</td>
                    </tr>
                  );
                })}
              </tbody>
            </table>
          </div>
        </Section>
        <Section title="Run">
          <dl className="kv">
            <dt>fault</dt>
            <dd>
              {fault ? (
                <>
                  <code>{fault.id}</code> on {fault.channels?.join(", ")} · {JSON.stringify(fault.params)}
                </>
              ) : (
                "none (baseline)"
              )}
            </dd>
            <dt>onset</dt>
            <dd>
              {fault ? (fault.onset_time_s != null ? `${fault.onset_time_s} s after launch` : `${fault.onset_offset_s ?? "?"} s into ${fault.onset_phase}`) : "—"}
            </dd>
            <dt>seed</dt>
            <dd>{r.seed}</dd>
            <dt>worker</dt>
            <dd>
              {r.worker_name ?? "—"} · attempt {r.attempt}
            </dd>
            <dt>timing</dt>
            <dd>
              started {fmtTime(r.started_at)} · wall {fmtDuration(r.wall_time_s)} · {r.n_samples} samples
            </dd>
            <dt>baseline</dt>
            <dd>{bid ? <Link to={`/runs/${bid}`}>run {bid}</Link> : "—"}</dd>
          </dl>
          <div className="exports no-print" data-testid="exports">
            export:{" "}
            <ExportLinks path={`/api/v1/runs/${r.id}/export`} name={`run_${r.id}`} formats={FORMATS} />
            <ReportLinks path={`/api/v1/runs/${r.id}/report`} ready={r.status === "completed"} />
          </div>
        </Section>
      </div>
      <Section title="Damage analysis: which part failed, how, and why">
        {r.status !== "completed" ? (
          <Empty>The judgement is made once the run has completed.</Empty>
        ) : dx.isLoading ? (
          <Loading what="loading the judgement" />
        ) : dx.error ? (
          <ErrorBox error={dx.error} />
        ) : dx.data ? (
          <Judgement data={dx.data} />
        ) : null}
      </Section>
      <Section title="Event timeline">
        <Timeline events={events} tEnd={tEnd} />
        <table className="table compact" data-testid="events">
          <thead>
            <tr>
              <th>t (s)</th>
              <th>kind</th>
              <th>name</th>
              <th>reason</th>
            </tr>
          </thead>
          <tbody>
            {events.map((e, i) => (
              <tr key={i}>
                <td>{e.t_s.toFixed(2)}</td>
                <td>
                  <span className="dot" style={{ background: EVENT_COLOR[e.kind] ?? "#9e9e9e" }} /> {e.kind}
                </td>
                <td>{e.name}</td>
                <td className="muted">{e.reason}</td>
              </tr>
            ))}
          </tbody>
        </table>
      </Section>
      <Section title="Replay">
        {replayable ? (
          <RunReplay
            run={r}
            clock={clock}
            baselineId={bid}
            target={mission ? { north_m: mission.target_north_m, east_m: mission.target_east_m, radius_m: mission.strike_radius_m } : null}
          />
        ) : (
          <Empty>{r.n_samples > 0 ? "The replay opens once the run has finished (watch it live meanwhile)." : "No time series recorded for this run."}</Empty>
        )}
      </Section>
      <Section title="Map: true, GPS-reported and estimated tracks">
        {r.n_samples > 0 ? <RunMap runId={r.id} baselineId={bid} mission={mission} /> : <Empty>No track recorded for this run.</Empty>}
      </Section>
      <Section title="Signals">
        {r.n_samples > 0 ? <SignalPanels run={r} clock={clock} markers={markers} bands={bands} /> : <Empty>No time series recorded for this run.</Empty>}
      </Section>
    </div>
  );
}

/** The analysis's detection time on the plots (the judgement's, beside the flight computer's own detections). */
function judgedMarker(d: Diagnosis | null | undefined): Marker[] {
  if (!d?.detected || d.detection_time_s == null) return [];
  return [{ t: d.detection_time_s, label: `judged ${d.mode ?? d.component}`, color: "#ffd54f" }];
}

function Timeline({ events, tEnd }: { events: RunEvent[]; tEnd: number }) {
  const W = 1000;
  const LANES = 3;
  const H = 40 + LANES * 13 + 22;
  const span = Math.max(1, tEnd);
  const x = (t: number) => 10 + ((W - 20) * t) / span;
  const phases = events.filter((e) => e.kind === "phase");
  const marks = events.filter((e) => e.kind !== "phase");
  const shades = ["#263238", "#2c3e50", "#1b3a4b", "#3e2f4f", "#4a2c2c"];
  const labels = marks.map((e) => `${e.kind === "mode" ? "mode " : ""}${e.name}`);
  // about 5.6 px per character at font size 10
  const lanes = assignLanes(marks.map((e) => x(e.t_s)), labels.map((l) => l.length * 5.6 + 4), LANES);
  const step = niceStep(span);
  const ticks = Array.from({ length: Math.floor(span / step) + 1 }, (_, i) => i * step);
  const axisY = H - 16;
  return (
    <svg className="timeline" viewBox={`0 0 ${W} ${H}`} role="img" aria-label="event timeline" data-testid="timeline">
      {phases.map((p, i) => (
        <g key={i}>
          <rect x={x(p.t_s)} y={4} width={Math.max(1, x(phases[i + 1]?.t_s ?? tEnd) - x(p.t_s))} height={20} fill={shades[i % shades.length]} />
          <text x={x(p.t_s) + 4} y={18} fill="#cfd8dc" fontSize="11">
            {p.name}
          </text>
        </g>
      ))}
      {marks.map((e, i) => {
        const color = EVENT_COLOR[e.kind] ?? "#9e9e9e";
        const lane = lanes[i];
        const y = 38 + Math.max(0, lane) * 13;
        return (
          <g key={i}>
            <line x1={x(e.t_s)} x2={x(e.t_s)} y1={26} y2={lane >= 0 ? y + 2 : 34} stroke={color} strokeWidth="2" />
            {lane >= 0 && (
              <text x={x(e.t_s) + 3} y={y} fill={color} fontSize="10" data-testid="timeline-label">
                {labels[i]}
              </text>
            )}
            <title>{`${e.t_s.toFixed(1)} s ${e.kind} ${e.name}${e.reason ? `: ${e.reason}` : ""}`}</title>
          </g>
        );
      })}
      <line x1={x(0)} x2={x(span)} y1={axisY} y2={axisY} stroke="#546e7a" />
      {ticks.map((t) => (
        <g key={t}>
          <line x1={x(t)} x2={x(t)} y1={axisY} y2={axisY + 4} stroke="#546e7a" />
          <text x={x(t)} y={axisY + 14} fill="#78909c" fontSize="10" textAnchor="middle">
            {t}
          </text>
        </g>
      ))}
      <text x={W - 10} y={axisY - 3} fill="#78909c" fontSize="10" textAnchor="end">
        t (s)
      </text>
    </svg>
  );
}
