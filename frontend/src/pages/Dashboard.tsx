import { useQuery } from "@tanstack/react-query";
import { Link } from "react-router-dom";
import { api, unwrap } from "../api/client";
import { useAuth } from "../auth";
import { Empty, ErrorBox, Loading, OutcomeBadge, Progress, Section, StatusBadge } from "../components/ui";
import { fmtTime } from "../lib/format";

export default function Dashboard() {
  const { canOperate } = useAuth();
  const workers = useQuery({ queryKey: ["workers"], queryFn: async () => unwrap(await api.GET("/api/v1/workers")), refetchInterval: 3000 });
  const active = useQuery({
    queryKey: ["campaigns", "active"],
    queryFn: async () => {
      const [running, queued] = await Promise.all([
        api.GET("/api/v1/campaigns", { params: { query: { status: "running", limit: 50 } } }).then(unwrap),
        api.GET("/api/v1/campaigns", { params: { query: { status: "queued", limit: 50 } } }).then(unwrap),
      ]);
      return [...running.items, ...queued.items];
    },
    refetchInterval: 2000,
  });
  const live = useQuery({
    queryKey: ["runs", "running"],
    queryFn: async () => unwrap(await api.GET("/api/v1/runs", { params: { query: { status: "running", limit: 20 } } })),
    refetchInterval: 2000,
  });
  const recent = useQuery({
    queryKey: ["runs", "recent"],
    queryFn: async () => {
      const head = unwrap(await api.GET("/api/v1/runs", { params: { query: { status: "completed", limit: 1 } } }));
      const offset = Math.max(0, head.total - 12);
      const page = unwrap(await api.GET("/api/v1/runs", { params: { query: { status: "completed", offset, limit: 12 } } }));
      return [...page.items].reverse();
    },
    refetchInterval: 4000,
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
            <table className="table" data-testid="workers">
              <thead>
                <tr>
                  <th>name</th>
                  <th>kind</th>
                  <th>bench</th>
                  <th>state</th>
                  <th>current run</th>
                  <th>heartbeat</th>
                </tr>
              </thead>
              <tbody>
                {workers.data.map((w) => (
                  <tr key={w.id}>
                    <td>{w.name}</td>
                    <td>{w.kind}</td>
                    <td>{w.bench ? `${w.bench}${w.link_state ? ` · link ${w.link_state}` : ""}` : "—"}</td>
                    <td>
                      <StatusBadge status={w.alive ? w.status : "offline"} />
                    </td>
                    <td>{w.current_run_id ? <Link to={`/runs/${w.current_run_id}/live`}>run {w.current_run_id}</Link> : "—"}</td>
                    <td>{fmtTime(w.last_heartbeat)}</td>
                  </tr>
                ))}
              </tbody>
            </table>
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
            <ul className="list">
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
      <Section title="Recent outcomes">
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
