// Workers (docs/user-guide.md "Workers"): every simulation and bench worker that registered, its queue, slots,
// link to a bench, the run it flies and how fresh its heartbeat is.
import { useQuery } from "@tanstack/react-query";
import { Link } from "react-router-dom";
import { api, unwrap } from "../api/client";
import { Empty, ErrorBox, Loading, Section, StatusBadge } from "../components/ui";
import { fmtTime } from "../lib/format";

export default function Workers() {
  const workers = useQuery({
    queryKey: ["workers"],
    queryFn: async () => unwrap(await api.GET("/api/v1/workers")),
    refetchInterval: 3000,
  });
  const alive = workers.data?.filter((w) => w.alive) ?? [];
  const slots = alive.reduce((n, w) => n + w.concurrency, 0);
  return (
    <div className="page">
      <h1>Workers</h1>
      <Section title={`${alive.length} alive, ${slots} run slots`}>
        {workers.isLoading ? (
          <Loading />
        ) : workers.error ? (
          <ErrorBox error={workers.error} retry={() => workers.refetch()} />
        ) : !workers.data?.length ? (
          <Empty>
            No worker has registered. Start one with <code>uavsim worker</code> (or <code>uavsim serve</code> runs a local pool).
          </Empty>
        ) : (
          <div className="scroll-x">
            <table className="table" data-testid="workers-page">
              <thead>
                <tr>
                  <th>name</th>
                  <th>kind</th>
                  <th>queue</th>
                  <th>host · pid</th>
                  <th>slots</th>
                  <th>state</th>
                  <th>current run</th>
                  <th>bench link</th>
                  <th>started</th>
                  <th>heartbeat</th>
                </tr>
              </thead>
              <tbody>
                {workers.data.map((w) => (
                  <tr key={w.id} data-worker={w.name}>
                    <td>{w.name}</td>
                    <td>{w.kind}</td>
                    <td>
                      <code>{w.queue}</code>
                    </td>
                    <td>
                      {w.hostname} · {w.pid}
                    </td>
                    <td data-testid="slots">{w.concurrency}</td>
                    <td>
                      <StatusBadge status={w.alive ? w.status : "offline"} />
                    </td>
                    <td>{w.current_run_id ? <Link to={`/runs/${w.current_run_id}/live`}>run {w.current_run_id}</Link> : "—"}</td>
                    <td>
                      {w.bench
                        ? `${w.bench}: ${w.protocol ?? "?"} ${w.endpoint ?? ""}${w.link_state ? ` (${w.link_state})` : ""}`
                        : "—"}
                    </td>
                    <td>{fmtTime(w.started_at)}</td>
                    <td>{fmtTime(w.last_heartbeat)}</td>
                  </tr>
                ))}
              </tbody>
            </table>
          </div>
        )}
      </Section>
    </div>
  );
}
