// Primary flight display (SVG): attitude indicator with horizon, pitch ladder and roll scale; heading tape;
// airspeed and altitude tapes; vertical speed; FC mode, GPS satellites/fix; a banner while a fault is active.
import { memo } from "react";
import { RAD2DEG, fmt } from "../lib/format";
import {
  ROLL_SCALE_TICKS,
  fixLabel,
  headingDeg,
  headingLabel,
  headingTicks,
  horizonTransform,
  pitchLadder,
  tapeOffset,
  tapeTicks,
  vsiOffset,
} from "../lib/pfd";

export interface PfdState {
  t_s: number;
  roll_rad: number;
  pitch_rad: number;
  yaw_rad: number;
  airspeed_mps: number;
  alt_agl_m: number;
  climb_rate_mps: number;
  mode: string;
  phase: string;
  gps_satellites: number;
  gps_fix_type: number;
  active_faults: string[];
  throttle_norm?: number;
}

const W = 560;
const H = 400;
const CX = 280;
const CY = 195;
const HALF = 120; // attitude indicator half size
const PX_DEG = 4;

function Pfd({ s }: { s: PfdState | null }) {
  if (!s) {
    return (
      <svg className="pfd" viewBox={`0 0 ${W} ${H}`} role="img" aria-label="primary flight display: waiting for data">
        <rect width={W} height={H} fill="#111" />
        <text x={CX} y={CY} fill="#aaa" textAnchor="middle" fontSize="16">
          waiting for telemetry…
        </text>
      </svg>
    );
  }
  const rollDeg = s.roll_rad * RAD2DEG;
  const pitchDeg = s.pitch_rad * RAD2DEG;
  const hdg = headingDeg(s.yaw_rad);
  const { rotateDeg, shiftPx } = horizonTransform(s.roll_rad, s.pitch_rad, PX_DEG);
  const faulted = s.active_faults.length > 0;
  const gpsBad = s.gps_fix_type < 3 || s.gps_satellites < 6;
  return (
    <svg
      className="pfd"
      viewBox={`0 0 ${W} ${H}`}
      role="img"
      aria-label={`attitude roll ${fmt(rollDeg)} degrees, pitch ${fmt(pitchDeg)} degrees, heading ${hdg}`}
      data-testid="pfd"
      data-t={s.t_s.toFixed(2)}
      data-roll={rollDeg.toFixed(2)}
      data-pitch={pitchDeg.toFixed(2)}
      data-heading={hdg}
      fontFamily="ui-monospace, monospace"
    >
      <defs>
        <clipPath id="adi-clip">
          <rect x={CX - HALF} y={CY - HALF} width={HALF * 2} height={HALF * 2} rx="14" />
        </clipPath>
        <clipPath id="spd-clip">
          <rect x={60} y={CY - HALF} width={72} height={HALF * 2} />
        </clipPath>
        <clipPath id="alt-clip">
          <rect x={424} y={CY - HALF} width={78} height={HALF * 2} />
        </clipPath>
        <clipPath id="hdg-clip">
          <rect x={CX - HALF} y={H - 58} width={HALF * 2} height={40} />
        </clipPath>
      </defs>
      <rect width={W} height={H} fill="#0b0f14" />
      {/* attitude indicator */}
      <g clipPath="url(#adi-clip)">
        <g transform={`rotate(${rotateDeg} ${CX} ${CY}) translate(0 ${shiftPx})`} data-testid="horizon">
          <rect x={CX - 600} y={CY - 1200} width={1200} height={1200} fill="#1e6bb8" />
          <rect x={CX - 600} y={CY} width={1200} height={1200} fill="#7a4a1e" />
          <line x1={CX - 600} x2={CX + 600} y1={CY} y2={CY} stroke="#fff" strokeWidth="2" />
          {pitchLadder(pitchDeg).map((p) => {
            const y = CY - p * PX_DEG;
            const w = p % 10 === 0 ? 36 : 18;
            return (
              <g key={p} stroke="#fff" strokeWidth="1.5">
                <line x1={CX - w} x2={CX + w} y1={y} y2={y} strokeDasharray={p < 0 ? "5 3" : undefined} />
                {p % 10 === 0 && (
                  <>
                    <text x={CX - w - 6} y={y + 4} fill="#fff" stroke="none" fontSize="11" textAnchor="end">
                      {Math.abs(p)}
                    </text>
                    <text x={CX + w + 6} y={y + 4} fill="#fff" stroke="none" fontSize="11">
                      {Math.abs(p)}
                    </text>
                  </>
                )}
              </g>
            );
          })}
        </g>
        {/* roll scale (fixed) with the roll pointer (rotating) */}
        <g stroke="#fff" strokeWidth="2" fill="none">
          {ROLL_SCALE_TICKS.map((a) => {
            const r1 = HALF - 8;
            const r2 = a % 30 === 0 ? HALF - 24 : HALF - 16;
            const rad = ((a - 90) * Math.PI) / 180;
            return (
              <line
                key={a}
                x1={CX + r1 * Math.cos(rad)}
                y1={CY + r1 * Math.sin(rad)}
                x2={CX + r2 * Math.cos(rad)}
                y2={CY + r2 * Math.sin(rad)}
              />
            );
          })}
        </g>
        <g transform={`rotate(${rollDeg} ${CX} ${CY})`}>
          <polygon points={`${CX},${CY - HALF + 26} ${CX - 8},${CY - HALF + 40} ${CX + 8},${CY - HALF + 40}`} fill="#ffd400" />
        </g>
        {/* aircraft symbol */}
        <g stroke="#ffd400" strokeWidth="4" fill="none" strokeLinecap="round">
          <polyline points={`${CX - 70},${CY} ${CX - 28},${CY} ${CX - 18},${CY + 10}`} />
          <polyline points={`${CX + 70},${CY} ${CX + 28},${CY} ${CX + 18},${CY + 10}`} />
          <circle cx={CX} cy={CY} r="3" fill="#ffd400" />
        </g>
        {faulted && (
          <g data-testid="fault-banner">
            <rect x={CX - HALF} y={CY + HALF - 30} width={HALF * 2} height={30} fill="#c62828" opacity="0.92" />
            <text x={CX} y={CY + HALF - 10} fill="#fff" fontSize="13" textAnchor="middle" fontWeight="bold">
              FAULT {s.active_faults.join(", ")}
            </text>
          </g>
        )}
      </g>
      <text x={CX} y={CY - HALF - 6} fill="#cfd8dc" fontSize="12" textAnchor="middle">
        roll {fmt(rollDeg)}° pitch {fmt(pitchDeg)}°
      </text>
      {/* airspeed tape */}
      <Tape x={60} width={72} value={s.airspeed_mps} pxPerUnit={4} step={5} halfRange={32} clip="spd-clip" label="IAS m/s" align="right" digits={1} min={0} />
      {/* altitude tape */}
      <Tape x={424} width={78} value={s.alt_agl_m} pxPerUnit={1} step={20} halfRange={125} clip="alt-clip" label="ALT m AGL" align="left" digits={0} min={0} />
      {/* vertical speed */}
      <g>
        <rect x={508} y={CY - 90} width={28} height={180} fill="#1b232c" rx="4" />
        {[-10, -5, 0, 5, 10].map((v) => (
          <line key={v} x1={508} x2={516} y1={CY + vsiOffset(v, 86)} y2={CY + vsiOffset(v, 86)} stroke="#90a4ae" />
        ))}
        <line x1={536} y1={CY} x2={514} y2={CY + vsiOffset(s.climb_rate_mps, 86)} stroke="#fff" strokeWidth="3" data-testid="vsi" />
        <text x={522} y={CY + 108} fill="#fff" fontSize="11" textAnchor="middle">
          {fmt(s.climb_rate_mps)}
        </text>
        <text x={522} y={CY - 98} fill="#90a4ae" fontSize="10" textAnchor="middle">
          VS
        </text>
      </g>
      {/* heading tape */}
      <g>
        <rect x={CX - HALF} y={H - 58} width={HALF * 2} height={40} fill="#1b232c" />
        <g clipPath="url(#hdg-clip)">
          {headingTicks(hdg).map(({ deg, offset }) => (
            <g key={`${deg}-${offset}`}>
              <line x1={CX + offset * 3} x2={CX + offset * 3} y1={H - 58} y2={H - 48} stroke="#fff" />
              <text x={CX + offset * 3} y={H - 30} fill="#fff" fontSize="12" textAnchor="middle">
                {headingLabel(deg)}
              </text>
            </g>
          ))}
        </g>
        <rect x={CX - 22} y={H - 78} width={44} height={20} fill="#000" stroke="#ffd400" />
        <text x={CX} y={H - 63} fill="#ffd400" fontSize="14" textAnchor="middle" data-testid="heading">
          {String(hdg).padStart(3, "0")}
        </text>
      </g>
      {/* status strip */}
      <g fontSize="13">
        <rect x={0} y={0} width={W} height={34} fill="#141b22" />
        <text x={12} y={22} fill="#80cbc4" data-testid="fc-mode">
          FC {s.mode.toUpperCase()}
        </text>
        <text x={190} y={22} fill="#cfd8dc">
          {s.phase.toUpperCase()}
        </text>
        <text x={300} y={22} fill={gpsBad ? "#ff8a65" : "#a5d6a7"} data-testid="gps">
          GPS {s.gps_satellites} sats · {fixLabel(s.gps_fix_type)}
        </text>
        <text x={W - 12} y={22} fill="#cfd8dc" textAnchor="end">
          T+{s.t_s.toFixed(1)} s
        </text>
      </g>
      {s.throttle_norm !== undefined && (
        <text x={12} y={H - 30} fill="#cfd8dc" fontSize="12">
          THR {Math.round(s.throttle_norm * 100)}%
        </text>
      )}
    </svg>
  );
}

