// The dashboard: each worker pool with its slots (busy with which run, or free) and every run in flight; the
// campaigns running and queued; the most recent outcomes. All of it polls, so it follows the platform live
// (docs/user-guide.md "Dashboard").
import { useQuery } from "@tanstack/react-query";
import { Link } from "react-router-dom";
import { type Run, type Worker, api, unwrap } from "../api/client";
import { useAuth } from "../auth";
import { Empty, ErrorBox, Loading, OutcomeBadge, Progress, Section, StatusBadge } from "../components/ui";
import { fmtTime } from "../lib/format";

export const POLL_MS = { workers: 3000, campaigns: 2000, flying: 2000, recent: 3000 };
const MAX_FLYING = 200;

/** A worker's slots: its runs in flight first (one slot each), then the free ones; a run reported by the worker
 * but not (yet) in the list still takes a slot. */
export function poolSlots(w: Worker, flying: Run[]): (Run | number | null)[] {
  const mine: (Run | number)[] = flying.filter((r) => r.worker_name === w.name);
  if (w.current_run_id && !mine.some((r) => typeof r !== "number" && r.id === w.current_run_id)) mine.push(w.current_run_id);
  if (!w.alive) return mine;
  const free = Math.max(0, w.concurrency - mine.length);
  return [...mine, ...Array<null>(free).fill(null)];
}

export function WorkerPools({ workers, flying }: { workers: Worker[]; flying: Run[] }) {
  return (
    <table className="table" data-testid="workers">
      <thead>
        <tr>
          <th>name</th>
          <th>kind</th>
          <th>state</th>
          <th>slots (busy / total)</th>
          <th>heartbeat</th>
        </tr>
      </thead>
      <tbody>
        {workers.map((w) => {
          const slots = poolSlots(w, flying);
          const busy = slots.filter((x) => x !== null).length;
          return (
            <tr key={w.id} data-worker={w.name}>
              <td>{w.name}</td>
              <td>
                {w.kind}
                {w.bench ? ` · ${w.bench}${w.link_state ? ` · link ${w.link_state}` : ""}` : ""}
              </td>
              <td>
                <StatusBadge status={w.alive ? w.status : "offline"} />
              </td>
              <td>
                <span className="muted" data-testid="slot-count">
                  {busy} / {w.concurrency}
                </span>
                <ul className="slots" aria-label={`slots of ${w.name}`}>
                  {slots.map((r, i) =>
                    r === null ? (
                      <li key={`free-${i}`} className="slot free" data-slot="free">
                        free
                      </li>
                    ) : (
                      <li key={typeof r === "number" ? r : r.id} className="slot busy" data-slot="busy">
                        <Link to={`/runs/${typeof r === "number" ? r : r.id}/live`}>
                          ▶ {typeof r === "number" ? `run ${r}` : r.key}
                        </Link>
                      </li>
                    ),
                  )}
                </ul>
              </td>
              <td>{fmtTime(w.last_heartbeat)}</td>
            </tr>
          );
        })}
      </tbody>
    </table>
  );
}

