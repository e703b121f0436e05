// A finished (or flying) run's map: its recorded true, GPS and estimated tracks and its baseline's true track.
import { useQuery } from "@tanstack/react-query";
import { useMemo } from "react";
import { api, unwrap } from "../api/client";
import { type LonLat, geodeticFromNed, maskBy, trackFromSeries } from "../lib/map";
import type { Series } from "../lib/series";
import TrackMap, { type MapTrack } from "./TrackMap";

// sim_worker/sensors/gps.py: fix_type 1 no fix, 2 2D, 3 3D
const GPS_FIX_2D = 2;
export const TRACK_COLORS = { true: "#4fc3f7", gps: "#ffb74d", nav: "#e040fb", baseline: "#90a4ae" } as const;
const CHANNELS = "lat_deg,lon_deg,gps_lat_deg,gps_lon_deg,gps_fix_type,nav_north_m,nav_east_m";
// evenly spaced samples shared by every channel (method=stride): lat pairs with lon exactly
const MAX_POINTS = 6000;

export interface MissionGeo {
  launch_lat_deg: number;
  launch_lon_deg: number;
  target_north_m: number;
  target_east_m: number;
  strike_radius_m: number;
}

async function load(runId: number, channels: string) {
  return unwrap(
    await api.GET("/api/v1/runs/{run_id}/timeseries", { params: { path: { run_id: runId }, query: { channels, max_points: MAX_POINTS, method: "stride" } } }),
  ).channels;
}

/** The GPS channels with the samples without a fix (the receiver reports 0°, 0° then) taken out. */
function gpsFixed(s: Record<string, Series | undefined>): Record<string, Series | undefined> {
  const fix = s.gps_fix_type;
  const keep = (v: number | null) => v !== null && v >= GPS_FIX_2D;
  return { gps_lat_deg: maskBy(s.gps_lat_deg, fix, keep), gps_lon_deg: maskBy(s.gps_lon_deg, fix, keep) };
}

/** Launch point, target and strike circle of a mission, on the map (the target is metres from launch). */
export function missionMarks(m: MissionGeo | undefined) {
  if (!m) return { launch: null, target: null };
  const launch: LonLat = [m.launch_lon_deg, m.launch_lat_deg];
  const target = { lonlat: geodeticFromNed(m.target_north_m, m.target_east_m, m.launch_lat_deg, m.launch_lon_deg), radiusM: m.strike_radius_m };
  return { launch, target };
}

export default function RunMap({ runId, baselineId, mission, height }: { runId: number; baselineId?: number | null; mission?: MissionGeo; height?: number }) {
  const run = useQuery({ queryKey: ["map-series", runId], queryFn: () => load(runId, CHANNELS), staleTime: 600_000 });
  const base = useQuery({ queryKey: ["map-series-baseline", baselineId], queryFn: () => load(baselineId!, "lat_deg,lon_deg"), enabled: !!baselineId, staleTime: 600_000 });
  const marks = useMemo(() => missionMarks(mission), [mission]);
  const tracks: MapTrack[] = useMemo(() => {
    const s = run.data ?? {};
    const origin = mission ? { lat0Deg: mission.launch_lat_deg, lon0Deg: mission.launch_lon_deg } : undefined;
    const out: MapTrack[] = [];
    if (base.data) out.push({ id: "baseline", label: `baseline (run ${baselineId}) true`, color: TRACK_COLORS.baseline, dash: [6, 4], width: 1.5, track: trackFromSeries(base.data, "lat_deg", "lon_deg") });
    out.push({ id: "true", label: "true", color: TRACK_COLORS.true, width: 2.5, track: trackFromSeries(s, "lat_deg", "lon_deg") });
    out.push({ id: "gps", label: "GPS-reported", color: TRACK_COLORS.gps, width: 1.5, track: trackFromSeries(gpsFixed(s), "gps_lat_deg", "gps_lon_deg") });
    out.push({ id: "nav", label: "flight computer estimate", color: TRACK_COLORS.nav, width: 1.5, dash: [4, 3], track: origin ? trackFromSeries(s, "nav_north_m", "nav_east_m", origin) : [] });
    return out;
  }, [run.data, base.data, baselineId, mission]);
  if (run.error) return <div className="state error">map: {String(run.error)}</div>;
  return <TrackMap tracks={tracks} target={marks.target} launch={marks.launch} height={height} fitKey={runId} />;
}
