// The viser 3D view of a run (aircraft pose and path), one scene per embedded view. The backend's viser server
// listens on the loopback interface only; the API relays it at `url` (/api/v1/viewer/3d/) to signed-in users.
// Opening the view (POST /viewer/runs/{id}) gives it a `view_id` of its own and sets the short-lived, HttpOnly
// cookie the embedded page and its WebSocket are let in with; the page's viser client connects on
// `socket_path` (`?view=`), passed in viser's `?websocket=` parameter, so this page sees its own run whatever
// other viewers show. With a replay `clock`, the cursor time is sent (throttled) and the 3D aircraft takes the
// recorded pose at that time (docs/user-guide.md "3D view").
// Degrades to a message when the viewer is not running.
import { useEffect, useState } from "react";
import { type ViewerView, api } from "../api/client";
import type { ReplayClock } from "../lib/replay";

const CURSOR_EVERY_MS = 200;

// `/api/v1/viewer` belongs to backend/viewer; it is optional (the UI works without it).
async function openView(runId: number): Promise<ViewerView | null> {
  const res = await api.POST("/api/v1/viewer/runs/{run_id}", { params: { path: { run_id: runId } } });
  return res.data ?? null;
}

/** The embedded page's address: viser's page with the WebSocket of this view (absolute, same origin). */
export function viewerSrc(view: ViewerView, loc: { protocol: string; host: string } = window.location): string | null {
  if (!view.url || !view.socket_path) return null;
  const ws = `${loc.protocol === "https:" ? "wss" : "ws"}://${loc.host}${view.socket_path}`;
  return `${view.url}?websocket=${encodeURIComponent(ws)}`;
}

/** Send the clock's time as the view's replay cursor, at most every CURSOR_EVERY_MS and only when it moved. */
export function followClock(viewId: string, clock: ReplayClock, send: (viewId: string, t: number) => void): () => void {
  let last = NaN;
  let timer: ReturnType<typeof setTimeout> | undefined;
  const flush = () => {
    timer = undefined;
    const t = Math.max(0, clock.getState().t);
    if (t === last) return;
    last = t;
    send(viewId, t);
  };
  const off = clock.subscribe(() => {
    if (timer === undefined) timer = setTimeout(flush, CURSOR_EVERY_MS);
  });
  flush();
  return () => {
    off();
    clearTimeout(timer);
  };
}

function putCursor(viewId: string, t: number): void {
  api.PUT("/api/v1/viewer/views/{view_id}/cursor", { params: { path: { view_id: viewId } }, body: { t_s: t } }).catch(() => undefined);
}

export default function Viewer3D({ runId, clock }: { runId: number; clock?: ReplayClock }) {
  const [st, setSt] = useState<ViewerView | null | "loading">("loading");
  useEffect(() => {
    let alive = true;
    openView(runId)
      .catch(() => null)
      .then((s) => alive && setSt(s));
    return () => {
      alive = false;
    };
  }, [runId]);
  const viewId = st && st !== "loading" ? st.view_id : null;
  useEffect(() => {
    if (!clock || !viewId) return;
    return followClock(viewId, clock, putCursor);
  }, [clock, viewId]);
  if (st === "loading") return <div className="state loading">connecting to the 3D viewer…</div>;
  const src = st && st.running ? viewerSrc(st) : null;
  if (!src) {
    return (
      <div className="state empty" data-testid="viewer-off">
        The 3D viewer is not running on this server. Start the platform with the viewer enabled
        (<code>UAVSIM_VISER_PORT</code>) to see the aircraft's pose and path in 3D.
      </div>
    );
  }
  return <iframe className="viewer3d" title="3D view of the aircraft (viser)" src={src} data-testid="viewer-frame" data-view={viewId ?? ""} />;
}
