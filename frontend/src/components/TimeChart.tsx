// A uPlot time-series panel: synced cursor and x-zoom across panels of the same group, fault-onset
// markers and shaded mode/phase bands drawn on the canvas, cheap updates for live data (setData).
import { useEffect, useRef } from "react";
import uPlot from "uplot";
import "uplot/dist/uPlot.min.css";
import type { ReplayClock } from "../lib/replay";

export interface SeriesDef {
  label: string;
  color: string;
  dash?: number[];
  width?: number;
  unit?: string;
  /** names of integer codes (phase, mode): the readout shows the name */
  codes?: readonly string[];
}
export interface Marker {
  t: number;
  label: string;
  color: string;
}
export interface Band {
  t0: number;
  t1: number;
  color: string;
  label?: string;
}

const groups = new Map<string, Set<uPlot>>();
const followers = new WeakMap<uPlot, () => void>();

/** A scale range that survives empty or flat data (uPlot cannot lay out axes on a null range). */
export function safeRange(min: number | null, max: number | null, pad: number): uPlot.Range.MinMax {
  if (min === null || max === null || !Number.isFinite(min) || !Number.isFinite(max)) return [0, 1];
  if (min === max) return [min - 1, max + 1];
  const p = (max - min) * pad;
  return [min - p, max + p];
}

function zoomSync(key: string): (u: uPlot, scale: string) => void {
  return (u: uPlot, scale: string) => {
      if (scale !== "x") return;
      const set = groups.get(key);
      if (!set) return;
      const { min, max } = u.scales.x;
      if (min === undefined || max === undefined) return;
      for (const other of set) {
        if (other === u) continue;
        const o = other.scales.x;
        if (o.min !== min || o.max !== max) other.setScale("x", { min, max });
      }
  };
}

