// The run's signals: panels of any recorded channels (picked by group: true, measured, estimated/commanded,
// servo), the same channels of other runs of the campaign overlaid (its baseline, a sweep's or repetitions'
// runs), one time base per panel so the readout has every value at the cursor, the cursor on the replay
// clock. The view (panels, overlays, time) is the URL's query: a copied link reproduces it.
import { useQuery } from "@tanstack/react-query";
import { useMemo, useState } from "react";
import { useSearchParams } from "react-router-dom";
import { type Run, type RunDetail, api, unwrap } from "../api/client";
import { useRunSeries } from "../api/series";
import { type ReplayClock, seek } from "../lib/replay";
import {
  MAX_OVERLAYS,
  MAX_PANELS,
  MAX_PANEL_CHANNELS,
  type View,
  currentQuery,
  decodeView,
  encodeView,
  groupChannels,
  panelSeries,
  panelTitle,
  withCounterparts,
} from "../lib/signals";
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
        ),
      ),
    // data.version changes whenever a series arrives
    // eslint-disable-next-line react-hooks/exhaustive-deps
    [panels, overlays.join(","), data.version],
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
        degraded flight-computer modes; yellow line: the analysis’s detection; dashed: overlaid runs.
      </p>
      {data.error ? <ErrorBox error={data.error} /> : null}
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
