import { useQuery } from "@tanstack/react-query";
import { useMemo, useState } from "react";
import { Link, useParams } from "react-router-dom";
import { ExportLinks, ReportLinks } from "../components/Downloads";
import { type Diagnosis, type RunDiagnosis, type RunEvent, api, unwrap } from "../api/client";
import { exportFormatValues } from "../api/schema";
import { useRun } from "../api/queries";
import Judgement from "../components/Judgement";
import TimeChart, { type Band, type Marker, type SeriesDef } from "../components/TimeChart";
import RunMap, { type MissionGeo } from "../components/RunMap";
import { Empty, ErrorBox, Loading, OutcomeBadge, Section, StatusBadge } from "../components/ui";
import { RAD2DEG, fmtDuration, fmtTime, metricDisplay } from "../lib/format";
import { MODE_COLORS } from "../lib/live";
import { joinSeries, unwrapSeries } from "../lib/series";
import { assignLanes, niceStep } from "../lib/timeline";

const D = RAD2DEG;
// `unwrap`: an angle made continuous (heading through north draws no wall)
const PANELS: { title: string; ch: string[]; labels: string[]; scale: number[]; colors: string[]; unwrap?: boolean }[] = [
  { title: "roll / pitch (°)", ch: ["roll_rad", "pitch_rad"], labels: ["roll", "pitch"], scale: [D, D], colors: ["#4fc3f7", "#ffb74d"] },
  { title: "heading (°, unwrapped)", ch: ["yaw_rad"], labels: ["yaw"], scale: [D], colors: ["#aed581"], unwrap: true },
  { title: "rates (°/s)", ch: ["p_radps", "q_radps", "r_radps"], labels: ["p", "q", "r"], scale: [D, D, D], colors: ["#4fc3f7", "#ffb74d", "#aed581"] },
  { title: "airspeed (m/s)", ch: ["airspeed_mps"], labels: ["airspeed"], scale: [1], colors: ["#ba68c8"] },
  { title: "altitude AGL (m)", ch: ["alt_agl_m"], labels: ["altitude"], scale: [1], colors: ["#81c784"] },
  { title: "throttle (%)", ch: ["pos_throttle_norm"], labels: ["throttle"], scale: [100], colors: ["#e57373"] },
  {
    title: "servo positions (°)",
    ch: ["pos_front_left_aileron_rad", "pos_front_right_aileron_rad", "pos_left_ruddervator_rad", "pos_right_ruddervator_rad"],
    labels: ["front L ail", "front R ail", "L rudv", "R rudv"],
    scale: [D, D, D, D],
    colors: ["#4fc3f7", "#ffb74d", "#aed581", "#f06292"],
  },
];
const CHANNELS = [...new Set(PANELS.flatMap((p) => p.ch))].join(",");
const FORMATS = exportFormatValues;
const EVENT_COLOR: Record<string, string> = { fault_onset: "#ff5252", fault_end: "#ff8a80", detection: "#ffd54f", mode: "#4dd0e1", phase: "#90a4ae", end: "#e0e0e0" };

async function loadSeries(runId: number) {
  return unwrap(
    await api.GET("/api/v1/runs/{run_id}/timeseries", { params: { path: { run_id: runId }, query: { channels: CHANNELS, max_points: 2000 } } }),
  ).channels;
}

export default function RunAnalysis() {
  const id = Number(useParams().id);
  const run = useRun(id);
  const r = run.data;
  const [overlay, setOverlay] = useState(true);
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
  const series = useQuery({ queryKey: ["series", id], queryFn: () => loadSeries(id), enabled: !!r && r.n_samples > 0, staleTime: 600_000 });
  const bid = r?.baseline_run_id ?? null;
  const base = useQuery({ queryKey: ["series", bid], queryFn: () => loadSeries(bid!), enabled: !!bid, staleTime: 600_000 });

  const events: RunEvent[] = useMemo(() => r?.events ?? [], [r]);
  const tEnd = events.find((e) => e.kind === "end")?.t_s ?? (series.data?.roll_rad?.t_s.at(-1) ?? 0);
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
  const s = series.data;
  const b = overlay ? base.data : undefined;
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
      <Section title="Map: true, GPS-reported and estimated tracks">
        {r.n_samples > 0 ? <RunMap runId={r.id} baselineId={bid} mission={mission} /> : <Empty>No track recorded for this run.</Empty>}
      </Section>
      <Section
        title="Time series"
        actions={
          <label className="check no-print">
            <input type="checkbox" checked={overlay} onChange={(e) => setOverlay(e.target.checked)} disabled={!bid} /> overlay baseline (dashed)
          </label>
        }
      >
        <p className="muted no-print">Drag across a panel to zoom all panels; double-click to reset. Shaded: degraded flight-computer modes; yellow line: the analysis’s detection.</p>
        {series.isLoading ? (
          <Loading what="loading time series" />
        ) : series.error ? (
          <ErrorBox error={series.error} />
        ) : !s ? (
          <Empty>No time series recorded for this run.</Empty>
        ) : (
          <div className="charts" data-testid="analysis-charts">
            {PANELS.map((p) => {
              const defs: SeriesDef[] = p.labels.map((l, i) => ({ label: l, color: p.colors[i] }));
              const pick = (from: typeof s, c: string) => (p.unwrap ? unwrapSeries(from[c]) : from[c]);
              const list = p.ch.map((c) => pick(s, c));
              const scale = [...p.scale];
              if (b) {
                p.labels.forEach((l, i) => defs.push({ label: `${l} baseline`, color: p.colors[i] + "99", dash: [6, 4], width: 1 }));
                list.push(...p.ch.map((c) => pick(b, c)));
                scale.push(...p.scale);
              }
              return (
                <TimeChart key={p.title + (b ? "b" : "")} title={p.title} series={defs} data={joinSeries(list, scale)} syncKey={`run-${id}`} markers={markers} bands={bands} height={170} />
              );
            })}
          </div>
        )}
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
