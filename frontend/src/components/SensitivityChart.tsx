// One sensitivity curve of a campaign: the share of runs worse than nominal and the median miss distance
// against the swept amplitude, in one phase (the API's SensitivityCurveOut; docs/reports.md).
import type { Schemas } from "../api/client";
import { fmt } from "../lib/format";

export type Curve = Schemas["SensitivityCurveOut"];

const W = 340;
const H = 150;
const L = 34;
const R = 40;
const T = 10;
const B = 26;

export default function SensitivityChart({ curve }: { curve: Curve }) {
  const xs = curve.amplitude;
  const lo = Math.min(...xs);
  const hi = Math.max(...xs);
  const x = (a: number) => L + ((W - L - R) * (a - lo)) / (hi - lo || 1);
  const y = (f: number) => T + (H - T - B) * (1 - f);
  const miss = curve.miss_distance_m.map((m) => (m === null || m === undefined ? null : m));
  const missMax = Math.max(1, ...miss.filter((m): m is number => m !== null));
  const share = xs.map((a, i) => `${x(a)},${y(curve.worse_than_nominal[i])}`).join(" ");
  const missPts = xs
    .map((a, i) => (miss[i] === null ? null : `${x(a)},${y((miss[i] as number) / missMax)}`))
    .filter((p): p is string => p !== null)
    .join(" ");
  return (
    <figure className="sensitivity" data-testid="sensitivity-curve">
      <figcaption>
        {curve.fault} · {curve.param} · {curve.phase}
      </figcaption>
      <svg viewBox={`0 0 ${W} ${H}`} role="img" aria-label={`${curve.fault} ${curve.param} in ${curve.phase}: share worse than nominal against amplitude`}>
        <rect x={L} y={T} width={W - L - R} height={H - T - B} fill="#0b1116" stroke="#37474f" />
        {[0, 0.5, 1].map((f) => (
          <text key={f} x={L - 4} y={y(f) + 4} fill="#ef9a9a" fontSize="10" textAnchor="end">
            {f * 100}%
          </text>
        ))}
        <text x={W - R + 4} y={y(1) + 4} fill="#90caf9" fontSize="10">
          {fmt(missMax, 0)} m
        </text>
        <text x={W - R + 4} y={y(0) + 4} fill="#90caf9" fontSize="10">
          0 m
        </text>
        {xs.map((a, i) => (
          <text key={i} x={x(a)} y={H - 10} fill="#90a4ae" fontSize="10" textAnchor="middle">
            {fmt(a, Math.abs(a) < 1 ? 3 : 1)}
          </text>
        ))}
        <polyline points={missPts} fill="none" stroke="#90caf9" strokeDasharray="5 3" strokeWidth="1.5" />
        <polyline points={share} fill="none" stroke="#ef5350" strokeWidth="2" />
        {xs.map((a, i) => (
          <circle key={i} cx={x(a)} cy={y(curve.worse_than_nominal[i])} r="3" fill="#ef5350">
            <title>{`${curve.param} ${a}: ${curve.runs[i]} runs, ${fmt(curve.worse_than_nominal[i] * 100, 0)}% worse than nominal, median miss ${fmt(miss[i], 1)} m`}</title>
          </circle>
        ))}
      </svg>
    </figure>
  );
}
