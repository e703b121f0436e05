// The run map (OpenLayers, canvas): tracks (true, GPS-reported, flight-computer estimate, baseline), the target
// and its strike circle, launch point and aircraft, over a vector base of a graticule and a scale bar; offline
// raster tiles when the deployment names a source (GET /api/v1/map/config). No internet here: no default tiles.
import "ol/ol.css";
import { useQuery } from "@tanstack/react-query";
import OlMap from "ol/Map";
import View from "ol/View";
import Feature from "ol/Feature";
import { defaults as defaultControls, MousePosition, ScaleLine } from "ol/control";
import { boundingExtent, buffer as bufferExtent, isEmpty } from "ol/extent";
import { MultiLineString, Point, Polygon } from "ol/geom";
import Graticule from "ol/layer/Graticule";
import TileLayer from "ol/layer/Tile";
import VectorLayer from "ol/layer/Vector";
import { fromLonLat } from "ol/proj";
import VectorSource from "ol/source/Vector";
import XYZ from "ol/source/XYZ";
import type ImageTile from "ol/ImageTile";
import type Tile from "ol/Tile";
import { Fill, RegularShape, Stroke, Style, Text } from "ol/style";
import { memo, useEffect, useMemo, useRef, useState } from "react";
import { api, getToken, unwrap } from "../api/client";
import { type LonLat, type Track, circleRing, distanceM, formatLatLon, lonLatExtent, pointCount } from "../lib/map";

export interface MapTrack {
  id: string;
  label: string;
  color: string;
  track: Track;
  dash?: number[];
  width?: number;
}

export interface MapTarget {
  lonlat: LonLat;
  radiusM: number;
}

interface Props {
  tracks: MapTrack[];
  target?: MapTarget | null;
  launch?: LonLat | null;
  aircraft?: { lonlat: LonLat; headingRad: number } | null;
  height?: number;
  /** the view refits when this changes (another run), not when tracks grow (a live run) */
  fitKey?: string | number;
}

function useMapConfig() {
  return useQuery({
    queryKey: ["map-config"],
    queryFn: async () => unwrap(await api.GET("/api/v1/map/config")),
    staleTime: Infinity,
  });
}

/** Tiles the API serves (an MBTiles) need the bearer token: an <img> cannot send it, fetch can. */
function authedTileLoad(tile: Tile, src: string): void {
  const img = (tile as ImageTile).getImage() as HTMLImageElement;
  fetch(src, { headers: { Authorization: `Bearer ${getToken() ?? ""}` } })
    .then((r) => (r.ok ? r.blob() : Promise.reject(new Error(String(r.status)))))
    .then((b) => {
      const url = URL.createObjectURL(b);
      img.onload = () => URL.revokeObjectURL(url);
      img.src = url;
    })
    .catch(() => tile.setState(3)); // TileState.ERROR
}

function trackGeometry(t: Track): MultiLineString {
  // single-point runs (a lone fix between gaps) are drawn as a zero-length segment: visible as a dot
  return new MultiLineString(t.map((run) => (run.length === 1 ? [run[0], run[0]] : run).map((p) => fromLonLat(p))));
}

const TARGET_STYLE = [
  new Style({ stroke: new Stroke({ color: "#ff5252", width: 2 }), fill: new Fill({ color: "rgba(255,82,82,0.08)" }) }),
];
const TARGET_POINT = new Style({
  image: new RegularShape({ points: 4, radius: 7, radius2: 0, angle: Math.PI / 4, stroke: new Stroke({ color: "#ff5252", width: 2 }) }),
  text: new Text({ text: "target", offsetX: 10, offsetY: -10, textAlign: "left", fill: new Fill({ color: "#ff8a80" }), font: "11px sans-serif" }),
});
const LAUNCH_STYLE = new Style({
  image: new RegularShape({ points: 4, radius: 5, angle: Math.PI / 4, fill: new Fill({ color: "#a5d6a7" }) }),
  text: new Text({ text: "launch", offsetX: 9, textAlign: "left", fill: new Fill({ color: "#a5d6a7" }), font: "11px sans-serif" }),
});

function aircraftStyle(headingRad: number): Style {
  return new Style({
    image: new RegularShape({ points: 3, radius: 8, rotation: headingRad, rotateWithView: true, fill: new Fill({ color: "#ffd400" }), stroke: new Stroke({ color: "#0b0f14", width: 1 }) }),
  });
}

