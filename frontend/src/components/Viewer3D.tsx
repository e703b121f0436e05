// The viser 3D view of a run (aircraft pose and path). The backend's viser server listens on the loopback
// interface only; the API relays it at `url` (/api/v1/viewer/3d/) to signed-in users: selecting the run
// below also sets the short-lived, HttpOnly cookie the embedded page and its WebSocket are let in with.
// Degrades to a message when the viewer is not running.
import { useEffect, useState } from "react";
import { getToken } from "../api/client";

interface ViewerStatus {
  running: boolean;
  url?: string | null;
  run_id?: number | null;
}

async function viewerCall(path: string, method = "GET"): Promise<ViewerStatus | null> {
  // `/api/v1/viewer` belongs to backend/viewer; it is optional (the UI works without it).
  const res = await fetch(path, {
    method,
    credentials: "same-origin", // keep the viewer cookie the response sets
    headers: { Authorization: `Bearer ${getToken() ?? ""}` },
  });
  if (!res.ok) return null;
  return (await res.json()) as ViewerStatus;
}

export default function Viewer3D({ runId }: { runId: number }) {
  const [st, setSt] = useState<ViewerStatus | null | "loading">("loading");
  useEffect(() => {
    let alive = true;
    viewerCall(`/api/v1/viewer/runs/${runId}`, "POST")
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