function Tape(props: {
  x: number;
  width: number;
  value: number;
  pxPerUnit: number;
  step: number;
  halfRange: number;
  clip: string;
  label: string;
  align: "left" | "right";
  digits: number;
  /** no tick below this (no negative height above ground, no negative airspeed) */
  min?: number;
}) {
  const { x, width, value, pxPerUnit, step, halfRange, clip, label, align, digits, min } = props;
  const tickX = align === "right" ? x + width : x;
  const dir = align === "right" ? -1 : 1;
  return (
    <g>
      <rect x={x} y={CY - HALF} width={width} height={HALF * 2} fill="#1b232c" />
      <g clipPath={`url(#${clip})`}>
        {tapeTicks(value, halfRange, step, min).map((v) => {
          const y = CY + tapeOffset(v, value, pxPerUnit);
          return (
            <g key={v}>
              <line x1={tickX} x2={tickX + dir * 10} y1={y} y2={y} stroke="#fff" />
              <text x={tickX + dir * 14} y={y + 4} fill="#fff" fontSize="12" textAnchor={align === "right" ? "end" : "start"}>
                {v}
              </text>
            </g>
          );
        })}
      </g>
      <rect x={x - 2} y={CY - 13} width={width + 4} height={26} fill="#000" stroke="#ffd400" />
      <text x={x + width / 2} y={CY + 5} fill="#ffd400" fontSize="15" textAnchor="middle">
        {fmt(value, digits)}
      </text>
      <text x={x + width / 2} y={CY - HALF - 6} fill="#90a4ae" fontSize="11" textAnchor="middle">
        {label}
      </text>
    </g>
  );
}

export default memo(Pfd);
