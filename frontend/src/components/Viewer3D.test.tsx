import { describe, expect, it, vi } from "vitest";
import { ReplayClock, seek } from "../lib/replay";
import { followClock, viewerSrc } from "./Viewer3D";

describe("Viewer3D", () => {
  it("embeds viser with this view's own WebSocket, absolute and same origin", () => {
    const view = { running: true, url: "/api/v1/viewer/3d/", view_id: "v".repeat(24), socket_path: `/api/v1/viewer/3d?view=${"v".repeat(24)}` };
    const src = viewerSrc(view, { protocol: "https:", host: "uav.example:8443" });
    expect(src).toBe(`/api/v1/viewer/3d/?websocket=${encodeURIComponent(`wss://uav.example:8443/api/v1/viewer/3d?view=${"v".repeat(24)}`)}`);
    expect(new URL(src ?? "", "http://x").searchParams.get("websocket")).toBe(`wss://uav.example:8443${view.socket_path}`);
    expect(viewerSrc({ running: false })).toBeNull();
  });

  it("sends the replay cursor, throttled, only when it moved", () => {
    vi.useFakeTimers();
    const clock = new ReplayClock(0, 100);
    const sent: [string, number][] = [];
    const off = followClock("view-1", clock, (v, t) => sent.push([v, t]));
    expect(sent).toEqual([["view-1", 0]]); // where it starts
    for (const t of [1, 2, 3, 42.5]) clock.apply((c) => seek(c, t));
    expect(sent).toHaveLength(1); // not once per scrub event
    vi.advanceTimersByTime(250);
    expect(sent).toEqual([["view-1", 0], ["view-1", 42.5]]);
    clock.apply((c) => seek(c, 42.5)); // no move: nothing sent
    vi.advanceTimersByTime(250);
    expect(sent).toHaveLength(2);
    off();
    clock.apply((c) => seek(c, 7));
    vi.advanceTimersByTime(250);
    expect(sent).toHaveLength(2); // stopped with the view
    vi.useRealTimers();
  });
});