export default function Dashboard() {
  const { canOperate } = useAuth();
  const workers = useQuery({ queryKey: ["workers"], queryFn: async () => unwrap(await api.GET("/api/v1/workers")), refetchInterval: POLL_MS.workers });
  const active = useQuery({
    queryKey: ["campaigns", "active"],
    queryFn: async () => {
      const [running, queued] = await Promise.all([
        api.GET("/api/v1/campaigns", { params: { query: { status: "running", limit: 50 } } }).then(unwrap),
        api.GET("/api/v1/campaigns", { params: { query: { status: "queued", limit: 50 } } }).then(unwrap),
      ]);
      return [...running.items, ...queued.items];
    },
    refetchInterval: POLL_MS.campaigns,
  });
  const live = useQuery({
    queryKey: ["runs", "running"],
    queryFn: async () => unwrap(await api.GET("/api/v1/runs", { params: { query: { status: "running", limit: MAX_FLYING } } })),
    refetchInterval: POLL_MS.flying,
  });
  const recent = useQuery({
    queryKey: ["runs", "recent"],
    queryFn: async () =>
      unwrap(await api.GET("/api/v1/runs", { params: { query: { status: "completed", sort: "id", order: "desc", limit: 12 } } })).items,
    refetchInterval: POLL_MS.recent,
  });

  return (
    <div className="page">
      <h1>Dashboard</h1>
      <div className="grid2">
        <Section title="Workers">
          {workers.isLoading ? (
            <Loading />
          ) : workers.error ? (
            <ErrorBox error={workers.error} retry={() => workers.refetch()} />
          ) : !workers.data?.length ? (
            <Empty>No worker has registered. Start one with <code>uavsim worker</code> (or <code>uavsim serve</code> runs a local pool).</Empty>
          ) : (
            <WorkerPools workers={workers.data} flying={live.data?.items ?? []} />
          )}
        </Section>
        <Section title="Flying now">
          {live.isLoading ? (
            <Loading />
          ) : live.error ? (
            <ErrorBox error={live.error} />
          ) : !live.data?.items.length ? (
            <Empty>No run is flying.</Empty>
          ) : (
            <ul className="list" data-testid="flying">
              {live.data.items.map((r) => (
                <li key={r.id}>
                  <Link to={`/runs/${r.id}/live`} className="button">
                    ▶ watch run {r.id}
                  </Link>{" "}
                  {r.key} <span className="muted">on {r.worker_name ?? "?"}</span>
                </li>
              ))}
            </ul>
          )}
        </Section>
      </div>
      <Section
        title="Campaigns running and queued"
        actions={
          canOperate && (
            <Link className="button primary" to="/campaigns/new">
              New campaign
            </Link>
          )
        }
      >
        {active.isLoading ? (
          <Loading />
        ) : active.error ? (
          <ErrorBox error={active.error} />
        ) : !active.data?.length ? (
          <Empty>
            Nothing queued. <Link to="/campaigns">All campaigns</Link>
          </Empty>
        ) : (
          <table className="table" data-testid="active-campaigns">
            <thead>
              <tr>
                <th>campaign</th>
                <th>status</th>
                <th>queue</th>
                <th style={{ width: "40%" }}>progress</th>
                <th>outcomes</th>
              </tr>
            </thead>
            <tbody>
              {active.data.map((c) => (
                <tr key={c.id}>
                  <td>
                    <Link to={`/campaigns/${c.id}`}>
                      #{c.id} {c.name}
                    </Link>
                  </td>
                  <td>
                    <StatusBadge status={c.status} />
                  </td>
                  <td>{c.queue}</td>
                  <td>
                    <Progress done={c.progress.done} total={c.progress.total} running={c.progress.running} failed={c.progress.failed} cancelled={c.progress.cancelled} />
                  </td>
                  <td>
                    {Object.entries(c.progress.outcomes ?? {}).map(([o, n]) => (
                      <span key={o} className="count">
                        <OutcomeBadge outcome={o} /> {n}
                      </span>
                    ))}
                  </td>
                </tr>
              ))}
            </tbody>
          </table>
        )}
      </Section>
      <Section title="Recent outcomes" actions={<span className="muted">live · updated {recent.dataUpdatedAt ? new Date(recent.dataUpdatedAt).toLocaleTimeString() : "—"}</span>}>
        {recent.isLoading ? (
          <Loading />
        ) : recent.error ? (
          <ErrorBox error={recent.error} />
        ) : !recent.data?.length ? (
          <Empty>No run has finished yet.</Empty>
        ) : (
          <table className="table" data-testid="recent-runs">
            <thead>
              <tr>
                <th>run</th>
                <th>campaign</th>
                <th>fault</th>
                <th>phase</th>
                <th>outcome</th>
                <th>finished</th>
              </tr>
            </thead>
            <tbody>
              {recent.data.map((r) => (
                <tr key={r.id}>
                  <td>
                    <Link to={`/runs/${r.id}`}>{r.key}</Link>
                  </td>
                  <td>
                    <Link to={`/campaigns/${r.campaign_id}`}>#{r.campaign_id}</Link>
                  </td>
                  <td>{r.fault_id ?? "baseline"}</td>
                  <td>{r.phase ?? "—"}</td>
                  <td>
                    <OutcomeBadge outcome={r.outcome} />
                  </td>
                  <td>{fmtTime(r.finished_at)}</td>
                </tr>
              ))}
            </tbody>
          </table>
        )}
      </Section>
    </div>
  );
}
