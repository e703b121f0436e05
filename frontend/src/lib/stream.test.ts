import { describe, expect, it } from "vitest";
import type { LiveFrame } from "../api/client";
import { backoffDelay, parseMessage, RunStream, type StreamHandlers, type WsLike } from "./stream";

class FakeSocket implements WsLike {
  onopen: ((ev: unknown) => void) | null = null;
  onmessage: ((ev: { data: unknown }) => void) | null = null;
  onclose: ((ev: { code: number; reason: string }) => void) | null = null;
  onerror: ((ev: unknown) => void) | null = null;
  closed = false;
  constructor(public url: string) {}
  close() {
    this.closed = true;
  }
  open() {
    this.onopen?.({});
  }
  send(msg: object) {
    this.onmessage?.({ data: JSON.stringify(msg) });
  }
  drop(code = 1006) {
    this.onclose?.({ code, reason: "" });
  }
}

function setup(more: StreamHandlers = {}) {
  const sockets: FakeSocket[] = [];
  const timers: { fn: () => void; ms: number }[] = [];
  const frames: LiveFrame[] = [];
  const events: string[] = [];
  const states: string[] = [];
  const s = new RunStream(
    () => "ws://x/api/v1/ws/runs/1",
    {
      onFrames: (f) => frames.push(...f),
      onEvent: (e) => events.push(`${e.kind}:${e.name}`),
      onState: (st) => states.push(st),
      ...more,
    },
    {
      makeSocket: (u) => {
        const ws = new FakeSocket(u);
        sockets.push(ws);
        return ws;
      },
      setTimer: (fn, ms) => timers.push({ fn, ms }),
      clearTimer: () => {},
    },
  );
  return { s, sockets, timers, frames, events, states };
}

const frame = (t: number) => ({ type: "frame", t_s: t, roll_rad: t / 10 });

describe("reconnecting live stream", () => {
  it("reads only the stream's messages", () => {
    expect(parseMessage('{"type": "frame", "t_s": 1}')?.type).toBe("frame");
    expect(parseMessage({ type: "end", status: "completed" })?.type).toBe("end");
    expect(parseMessage('{"type": "keepalive"}')).toBeNull();
    expect(parseMessage("not json")).toBeNull();
    expect(parseMessage(42)).toBeNull();
  });
  it("backs off exponentially with a cap", () => {
    expect(backoffDelay(0)).toBe(500);
    expect(backoffDelay(3)).toBe(4000);
    expect(backoffDelay(20)).toBe(10_000);
  });
  it("reconnects after a drop and resumes without repeating frames or events", () => {
    const { s, sockets, timers, frames, events, states } = setup();
    s.start();
    sockets[0].open();
    sockets[0].send({ type: "hello" });
    sockets[0].send(frame(1));
    sockets[0].send({ type: "event", t_s: 1.5, kind: "fault_onset", name: "imu.bias" });
    sockets[0].send(frame(2));
    s.flush();
    expect(frames.map((f) => f.t_s)).toEqual([1, 2]);
    sockets[0].drop();
    expect(s.state).toBe("reconnecting");
    expect(timers).toHaveLength(1);
    expect(timers[0].ms).toBe(500);
    timers[0].fn();
    expect(sockets).toHaveLength(2);
    sockets[1].open();
    // the late joiner gets the recent past again, then new frames
    sockets[1].send(frame(1));
    sockets[1].send({ type: "event", t_s: 1.5, kind: "fault_onset", name: "imu.bias" });
    sockets[1].send(frame(2));
    sockets[1].send(frame(3));
    s.flush();
    expect(frames.map((f) => f.t_s)).toEqual([1, 2, 3]);
    expect(events).toEqual(["fault_onset:imu.bias"]);
    expect(states).toContain("open");
    expect(s.reconnects).toBe(1);
  });
  it("stops at the end of the run and on a refusal", () => {
    const a = setup();
    a.s.start();
    a.sockets[0].open();
    a.sockets[0].send({ type: "end", status: "completed" });
    a.sockets[0].drop(1000);
    expect(a.s.state).toBe("ended");
    expect(a.timers).toHaveLength(0);
    const b = setup();
    b.s.start();
    b.sockets[0].drop(1008);
    expect(b.s.state).toBe("error");
    expect(b.timers).toHaveLength(0);
  });
  it("a retried run (new start) restarts the time base", () => {
    let restarted = 0;
    const { s, sockets, frames } = setup({ onRestart: () => restarted++ });
    s.start();
    sockets[0].open();
    sockets[0].send({ type: "start", sent_at: 100 });
    sockets[0].send(frame(5));
    sockets[0].send({ type: "start", sent_at: 100 }); // replayed after a reconnect: not a restart
    sockets[0].send(frame(5));
    sockets[0].send({ type: "start", sent_at: 200 });
    sockets[0].send(frame(1));
    s.flush();
    expect(restarted).toBe(1);
    expect(frames.map((f) => f.t_s)).toEqual([5, 1]);
  });
});
