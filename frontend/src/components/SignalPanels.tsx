// The run's signals: panels of any recorded channels (picked by group: true, measured, estimated/commanded,
// servo), the same channels of other runs of the campaign overlaid (its baseline, a sweep's or repetitions'
// runs), one time base per panel so the readout has every value at the cursor, the cursor on the replay
// clock; a real flight's matching observables overlaid too, aligned by the compare route, with its metrics.
// The view (panels, overlays, flight, time) is the URL's query: a copied link reproduces it.
import { useQuery } from "@tanstack/react-query";
import { useMemo, useState } from "react";
import { useSearchParams } from "react-router-dom";
import { type Run, type RunDetail, api, unwrap } from "../api/client";
import { useRunSeries } from "../api/series";
import { type ReplayClock, seek } from "../lib/replay";
import {
  FLIGHT_ALIGN_CHANNEL,
  type FlightAlign,
  type FlightOverlay,
  MAX_OVERLAYS,
  MAX_PANELS,
  MAX_PANEL_CHANNELS,
  type View,
  currentQuery,
  decodeView,
  encodeView,
  flightChannelsFor,
  groupChannels,
  panelSeries,
  panelTitle,
  withCounterparts,
} from "../lib/signals";
import { ReportLinks } from "./Downloads";
import { ComparisonTable } from "./FlightCompare";
import TimeChart, { type Band, type Marker } from "./TimeChart";
import { Empty, ErrorBox, Loading } from "./ui";

const PLOT_POINTS = 2000;

function runLabel(r: Run): string {
  const what = r.is_baseline ? "baseline" : (r.fault_id ?? "run");
  return `run ${r.id} · ${what} · ${r.key}`;
}

function ChannelSelect(props: { channels: string[]; onPick: (ch: string) => void; label: string; testId: string; exclude?: string[] }) {
  const groups = groupChannels(props.channels);
  return (
    <select
      aria-label={props.label}
      data-testid={props.testId}
      value=""
      onChange={(e) => {
        if (e.target.value) props.onPick(e.target.value);
      }}
    >
      <option value="">{props.label}…</option>
      {groups.map((g) => (
        <optgroup key={g.group} label={g.label}>
          {g.channels.map((c) => (
            <option key={c} value={c} disabled={props.exclude?.includes(c)}>
              {c}
            </option>
          ))}
        </optgroup>
      ))}
    </select>
  );
}

