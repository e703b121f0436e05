// Top-down trajectory in local metres (north up, east right): the run's path, its baseline, the target.
// No map tiles: the bench has no internet.
import { memo, type ReactElement } from "react";

export interface Path {
  north: ArrayLike<number>;
  east: ArrayLike<number>;
}

function bounds(paths: Path[], extra: [number, number][]): { n0: number; n1: number; e0: number; e1: number } {
  let n0 = Infinity;
  let n1 = -Infinity;
  let e0 = Infinity;
  let e1 = -Infinity;
  const add = (n: number, e: number) => {
    if (!Number.isFinite(n) || !Number.isFinite(e)) return;
    n0 = Math.min(n0, n);
    n1 = Math.max(n1, n);
    e0 = Math.min(e0, e);
    e1 = Math.max(e1, e);
  };
  for (const p of paths) for (let i = 0; i < p.north.length; i++) add(p.north[i], p.east[i]);
  for (const [n, e] of extra) add(n, e);
  if (!Number.isFinite(n0)) return { n0: -100, n1: 100, e0: -100, e1: 100 };
  return { n0, n1, e0, e1 };
}

function polyline(p: Path, map: (n: number, e: number) => [number, number], maxPts = 1500): string {
  const len = p.north.length;
  const stride = Math.max(1, Math.floor(len / maxPts));
  const out: string[] = [];
  for (let i = 0; i < len; i += stride) {
    const [x, y] = map(p.north[i], p.east[i]);
    if (Number.isFinite(x) && Number.isFinite(y)) out.push(`${x.toFixed(1)},${y.toFixed(1)}`);
  }
  if (len > 0 && (len - 1) % stride !== 0) {
    const [x, y] = map(p.north[len - 1], p.east[len - 1]);
    out.push(`${x.toFixed(1)},${y.toFixed(1)}`);
  }
  return out.join(" ");
}

function niceStep(span: number): number {
  const raw = span / 5;
  const p = 10 ** Math.floor(Math.log10(raw));
  for (const m of [1, 2, 5, 10]) if (m * p >= raw) return m * p;
  return 10 * p;
}

function Trajectory(props: {
  path: Path;
  baseline?: Path | null;
  target?: { north_m: number; east_m: number; radius_m?: number } | null;
  headingRad?: number | null;
  /** the aircraft's position (a replay's time) instead of the path's last point */
  marker?: { north_m: number; east_m: number } | null;
  width?: number;
  height?: number;
}) {
  const { path, baseline, target, headingRad, marker, width = 420, height = 320 } = props;
  const extra: [number, number][] = [[0, 0]];
  if (target) extra.push([target.north_m, target.east_m]);
  const b = bounds(baseline ? [path, baseline] : [path], extra);
  const pad = 24;
  const spanN = Math.max(b.n1 - b.n0, 50);
  const spanE = Math.max(b.e1 - b.e0, 50);
  const scale = Math.min((width - 2 * pad) / spanE, (height - 2 * pad) / spanN);
  const cn = (b.n0 + b.n1) / 2;
  const ce = (b.e0 + b.e1) / 2;
  const map = (n: number, e: number): [number, number] => [width / 2 + (e - ce) * scale, height / 2 - (n - cn) * scale];
  const step = niceStep(Math.max(spanN, spanE));
  const grid: ReactElement[] = [];
  const eMin = ce - width / 2 / scale;
  const eMax = ce + width / 2 / scale;
  const nMin = cn - height / 2 / scale;
  const nMax = cn + height / 2 / scale;
  for (let e = Math.ceil(eMin / step) * step; e <= eMax; e += step) {
    const [x] = map(0, e);
    grid.push(<line key={`e${e}`} x1={x} x2={x} y1={0} y2={height} stroke="#1f2a33" />);
  }
  for (let n = Math.ceil(nMin / step) * step; n <= nMax; n += step) {
    const [, y] = map(n, 0);
    grid.push(<line key={`n${n}`} x1={0} x2={width} y1={y} y2={y} stroke="#1f2a33" />);
  }
  const last = path.north.length - 1;
  const cur = marker ? map(marker.north_m, marker.east_m) : last >= 0 ? map(path.north[last], path.east[last]) : null;
  const [lx, ly] = map(0, 0);
  return (
    <svg className="trajectory" viewBox={`0 0 ${width} ${height}`} role="img" aria-label="top-down trajectory in local metres" data-testid="trajectory" data-points={path.north.length}>
      <rect width={width} height={height} fill="#0b0f14" />
      {grid}
      {baseline && <polyline points={polyline(baseline, map)} fill="none" stroke="#78909c" strokeWidth="1.5" strokeDasharray="6 4" />}
      <polyline points={polyline(path, map)} fill="none" stroke="#4fc3f7" strokeWidth="2" />
      <g>
        <rect x={lx - 4} y={ly - 4} width={8} height={8} fill="#a5d6a7" />
        <text x={lx + 8} y={ly + 4} fill="#a5d6a7" fontSize="11">
          launch
        </text>
      </g>
      {target && (() => {
        const [tx, ty] = map(target.north_m, target.east_m);
        const r = Math.max(4, (target.radius_m ?? 30) * scale);
        return (
          <g>
            <circle cx={tx} cy={ty} r={r} fill="none" stroke="#ff5252" strokeWidth="1.5" />
            <line x1={tx - 6} x2={tx + 6} y1={ty} y2={ty} stroke="#ff5252" />
            <line x1={tx} x2={tx} y1={ty - 6} y2={ty + 6} stroke="#ff5252" />
            <text x={tx + 8} y={ty - 6} fill="#ff8a80" fontSize="11">
              target
            </text>
          </g>
        );
      })()}
      {cur && (
        <g transform={`translate(${cur[0]} ${cur[1]}) rotate(${((headingRad ?? 0) * 180) / Math.PI})`} data-testid="aircraft" data-x={cur[0].toFixed(1)} data-y={cur[1].toFixed(1)}>
          <polygon points="0,-9 6,7 0,3 -6,7" fill="#ffd400" />
        </g>
      )}
      <text x={8} y={height - 8} fill="#78909c" fontSize="11">
        grid {step} m · north up{baseline ? " · dashed: baseline" : ""}
      </text>
    </svg>
  );
}

export default memo(Trajectory);