function TrackMap({ tracks, target, launch, aircraft, height = 420, fitKey }: Props) {
  const el = useRef<HTMLDivElement>(null);
  const cursorEl = useRef<HTMLDivElement>(null);
  const map = useRef<OlMap | null>(null);
  const trackLayers = useRef(new Map<string, VectorLayer<VectorSource>>());
  const marks = useRef(new VectorSource());
  const tiles = useRef<TileLayer<XYZ> | null>(null);
  const fitted = useRef<string | number | undefined | null>(null);
  const targetRef = useRef<MapTarget | null | undefined>(target);
  const [zoom, setZoom] = useState<number | null>(null);
  const [hidden, setHidden] = useState<Set<string>>(new Set());
  const cfg = useMapConfig();
  targetRef.current = target;

  // the map and its fixed layers, once per mount
  useEffect(() => {
    if (!el.current) return;
    const graticule = new Graticule({
      strokeStyle: new Stroke({ color: "rgba(176,190,197,0.28)", width: 1, lineDash: [2, 4] }),
      showLabels: true,
      wrapX: false,
      // longitudes along the top edge: the bottom-left corner holds the scale bar
      lonLabelPosition: 0.97,
      lonLabelStyle: new Text({ font: "10px sans-serif", textBaseline: "top", fill: new Fill({ color: "#90a4ae" }) }),
      latLabelStyle: new Text({ font: "10px sans-serif", textAlign: "end", fill: new Fill({ color: "#90a4ae" }) }),
      zIndex: 1,
    });
    const m = new OlMap({
      target: el.current,
      layers: [graticule, new VectorLayer({ source: marks.current, zIndex: 20 })],
      view: new View({ center: fromLonLat([8, 47]), zoom: 12, maxZoom: 22, minZoom: 2 }),
      controls: defaultControls({ attributionOptions: { collapsible: true } }).extend([
        new ScaleLine({ units: "metric", bar: true, steps: 2, text: true, minWidth: 140 }),
        new MousePosition({
          projection: "EPSG:4326",
          target: cursorEl.current ?? undefined,
          placeholder: "move over the map for coordinates",
          coordinateFormat: (c) => {
            if (!c) return "";
            const t = targetRef.current;
            const txt = formatLatLon(c[0], c[1]);
            return t ? `${txt} · ${Math.round(distanceM(t.lonlat, [c[0], c[1]]))} m from target` : txt;
          },
        }),
      ]),
    });
    const onMove = () => setZoom(m.getView().getZoom() ?? null);
    m.on("moveend", onMove);
    map.current = m;
    const layers = trackLayers.current;
    return () => {
      m.setTarget(undefined);
      map.current = null;
      layers.clear();
    };
  }, []);

  // the optional offline tile source
  useEffect(() => {
    const m = map.current;
    const c = cfg.data;
    if (!m || !c?.tiles_url) return;
    const sameOrigin = c.tiles_url.startsWith("/");
    const layer = new TileLayer({
      source: new XYZ({
        url: c.tiles_url,
        maxZoom: c.max_zoom,
        attributions: c.attribution || undefined,
        ...(sameOrigin ? { tileLoadFunction: authedTileLoad } : { crossOrigin: "anonymous" }),
      }),
      zIndex: 0,
    });
    m.addLayer(layer);
    tiles.current = layer;
    return () => {
      m.removeLayer(layer);
      tiles.current = null;
    };
  }, [cfg.data]);

  // one vector layer per track, its features replaced when the track changes
  useEffect(() => {
    const m = map.current;
    if (!m) return;
    const keep = new Set(tracks.map((t) => t.id));
    for (const [id, layer] of trackLayers.current) {
      if (!keep.has(id)) {
        m.removeLayer(layer);
        trackLayers.current.delete(id);
      }
    }
    tracks.forEach((t, i) => {
      let layer = trackLayers.current.get(t.id);
      if (!layer) {
        layer = new VectorLayer({ source: new VectorSource(), zIndex: 10 + i, properties: { trackId: t.id } });
        m.addLayer(layer);
        trackLayers.current.set(t.id, layer);
      }
      layer.setStyle(new Style({ stroke: new Stroke({ color: t.color, width: t.width ?? 2, lineDash: t.dash }) }));
      layer.setVisible(!hidden.has(t.id));
      const src = layer.getSource()!;
      src.clear(true);
      if (t.track.length) src.addFeature(new Feature(trackGeometry(t.track)));
    });
  }, [tracks, hidden]);

  // target, strike circle, launch, aircraft
  useEffect(() => {
    const src = marks.current;
    src.clear(true);
    if (target) {
      const ring = new Feature(new Polygon([circleRing(target.lonlat, target.radiusM).map((p) => fromLonLat(p))]));
      ring.setStyle(TARGET_STYLE);
      const pt = new Feature(new Point(fromLonLat(target.lonlat)));
      pt.setStyle(TARGET_POINT);
      src.addFeatures([ring, pt]);
    }
    if (launch) {
      const f = new Feature(new Point(fromLonLat(launch)));
      f.setStyle(LAUNCH_STYLE);
      src.addFeature(f);
    }
    if (aircraft) {
      const f = new Feature(new Point(fromLonLat(aircraft.lonlat)));
      f.setStyle(aircraftStyle(aircraft.headingRad));
      src.addFeature(f);
    }
  }, [target, launch, aircraft]);

  const extent = useMemo(() => {
    const extra: LonLat[] = [];
    if (launch) extra.push(launch);
    if (target) extra.push(...circleRing(target.lonlat, target.radiusM, 8));
    return lonLatExtent(
      tracks.map((t) => t.track),
      extra,
    );
  }, [tracks, target, launch]);
  const tracksExtent = useMemo(() => lonLatExtent(tracks.filter((t) => !hidden.has(t.id)).map((t) => t.track)), [tracks, hidden]);

  /** The view on `ext` (default: tracks, launch and target). */
  const fit = (ext = extent) => {
    const m = map.current;
    if (!m || !ext) return;
    const e = boundingExtent([fromLonLat([ext[0], ext[1]]), fromLonLat([ext[2], ext[3]])]);
    const padded = isEmpty(e) ? bufferExtent(e, 200) : e;
    m.getView().fit(padded, { padding: [30, 30, 40, 30], maxZoom: 18 });
    setZoom(m.getView().getZoom() ?? null);
  };

  // fit once there is something to show, and again for another run; a growing live track keeps the view
  useEffect(() => {
    const hasTrack = tracks.some((t) => pointCount(t.track) > 1);
    if (!extent || !hasTrack || fitted.current === (fitKey ?? "once")) return;
    fitted.current = fitKey ?? "once";
    fit();
    // eslint-disable-next-line react-hooks/exhaustive-deps
  }, [extent, fitKey]);

  const counts = tracks.map((t) => `${t.id}:${pointCount(t.track)}`).join(" ");
  const drawn = tracks.filter((t) => pointCount(t.track) > 0 && !hidden.has(t.id)).length;
  const toggle = (id: string) =>
    setHidden((h) => {
      const n = new Set(h);
      if (n.has(id)) n.delete(id);
      else n.add(id);
      return n;
    });
  return (
    <div className="trackmap" data-testid="track-map" data-track-layers={drawn} data-track-points={counts} data-zoom={zoom?.toFixed(2) ?? ""} data-tiles={cfg.data?.tiles_source ?? "none"}>
      <div className="trackmap-bar no-print">
        {tracks.map((t) => (
          <label key={t.id} className="check legend-item" data-testid={`map-legend-${t.id}`}>
            <input type="checkbox" checked={!hidden.has(t.id)} onChange={() => toggle(t.id)} />
            <span className="swatch" style={{ background: t.color, opacity: t.dash ? 0.7 : 1 }} /> {t.label}
            <span className="muted"> ({pointCount(t.track) ? `${pointCount(t.track)} pts` : "none"})</span>
          </label>
        ))}
        <span className="trackmap-fit">
          fit:{" "}
          <button type="button" className="small" onClick={() => fit()} disabled={!extent} data-testid="map-fit" title="tracks, launch and target">
            all
          </button>{" "}
          <button type="button" className="small" onClick={() => fit(tracksExtent)} disabled={!tracksExtent} data-testid="map-fit-tracks" title="the shown tracks only">
            tracks
          </button>
        </span>
      </div>
      <div ref={el} className="trackmap-canvas" style={{ height }} role="img" aria-label="map of the run's tracks, target and strike circle" />
      <div className="trackmap-foot">
        <span ref={cursorEl} className="trackmap-cursor" data-testid="map-cursor" />
        <span className="muted">
          {cfg.data?.tiles_url ? "offline tiles · " : "no base tiles (set UAVSIM_MAP_TILES_URL or UAVSIM_MAP_MBTILES) · "}
          wheel or +/− to zoom, drag to pan
        </span>
      </div>
    </div>
  );
}

export default memo(TrackMap);
