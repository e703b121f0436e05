// The viser 3D view of a run (aircraft pose and path). The backend's viser server listens on the loopback
// interface only; the API relays it at `url` (/api/v1/viewer/3d/) to signed-in users: selecting the run
// below also sets the short-lived, HttpOnly cookie the embedded page and its WebSocket are let in with.
// Degrades to a message when the viewer is not running.
import { useEffect, useState } from "react";
import { type ViewerStatus, api } from "../api/client";

// `/api/v1/viewer` belongs to backend/viewer; it is optional (the UI works without it).
async function showRun(runId: number): Promise<ViewerStatus | null> {
  const res = await api.POST("/api/v1/viewer/runs/{run_id}", { params: { path: { run_id: runId } } });
  return res.data ?? null;
}

export default function Viewer3D({ runId }: { runId: number }) {
  const [st, setSt] = useState<ViewerStatus | null | "loading">("loading");
  useEffect(() => {
    let alive = true;
    showRun(runId)
      .catch(() => null)
      .then((s) => alive && setSt(s));
    return () => {
      alive = false;
    };
  }, [runId]);
  if (st === "loading") return <div className="state loading">connecting to the 3D viewer…</div>;
  if (!st || !st.running || !st.url) {
    return (
      <div className="state empty" data-testid="viewer-off">
        The 3D viewer is not running on this server. Start the platform with the viewer enabled
        (<code>UAVSIM_VISER_PORT</code>) to see the aircraft's pose and path in 3D.
      </div>
    );
  }
  return <iframe className="viewer3d" title="3D view of the aircraft (viser)" src={st.url} data-testid="viewer-frame" />;
}
