import { useQuery } from "@tanstack/react-query";
import { useCallback, useEffect, useMemo, useRef, useState } from "react";
import { Link, useParams } from "react-router-dom";
import type uPlot from "uplot";
import { type LiveEvent, type LiveFrame, api, getToken, unwrap, wsUrl } from "../api/client";
import { finalRunStatusValues } from "../api/schema";
import { useRun } from "../api/queries";
import Pfd, { type PfdState } from "../components/Pfd";
import TimeChart, { type SeriesDef } from "../components/TimeChart";
import { type MissionGeo, TRACK_COLORS, missionMarks } from "../components/RunMap";
import TrackMap, { type MapTrack } from "../components/TrackMap";
import Viewer3D from "../components/Viewer3D";
import { ErrorBox, Loading, OutcomeBadge, Section, StatusBadge } from "../components/ui";
import { type LiveCol, SERVOS, appendFrames, modeBands, newBuffers, noteEvent } from "../lib/live";
import { type Track, trackFromLatLon, trackFromNed } from "../lib/map";
import { RunStream, type StreamState } from "../lib/stream";

function isFinal(status: string): boolean {
  return finalRunStatusValues.some((s) => s === status);
}

const WINDOW_S = 90;

const PANELS: { title: string; cols: LiveCol[]; series: SeriesDef[] }[] = [
  { title: "attitude (°)", cols: ["roll", "pitch"], series: [{ label: "roll", color: "#4fc3f7" }, { label: "pitch", color: "#ffb74d" }] },
  {
    title: "rates (°/s)",
    cols: ["p", "q", "r"],
    series: [{ label: "p", color: "#4fc3f7" }, { label: "q", color: "#ffb74d" }, { label: "r", color: "#aed581" }],
  },
  { title: "airspeed (m/s)", cols: ["airspeed", "groundspeed"], series: [{ label: "airspeed", color: "#ba68c8" }, { label: "ground speed", color: "#90a4ae" }] },
  { title: "altitude AGL (m)", cols: ["alt"], series: [{ label: "altitude", color: "#81c784" }] },
  { title: "throttle (%)", cols: ["throttle"], series: [{ label: "throttle", color: "#e57373" }] },
  {
    title: "servo positions (°)",
    cols: SERVOS.map((s) => `servo_${s}` as LiveCol),
    series: [
      { label: "front L ail", color: "#4fc3f7" },
      { label: "front R ail", color: "#ffb74d" },
      { label: "L ruddervator", color: "#aed581" },
      { label: "R ruddervator", color: "#f06292" },
    ],
  },
];

function windowed(t: number[], cols: number[][], windowS: number): uPlot.AlignedData {
  let i = t.length - 1;
  if (t.length) {
    const tEnd = t[t.length - 1];
    while (i > 0 && t[i - 1] >= tEnd - windowS) i--;
  } else i = 0;
  const data: uPlot.AlignedData = [t.slice(i), ...cols.map((c) => c.slice(i))];
  return data;
}