export default function SignalPanels(props: { run: RunDetail; clock: ReplayClock; markers: Marker[]; bands: Band[] }) {
  const { run, clock, markers, bands } = props;
  const [sp, setSp] = useSearchParams();
  const available = run.channels;
  // channels this run does not have (a link from another run) are left out
  const norm = (v: View): View => ({ ...v, panels: v.panels.map((p) => p.filter((c) => available.includes(c))).filter((p) => p.length) });
  // eslint-disable-next-line react-hooks/exhaustive-deps
  const view = useMemo(() => norm(decodeView(sp, run.baseline_run_id)), [sp, run.baseline_run_id, available]);
  const panels = view.panels;
  const [copied, setCopied] = useState(false);

  const update = (f: (v: View) => View) => {
    const prev = currentQuery();
    const cur = norm(decodeView(prev, run.baseline_run_id));
    setSp(encodeView({ ...f(cur), t: cur.t }, prev), { replace: true });
  };

  const campaignRuns = useQuery({
    queryKey: ["campaign-runs", run.campaign_id],
    queryFn: async () =>
      unwrap(await api.GET("/api/v1/runs", { params: { query: { campaign_id: run.campaign_id, limit: 1000 } } })).items,
    staleTime: 30_000,
  });
  const others = (campaignRuns.data ?? []).filter((r) => r.id !== run.id && r.n_samples > 0);
  const byId = new Map(others.map((r) => [r.id, r]));
  const overlays = view.overlays.filter((id) => id !== run.id && (campaignRuns.isLoading || byId.has(id)));

  const wanted = useMemo(() => [...new Set(panels.flat())], [panels]);
  const data = useRunSeries([run.id, ...overlays], wanted, PLOT_POINTS, run.n_samples > 0);
  const fl = useFlightOverlay(run.id, view.flight ?? null, view.flightAlign ?? "none", panels);

  const plots = useMemo(
    () =>
      panels.map((p) =>
        panelSeries(
          p,
          data.byRun[run.id] ?? {},
          overlays.map((id) => ({
            runId: id,
            label: id === run.baseline_run_id ? "baseline" : `run ${id}`,
            series: data.byRun[id] ?? {},
          })),
          fl.overlay,
        ),
      ),
    // data.version changes whenever a series arrives
    // eslint-disable-next-line react-hooks/exhaustive-deps
    [panels, overlays.join(","), data.version, fl.overlay],
  );

  const sameFault = others.filter((r) => r.fault_id === run.fault_id && r.campaign_id === run.campaign_id).map((r) => r.id);
  const seekTo = (t: number) => clock.apply((c) => seek(c, t));

  return (
    <div className="signals" data-testid="signals" data-loading={data.loading ? "yes" : "no"}>
      <div className="signal-tools no-print">
        <ChannelSelect channels={available} label="add a panel with" testId="add-panel" onPick={(ch) => update((v) => ({ ...v, panels: [...v.panels, [ch]].slice(0, MAX_PANELS) }))} />
        <details className="overlay-picker" data-testid="overlay-picker">
          <summary>
            overlay runs ({overlays.length}){overlays.length ? ": " + overlays.map((id) => (id === run.baseline_run_id ? "baseline" : id)).join(", ") : ""}
          </summary>
          <div className="overlay-list">
            <div className="row">
              <button type="button" disabled={sameFault.length === 0} onClick={() => update((v) => ({ ...v, overlays: [...new Set([...v.overlays, ...sameFault])].slice(0, MAX_OVERLAYS) }))}>
                all runs of this fault ({sameFault.length})
              </button>
              <button type="button" onClick={() => update((v) => ({ ...v, overlays: [] }))}>
                none
              </button>
            </div>
            {campaignRuns.isLoading && <Loading what="loading the campaign's runs" />}
            {others.map((r) => (
              <label key={r.id} className="check">
                <input
                  type="checkbox"
                  data-run={r.id}
                  checked={view.overlays.includes(r.id)}
                  disabled={!view.overlays.includes(r.id) && view.overlays.length >= MAX_OVERLAYS}
                  onChange={(e) =>
                    update((v) => ({ ...v, overlays: e.target.checked ? [...v.overlays, r.id] : v.overlays.filter((x) => x !== r.id) }))
                  }
                />{" "}
                {runLabel(r)} <span className="muted">{r.outcome ?? r.status}</span>
              </label>
            ))}
          </div>
        </details>
        <label className="inline" data-testid="flight-overlay">
          overlay flight
          <select
            aria-label="overlay flight"
            data-testid="flight-pick"
            value={view.flight ?? ""}
            onChange={(e) => {
              const f = Number(e.target.value);
              update((v) => (f > 0 ? { ...v, flight: f, flightAlign: v.flightAlign ?? "xcorr" } : { ...v, flight: undefined, flightAlign: undefined }));
            }}
          >
            <option value="">none</option>
            {(fl.flights ?? []).map((f) => (
              <option key={f.id} value={f.id}>
                flight {f.id} · {f.name} · {f.source_format}
              </option>
            ))}
          </select>
        </label>
        {view.flight ? (
          <label className="inline">
            aligned
            <select
              aria-label="flight alignment"
              data-testid="flight-align"
              value={view.flightAlign ?? "none"}
              onChange={(e) => update((v) => ({ ...v, flightAlign: e.target.value as FlightAlign }))}
            >
              <option value="xcorr">by cross-correlation of {FLIGHT_ALIGN_CHANNEL}</option>
              <option value="none">not (same t = 0)</option>
            </select>
          </label>
        ) : null}
        <button
          type="button"
          data-testid="copy-view"
          onClick={() => {
            navigator.clipboard
              ?.writeText(window.location.href)
              .then(() => setCopied(true))
              .catch(() => setCopied(false));
          }}
        >
          {copied ? "link copied" : "copy link to this view"}
        </button>
        <button type="button" onClick={() => setSp(new URLSearchParams(), { replace: true })}>
          default view
        </button>
      </div>
      <p className="muted no-print">
        Drag across a panel to zoom all panels, double-click to reset; click to move the replay there. Shaded:
        degraded flight-computer modes; yellow line: the analysis’s detection; dashed: overlaid runs; dotted: the
        overlaid flight’s matching observables, shifted by the alignment’s lag.
      </p>
      {data.error ? <ErrorBox error={data.error} /> : null}
      {view.flight ? (
        <div className="flight-compare" data-testid="flight-compare">
          {fl.error ? <ErrorBox error={fl.error} /> : null}
          {fl.loading && <Loading what="comparing with the flight" />}
          {fl.comparison ? (
            <>
              <ComparisonTable c={fl.comparison} />
              <div className="exports no-print">
                validation report: <ReportLinks path={`/api/v1/flights/${view.flight}/compare/report`} ready={true} query={fl.query} />
              </div>
            </>
          ) : null}
        </div>
      ) : null}
      {panels.length === 0 && <Empty>No panels: add one with a channel above.</Empty>}
      <div className="charts" data-testid="analysis-charts">
        {panels.map((p, k) => (
          <div className="signal-panel" key={k} data-testid="signal-panel" data-channels={p.join(",")}>
            <div className="signal-head no-print">
              {p.map((c) => (
                <span className="chip" key={c}>
                  {c}
                  <button
                    type="button"
                    aria-label={`remove ${c}`}
                    onClick={() => update((v) => ({ ...v, panels: v.panels.map((q, i) => (i === k ? q.filter((x) => x !== c) : q)).filter((q) => q.length) }))}
                  >
                    ×
                  </button>
                </span>
              ))}
              {p.length < MAX_PANEL_CHANNELS && (
                <ChannelSelect
                  channels={available}
                  exclude={p}
                  label="add"
                  testId="add-channel"
                  onPick={(ch) => update((v) => ({ ...v, panels: v.panels.map((q, i) => (i === k ? [...q, ch] : q)) }))}
                />
              )}
              <button
                type="button"
                title="add the same quantity as measured, estimated or commanded"
                onClick={() =>
                  update((v) => ({
                    ...v,
                    panels: v.panels.map((q, i) => (i === k ? withCounterparts(q, available, MAX_PANEL_CHANNELS) : q)),
                  }))
                }
              >
                + true/measured/estimated
              </button>
              <button type="button" aria-label="remove panel" onClick={() => update((v) => ({ ...v, panels: v.panels.filter((_, i) => i !== k) }))}>
                remove panel
              </button>
            </div>
            {data.loading && !plots[k].data[0].length ? (
              <Loading what="loading" />
            ) : (
              <TimeChart
                key={plots[k].lines.map((l) => l.label).join("|")}
                title={panelTitle(p)}
                series={plots[k].lines}
                data={plots[k].data}
                syncKey={`run-${run.id}`}
                markers={markers}
                bands={bands}
                height={170}
                clock={clock}
                onSeek={seekTo}
              />
            )}
          </div>
        ))}
      </div>
    </div>
  );
}