export default function TimeChart(props: {
  title: string;
  series: SeriesDef[];
  data: uPlot.AlignedData;
  syncKey?: string;
  markers?: Marker[];
  bands?: Band[];
  height?: number;
  live?: boolean;
  testId?: string;
  /** a replay clock: the cursor (and the legend's readout) follows its time unless the mouse is on the panel */
  clock?: ReplayClock;
  /** a click (not a drag) on the panel at run time t */
  onSeek?: (t: number) => void;
}) {
  const { title, series, data, syncKey, markers, bands, height = 180, live = false, testId, clock, onSeek } = props;
  const seekRef = useRef(onSeek);
  seekRef.current = onSeek;
  const el = useRef<HTMLDivElement>(null);
  const plot = useRef<uPlot | null>(null);
  const deco = useRef<{ markers: Marker[]; bands: Band[] }>({ markers: [], bands: [] });
  deco.current = { markers: markers ?? [], bands: bands ?? [] };
  const seriesKey = series.map((s) => s.label + s.color).join("|");
  const hasData = (data[0]?.length ?? 0) > 0;

  useEffect(() => {
    const host = el.current;
    if (!host || !hasData) return;
    const drawDeco = (u: uPlot) => {
      const { ctx } = u;
      const top = u.bbox.top;
      const h = u.bbox.height;
      ctx.save();
      for (const b of deco.current.bands) {
        const x0 = u.valToPos(b.t0, "x", true);
        const x1 = u.valToPos(b.t1, "x", true);
        ctx.fillStyle = b.color;
        ctx.fillRect(Math.max(u.bbox.left, x0), top, Math.min(u.bbox.left + u.bbox.width, x1) - Math.max(u.bbox.left, x0), h);
      }
      ctx.lineWidth = 1.5 * devicePixelRatio;
      ctx.font = `${10 * devicePixelRatio}px sans-serif`;
      for (const m of deco.current.markers) {
        const x = u.valToPos(m.t, "x", true);
        if (x < u.bbox.left || x > u.bbox.left + u.bbox.width) continue;
        ctx.strokeStyle = m.color;
        ctx.setLineDash([4 * devicePixelRatio, 3 * devicePixelRatio]);
        ctx.beginPath();
        ctx.moveTo(x, top);
        ctx.lineTo(x, top + h);
        ctx.stroke();
        ctx.fillStyle = m.color;
        ctx.fillText(m.label, x + 3 * devicePixelRatio, top + 11 * devicePixelRatio);
      }
      ctx.restore();
    };
    const opts: uPlot.Options = {
      title,
      width: Math.max(200, host.clientWidth),
      height,
      cursor: syncKey ? { sync: { key: syncKey }, drag: { x: true, y: false } } : { drag: { x: !live, y: false } },
      legend: { live: true },
      scales: {
        x: { time: false, range: (_u, min, max) => safeRange(min, max, 0) },
        y: { range: (_u, min, max) => safeRange(min, max, 0.08) },
      },
      axes: [
        { stroke: "#9aa7b2", grid: { stroke: "#26323d" }, ticks: { stroke: "#26323d" }, label: "t (s)", labelSize: 18, size: 34 },
        { stroke: "#9aa7b2", grid: { stroke: "#26323d" }, ticks: { stroke: "#26323d" }, size: 52 },
      ],
      series: [
        { label: "t (s)", value: (_u, v) => (v === null || v === undefined ? "—" : v.toFixed(2)) },
        ...series.map((s) => ({
          label: s.unit ? `${s.label} (${s.unit})` : s.label,
          stroke: s.color,
          width: s.width ?? 1.5,
          dash: s.dash,
          spanGaps: true,
          points: { show: false },
          value: (_u: uPlot, v: number | null) =>
            v === null || v === undefined ? "—" : s.codes ? (s.codes[Math.round(v)] ?? v.toFixed(0)) : v.toFixed(2),
        })),
      ],
      hooks: {
        drawClear: [drawDeco],
        ...(syncKey ? { setScale: [zoomSync(syncKey)] } : {}),
      },
    };
    const u = new uPlot(opts, data, host);
    plot.current = u;
    if (syncKey) {
      if (!groups.has(syncKey)) groups.set(syncKey, new Set());
      groups.get(syncKey)!.add(u);
    }
    // replay cursor: set without publishing to the sync group (each panel follows the clock itself)
    let hovering = false;
    const follow = () => {
      if (!clock || (hovering && !clock.getState().playing)) return;
      u.setCursor({ left: u.valToPos(clock.getState().t, "x"), top: u.bbox.height / devicePixelRatio / 2 }, true); // not published to the sync group
    };
    const unfollow = clock?.subscribe(follow);
    followers.set(u, follow);
    let downX: number | null = null;
    const over = u.over;
    const onEnter = () => (hovering = true);
    const onLeave = () => {
      hovering = false;
      // the synced panels lost their cursor with this one's: back to the replay time, all of them
      for (const o of (syncKey && groups.get(syncKey)) || [u]) followers.get(o)?.();
    };
    const onDown = (e: MouseEvent) => (downX = e.clientX);
    const onUp = (e: MouseEvent) => {
      // a click seeks; a drag (zoom) does not
      if (downX !== null && Math.abs(e.clientX - downX) < 4 && seekRef.current) {
        const t = u.posToVal(e.clientX - over.getBoundingClientRect().left, "x");
        if (Number.isFinite(t)) seekRef.current(t);
      }
      downX = null;
    };
    over.addEventListener("mouseenter", onEnter);
    over.addEventListener("mouseleave", onLeave);
    over.addEventListener("mousedown", onDown);
    over.addEventListener("mouseup", onUp);
    follow();
    const ro = new ResizeObserver(() => {
      const w = Math.max(200, host.clientWidth);
      if (Math.abs(w - u.width) > 2) u.setSize({ width: w, height });
    });
    ro.observe(host);
    return () => {
      unfollow?.();
      over.removeEventListener("mouseenter", onEnter);
      over.removeEventListener("mouseleave", onLeave);
      over.removeEventListener("mousedown", onDown);
      over.removeEventListener("mouseup", onUp);
      ro.disconnect();
      if (syncKey) groups.get(syncKey)?.delete(u);
      u.destroy();
      plot.current = null;
    };
    // data is pushed by the effect below; recreate only when the panel's definition changes
    // eslint-disable-next-line react-hooks/exhaustive-deps
  }, [title, seriesKey, syncKey, height, live, hasData, clock]);

  useEffect(() => {
    const u = plot.current;
    if (!u) return;
    u.setData(data);
    if (clock) u.setCursor({ left: u.valToPos(clock.getState().t, "x"), top: u.bbox.height / devicePixelRatio / 2 }, true); // not published to the sync group
  }, [data, live, clock]);

  useEffect(() => {
    plot.current?.redraw(false);
  }, [markers, bands]);

  return (
    <div className="chart" ref={el} data-testid={testId} data-points={data[0]?.length ?? 0} style={hasData ? undefined : { height: height + 40 }}>
      {!hasData && (
        <div className="chart-empty">
          <strong>{title}</strong>
          <span className="muted">no data yet</span>
        </div>
      )}
    </div>
  );
}