export default function LiveRun() {
  const id = Number(useParams().id);
  const run = useRun(id, 3000);
  const buf = useRef(newBuffers());
  const [tick, setTick] = useState(0);
  const [last, setLast] = useState<LiveFrame | null>(null);
  const [events, setEvents] = useState<LiveEvent[]>([]);
  const [state, setState] = useState<{ s: StreamState; detail?: string }>({ s: "connecting" });
  const [show3d, setShow3d] = useState(false);

  const onFrames = useCallback((frames: LiveFrame[]) => {
    appendFrames(buf.current, frames);
    setLast(frames[frames.length - 1]);
    setTick((x) => x + 1);
  }, []);

  useEffect(() => {
    buf.current = newBuffers();
    const stream = new RunStream(() => wsUrl(`/api/v1/ws/runs/${id}?token=${encodeURIComponent(getToken() ?? "")}`), {
      onFrames,
      onEvent: (e) => {
        noteEvent(buf.current, e);
        setEvents((xs) => [...xs, e]);
      },
      onRestart: () => {
        buf.current = newBuffers();
        setEvents([]);
      },
      onState: (s, detail) => setState({ s, detail }),
    });
    stream.start();
    return () => stream.stop();
  }, [id, onFrames]);

  const r = run.data;
  const mission = (r?.spec as { mission?: MissionGeo } | undefined)?.mission;
  const baselineId = r?.baseline_run_id ?? null;
  // the baseline's path exists once it has finished: poll its status until then, then fetch the path once
  const baselineRun = useQuery({
    queryKey: ["run", baselineId],
    enabled: !!baselineId,
    queryFn: async () => unwrap(await api.GET("/api/v1/runs/{run_id}", { params: { path: { run_id: baselineId! } } })),
    refetchInterval: (q) => (q.state.data && isFinal(q.state.data.status) ? false : 3000),
  });
  const baselineDone = baselineRun.data?.status === "completed";
  const baseline = useQuery({
    queryKey: ["baseline-path", baselineId],
    enabled: !!baselineId && baselineDone,
    queryFn: async () => {
      const ts = unwrap(
        await api.GET("/api/v1/runs/{run_id}/timeseries", {
          params: { path: { run_id: baselineId! }, query: { channels: "lat_deg,lon_deg", max_points: 3000, method: "stride" } },
        }),
      );
      const la = ts.channels.lat_deg;
      const lo = ts.channels.lon_deg;
      return la && lo ? trackFromLatLon(la.values, lo.values) : null;
    },
    staleTime: 60_000,
  });

  const c = buf.current.cols;
  const tEnd = c.t.length ? c.t[c.t.length - 1] : 0;
  const markers = useMemo(
    () => [
      ...buf.current.faultMarks.map((m) => ({ t: m.t, label: `fault ${m.label}`, color: "#ff5252" })),
      ...buf.current.detections.map((m) => ({ t: m.t, label: "detected", color: "#ffd54f" })),
    ],
    // eslint-disable-next-line react-hooks/exhaustive-deps
    [buf.current.faultMarks.length, buf.current.detections.length, tick > 0],
  );
  const bands = modeBands(buf.current.modeChanges, tEnd);
  const marks = useMemo(() => missionMarks(mission), [mission]);
  // the map redraws whole tracks: twice a second is live enough and leaves the page responsive
  const mapTick = useThrottled(tick, 500);
  const tracks = useMemo(() => liveTracks(buf.current.cols, baseline.data ?? null, mission), [mapTick, baseline.data, mission]);
  const aircraft = useMemo(
    () => (last ? { lonlat: [last.lon_deg, last.lat_deg] as [number, number], headingRad: last.yaw_rad } : null),
    // eslint-disable-next-line react-hooks/exhaustive-deps
    [mapTick],
  );
  const pfd: PfdState | null = last
    ? {
        t_s: last.t_s,
        roll_rad: last.roll_rad,
        pitch_rad: last.pitch_rad,
        yaw_rad: last.yaw_rad,
        airspeed_mps: last.airspeed_mps,
        alt_agl_m: last.alt_agl_m,
        climb_rate_mps: last.climb_rate_mps,
        mode: last.mode,
        phase: last.phase,
        gps_satellites: last.gps_satellites,
        gps_fix_type: last.gps_fix_type,
        active_faults: last.active_faults ?? [],
        throttle_norm: last.throttle_norm,
      }
    : null;

  if (run.isLoading) return <Loading what="loading run" />;
  if (run.error) return <ErrorBox error={run.error} retry={() => run.refetch()} />;
  const finished = r && isFinal(r.status);
  return (
    <div className="page live">
      <div className="titlebar">
        <h1>
          Live · run {id} <span className="muted">{r?.key}</span> <StatusBadge status={r?.status ?? "?"} />{" "}
          {r?.outcome && <OutcomeBadge outcome={r.outcome} />}
        </h1>
        <div className="actions">
          <span className={`conn conn-${state.s}`} data-testid="stream-state" role="status">
            stream: {state.s}
            {state.detail ? ` (${state.detail})` : ""}
          </span>
          {r && (
            <Link className="button" to={`/campaigns/${r.campaign_id}`}>
              campaign #{r.campaign_id}
            </Link>
          )}
          {finished && (
            <Link className="button primary" to={`/runs/${id}`}>
              Analysis
            </Link>
          )}
        </div>
      </div>
      {r && r.status === "pending" && baselineId && !baselineDone && (
        <div className="state empty">
          This fault run waits for its baseline, <Link to={`/runs/${baselineId}/live`}>run #{baselineId}</Link>
          {baselineRun.data ? ` (${baselineRun.data.status})` : ""}: it is queued when the baseline has flown.
        </div>
      )}
      {r && (r.status === "queued" || (r.status === "pending" && (!baselineId || baselineDone))) && (
        <div className="state empty">This run is {r.status}: the display starts when a worker picks it up.</div>
      )}
      {finished && !last && <div className="state empty">This run has finished; its live stream is over. Open the analysis for the full record.</div>}
      <div className="live-top">
        <div className="pfd-wrap">
          <Pfd s={pfd} />
        </div>
        <div className="side">
          <Section title="Map">
            <TrackMap
              tracks={tracks}
              target={marks.target}
              launch={marks.launch}
              aircraft={aircraft}
              height={340}
              fitKey={id}
            />
          </Section>
          <Section title="Events">
            <ol className="events" data-testid="live-events">
              {events.length === 0 && <li className="muted">none yet</li>}
              {events.slice(-12).map((e, i) => (
                <li key={`${e.t_s}-${i}`}>
                  <span className="t">{e.t_s.toFixed(1)} s</span> <span className={`kind kind-${e.kind}`}>{e.kind}</span> {e.name}
                </li>
              ))}
            </ol>
          </Section>
        </div>
      </div>
      <div className="charts" data-testid="live-charts" data-t={tEnd.toFixed(2)}>
        {PANELS.map((p) => (
          <TimeChart
            key={p.title}
            title={p.title}
            series={p.series}
            data={windowed(c.t, p.cols.map((k) => c[k]), WINDOW_S)}
            markers={markers}
            bands={bands}
            height={150}
            live
            testId={`chart-${p.cols[0]}`}
          />
        ))}
      </div>
      <Section title="3D view" actions={<button type="button" onClick={() => setShow3d((x) => !x)}>{show3d ? "hide" : "show"}</button>}>
        {show3d ? <Viewer3D runId={id} /> : <div className="muted">The aircraft's pose and path in 3D (viser). Press “show” to open it.</div>}
      </Section>
    </div>
  );
}

/** `value`, changing at most every `ms` (the last change always arrives). */
function useThrottled<T>(value: T, ms: number): T {
  const [out, setOut] = useState(value);
  const last = useRef(0);
  useEffect(() => {
    const wait = last.current + ms - Date.now();
    if (wait <= 0) {
      last.current = Date.now();
      setOut(value);
      return;
    }
    const h = setTimeout(() => {
      last.current = Date.now();
      setOut(value);
    }, wait);
    return () => clearTimeout(h);
  }, [value, ms]);
  return out;
}

/** The live map's tracks: the frames' true, GPS and estimated positions, and the baseline's recorded track. */
function liveTracks(c: Record<string, number[]>, baseline: Track | null, mission: MissionGeo | undefined): MapTrack[] {
  const out: MapTrack[] = [];
  if (baseline) out.push({ id: "baseline", label: "baseline true", color: TRACK_COLORS.baseline, dash: [6, 4], width: 1.5, track: baseline });
  out.push({ id: "true", label: "true", color: TRACK_COLORS.true, width: 2.5, track: trackFromLatLon(c.lat, c.lon) });
  out.push({ id: "gps", label: "GPS-reported", color: TRACK_COLORS.gps, width: 1.5, track: trackFromLatLon(c.gps_lat, c.gps_lon) });
  const nav = mission ? trackFromNed(c.nav_north, c.nav_east, mission.launch_lat_deg, mission.launch_lon_deg) : [];
  out.push({ id: "nav", label: "flight computer estimate", color: TRACK_COLORS.nav, width: 1.5, dash: [4, 3], track: nav });
  return out;
}

export function interp(tx: number[], t: number[], v: (number | null)[]): number[] {
  const out: number[] = new Array(tx.length);
  let j = 0;
  for (let i = 0; i < tx.length; i++) {
    const x = tx[i];
    while (j < t.length - 2 && t[j + 1] < x) j++;
    const t0 = t[j];
    const t1 = t[Math.min(j + 1, t.length - 1)];
    const v0 = v[j] ?? NaN;
    const v1 = v[Math.min(j + 1, t.length - 1)] ?? NaN;
    out[i] = t1 === t0 ? v0 : v0 + ((v1 - v0) * (x - t0)) / (t1 - t0);
  }
  return out;
}