/**
 * The overlaid flight: the flights to pick from, its comparison with this run (GET /flights/{id}/compare: the
 * flight is A, the run B; its lag puts the flight on the run's time base) and the flight's channels the panels
 * need, decimated. Without a usable lag (the comparison failed) the flight is drawn unshifted.
 */
function useFlightOverlay(runId: number, flightId: number | null, align: FlightAlign, panels: string[][]) {
  const flights = useQuery({
    queryKey: ["flights-pick"],
    queryFn: async () => unwrap(await api.GET("/api/v1/flights", { params: { query: { limit: 200 } } })).items,
    staleTime: 30_000,
  });
  const query: Record<string, string> = { run_id: String(runId), ...(align === "xcorr" ? { align_channel: FLIGHT_ALIGN_CHANNEL } : {}) };
  const detail = useQuery({
    queryKey: ["flight", flightId],
    queryFn: async () => unwrap(await api.GET("/api/v1/flights/{flight_id}", { params: { path: { flight_id: flightId ?? 0 } } })),
    enabled: flightId !== null,
    staleTime: 600_000,
  });
  const comparison = useQuery({
    queryKey: ["flight-compare", flightId, runId, align],
    queryFn: async () =>
      unwrap(
        await api.GET("/api/v1/flights/{flight_id}/compare", {
          params: { path: { flight_id: flightId ?? 0 }, query: { run_id: runId, ...(align === "xcorr" ? { align_channel: FLIGHT_ALIGN_CHANNEL } : {}) } },
        }),
      ),
    enabled: flightId !== null,
    staleTime: 600_000,
    retry: false,
  });
  const channels = useMemo(() => flightChannelsFor(panels, detail.data?.meta.channels ?? []), [panels, detail.data]);
  const series = useQuery({
    queryKey: ["flight-series", flightId, channels.join(","), PLOT_POINTS],
    queryFn: async () =>
      unwrap(
        await api.GET("/api/v1/flights/{flight_id}/timeseries", {
          params: { path: { flight_id: flightId ?? 0 }, query: { channels: channels.join(","), max_points: PLOT_POINTS } },
        }),
      ).channels,
    enabled: flightId !== null && channels.length > 0,
    staleTime: 600_000,
  });
  const overlay: FlightOverlay | null = useMemo(() => {
    if (flightId === null || !detail.data || !series.data) return null;
    return { label: `flight ${flightId}`, channels: detail.data.meta.channels, series: series.data, lagS: comparison.data?.lag_s ?? 0 };
  }, [flightId, detail.data, series.data, comparison.data]);
  return {
    flights: flights.data,
    comparison: comparison.data ?? null,
    overlay,
    query,
    loading: flightId !== null && (detail.isLoading || comparison.isLoading || series.isLoading),
    error: detail.error ?? comparison.error ?? series.error ?? null,
  };
}

