// A run's stored series, one react-query entry per (run, channel, resolution) so that adding a channel to a
// panel fetches that channel only; the entries asked for in the same tick go out as one request (only the
// channels the panels plot, packed: GET /runs/{id}/timeseries/packed).
import { useQueries } from "@tanstack/react-query";
import { type Series, unpackSeries } from "../lib/series";
import { api, unwrap } from "./client";

type Waiter = { resolve: (s: Series | null) => void; reject: (e: unknown) => void };
const pending = new Map<string, { runId: number; maxPoints: number; channels: Map<string, Waiter[]> }>();

async function flush(key: string): Promise<void> {
  const batch = pending.get(key);
  pending.delete(key);
  if (!batch) return;
  const names = [...batch.channels.keys()];
  try {
    // the packed form: the same values as the JSON form, a fraction of its bytes and encoding time
    const out = unwrap(
      await api.GET("/api/v1/runs/{run_id}/timeseries/packed", {
        params: { path: { run_id: batch.runId }, query: { channels: names.join(","), max_points: batch.maxPoints } },
      }),
    ).channels;
    for (const [name, ws] of batch.channels) {
      const p = out[name];
      const s = p ? unpackSeries(p) : null;
      for (const w of ws) w.resolve(s);
    }
  } catch (e) {
    for (const ws of batch.channels.values()) for (const w of ws) w.reject(e);
  }
}

/** One channel of a run (null when the run has none), batched with the others asked for in the same tick. */
export function loadChannel(runId: number, channel: string, maxPoints: number): Promise<Series | null> {
  const key = `${runId}|${maxPoints}`;
  let batch = pending.get(key);
  if (!batch) {
    batch = { runId, maxPoints, channels: new Map() };
    pending.set(key, batch);
    setTimeout(() => void flush(key), 0);
  }
  const b = batch;
  return new Promise((resolve, reject) => {
    const ws = b.channels.get(channel) ?? [];
    ws.push({ resolve, reject });
    b.channels.set(channel, ws);
  });
}

/** `channels` of each run in `runIds`, decimated to `maxPoints` per channel: series by run id and channel. */
export function useRunSeries(runIds: number[], channels: string[], maxPoints: number, enabled = true) {
  const pairs = runIds.flatMap((r) => channels.map((c) => [r, c] as const));
  const results = useQueries({
    queries: pairs.map(([r, c]) => ({
      queryKey: ["series", r, c, maxPoints],
      queryFn: () => loadChannel(r, c, maxPoints),
      enabled,
      staleTime: 600_000,
    })),
  });
  const byRun: Record<number, Record<string, Series | undefined>> = {};
  pairs.forEach(([r, c], i) => {
    byRun[r] ??= {};
    byRun[r][c] = results[i].data ?? undefined;
  });
  return {
    byRun,
    loading: results.some((q) => q.isLoading),
    error: results.find((q) => q.error)?.error ?? null,
    // changes when any entry arrives: a memo key for the derived plot data
    version: results.map((q) => q.dataUpdatedAt).join(","),
  };
}
