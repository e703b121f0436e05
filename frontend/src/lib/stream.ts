// The live stream of a run over WebSocket, reconnecting and resuming (tested in stream.test.ts).
//
// The backend sends `hello`, `start`, `frame`, `event`, `end` messages (their types are the API's
// `LiveViewerMessage`); a (re)joining viewer first gets the recent past again, so frames at or before the last
// time seen are dropped and events are de-duplicated.
import type { LiveEvent, LiveFrame, LiveMessage } from "../api/client";

const MESSAGE_TYPES: ReadonlySet<string> = new Set<LiveMessage["type"]>(["hello", "start", "frame", "event", "end"]);

/** A message of the stream (`LiveViewerMessage` of the API), or null for anything else. */
export function parseMessage(raw: unknown): LiveMessage | null {
  let value: unknown = raw;
  if (typeof raw === "string") {
    try {
      value = JSON.parse(raw);
    } catch {
      return null;
    }
  }
  return isMessage(value) ? value : null;
}

function isMessage(v: unknown): v is LiveMessage {
  return typeof v === "object" && v !== null && "type" in v && typeof v.type === "string" && MESSAGE_TYPES.has(v.type);
}

export type StreamState = "connecting" | "open" | "reconnecting" | "ended" | "error" | "closed";

export interface StreamHandlers {
  onFrames?: (frames: LiveFrame[]) => void;
  onEvent?: (e: LiveEvent) => void;
  onRestart?: () => void;
  onState?: (s: StreamState, detail?: string) => void;
  onEnd?: (status: string) => void;
}

export interface WsLike {
  onopen: ((ev: unknown) => void) | null;
  onmessage: ((ev: { data: unknown }) => void) | null;
  onclose: ((ev: { code: number; reason: string }) => void) | null;
  onerror: ((ev: unknown) => void) | null;
  close(): void;
}

/** The browser's WebSocket behind the small interface the stream needs (tests give a fake one). */
export function browserSocket(url: string): WsLike {
  const ws = new WebSocket(url);
  const like: WsLike = { onopen: null, onmessage: null, onclose: null, onerror: null, close: () => ws.close() };
  ws.onopen = (ev) => like.onopen?.(ev);
  ws.onmessage = (ev) => like.onmessage?.({ data: ev.data });
  ws.onclose = (ev) => like.onclose?.({ code: ev.code, reason: ev.reason });
  ws.onerror = (ev) => like.onerror?.(ev);
  return like;
}

export interface StreamOptions {
  makeSocket?: (url: string) => WsLike;
  baseDelayMs?: number;
  maxDelayMs?: number;
  setTimer?: (fn: () => void, ms: number) => unknown;
  clearTimer?: (h: unknown) => void;
}

/** Reconnect delay after `attempt` consecutive failures: exponential, capped. */
export function backoffDelay(attempt: number, base = 500, max = 10_000): number {
  return Math.min(max, base * 2 ** Math.max(0, attempt));
}

export class RunStream {
  state: StreamState = "closed";
  lastT = -Infinity;
  reconnects = 0;
  private attempt = 0;
  private ws: WsLike | null = null;
  private timer: unknown = null;
  private stopped = false;
  private seenEvents = new Set<string>();
  private pending: LiveFrame[] = [];
  private startId = "";
  private flushScheduled = false;
  private readonly url: () => string;
  private readonly h: StreamHandlers;
  private readonly o: Required<StreamOptions>;

  constructor(url: () => string, handlers: StreamHandlers, opts: StreamOptions = {}) {
    this.url = url;
    this.h = handlers;
    this.o = {
      makeSocket: opts.makeSocket ?? browserSocket,
      baseDelayMs: opts.baseDelayMs ?? 500,
      maxDelayMs: opts.maxDelayMs ?? 10_000,
      setTimer: opts.setTimer ?? ((fn, ms) => setTimeout(fn, ms)),
      clearTimer: opts.clearTimer ?? ((t) => clearTimeout(t as ReturnType<typeof setTimeout>)),
    };
  }

  start(): void {
    this.stopped = false;
    this.connect();
  }

  stop(): void {
    this.stopped = true;
    if (this.timer !== null) this.o.clearTimer(this.timer);
    this.timer = null;
    const ws = this.ws;
    this.ws = null;
    ws?.close();
    this.setState("closed");
  }

  private setState(s: StreamState, detail?: string): void {
    this.state = s;
    this.h.onState?.(s, detail);
  }

  private connect(): void {
    this.setState(this.reconnects > 0 ? "reconnecting" : "connecting");
    const ws = this.o.makeSocket(this.url());
    this.ws = ws;
    ws.onopen = () => {
      if (this.ws !== ws) return;
      this.attempt = 0;
      this.setState("open");
    };
    ws.onmessage = (ev) => {
      if (this.ws !== ws) return;
      this.handle(ev.data);
    };
    ws.onerror = () => {
      /* onclose follows */
    };
    ws.onclose = (ev) => {
      if (this.ws !== ws) return;
      this.ws = null;
      if (this.stopped || this.state === "ended") return;
      if (ev.code === 1008) {
        this.setState("error", ev.reason || "refused by the server");
        return;
      }
      this.reconnects += 1;
      const delay = backoffDelay(this.attempt, this.o.baseDelayMs, this.o.maxDelayMs);
      this.attempt += 1;
      this.setState("reconnecting", `retrying in ${Math.round(delay / 100) / 10} s`);
      this.timer = this.o.setTimer(() => {
        this.timer = null;
        if (!this.stopped) this.connect();
      }, delay);
    };
  }

  /** Handle one raw message (public for tests). */
  handle(raw: unknown): void {
    const msg = parseMessage(raw);
    if (msg === null) return;
    switch (msg.type) {
      case "start": {
        // A new attempt of the run (retried on another worker): its time starts again. The same `start`
        // replayed in the recent past after a reconnect (same sent_at) is not a restart.
        const id = String(msg.sent_at ?? "");
        const again = id !== "" && id === this.startId;
        this.startId = id;
        if (!again && this.lastT > -Infinity) {
          this.flush();
          this.lastT = -Infinity;
          this.seenEvents.clear();
          this.h.onRestart?.();
        }
        break;
      }
      case "frame": {
        if (typeof msg.t_s !== "number" || msg.t_s <= this.lastT) return;
        this.lastT = msg.t_s;
        this.pending.push(msg);
        this.scheduleFlush();
        break;
      }
      case "event": {
        const key = `${msg.kind}|${msg.name}|${msg.t_s}`;
        if (this.seenEvents.has(key)) return;
        this.seenEvents.add(key);
        this.h.onEvent?.(msg);
        break;
      }
      case "end":
        this.flush();
        this.setState("ended", String(msg.status ?? ""));
        this.h.onEnd?.(String(msg.status ?? "ended"));
        this.ws?.close();
        break;
      default:
        break;
    }
  }

  // Frames arriving in a burst (the backlog) are delivered together, once per animation frame.
  private scheduleFlush(): void {
    if (this.flushScheduled) return;
    this.flushScheduled = true;
    const raf = typeof requestAnimationFrame === "function" ? requestAnimationFrame : (fn: () => void) => setTimeout(fn, 16);
    raf(() => this.flush());
  }

  flush(): void {
    this.flushScheduled = false;
    if (!this.pending.length) return;
    const batch = this.pending;
    this.pending = [];
    this.h.onFrames?.(batch);
  }
}
