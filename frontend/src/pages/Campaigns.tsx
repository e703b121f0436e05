import { keepPreviousData, useQuery } from "@tanstack/react-query";
import { useState } from "react";
import { Link } from "react-router-dom";
import { api, type Schemas, unwrap } from "../api/client";
import { campaignStatusValues } from "../api/schema";
import { useAuth } from "../auth";
import { Empty, ErrorBox, Loading, Progress, Section, StatusBadge } from "../components/ui";
import { fmtTime } from "../lib/format";

const STATUSES = ["", ...campaignStatusValues] as const;
type CStatus = Schemas["CampaignStatus"];
const PAGE = 25;

export default function Campaigns() {
  const { canOperate } = useAuth();
  const [status, setStatus] = useState<string>("");
  const [q, setQ] = useState("");
  const [offset, setOffset] = useState(0);
  const list = useQuery({
    queryKey: ["campaigns", status, q, offset],
    queryFn: async () =>
      unwrap(
        await api.GET("/api/v1/campaigns", {
          params: { query: { status: (status || undefined) as CStatus | undefined, q: q || undefined, offset, limit: PAGE } },
        }),
      ),
    placeholderData: keepPreviousData,
    refetchInterval: 3000,
  });
  return (
    <div className="page">
      <h1>Campaigns</h1>
      <Section
        title="All campaigns"
        actions={
          <>
            <label className="inline">
              status
              <select value={status} onChange={(e) => (setStatus(e.target.value), setOffset(0))}>
                {STATUSES.map((s) => (
                  <option key={s} value={s}>
                    {s || "any"}
                  </option>
                ))}
              </select>
            </label>
            <label className="inline">
              name
              <input type="search" value={q} onChange={(e) => (setQ(e.target.value), setOffset(0))} placeholder="contains…" />
            </label>
            {canOperate && (
              <Link className="button primary" to="/campaigns/new">
                New campaign
              </Link>
            )}
          </>
        }
      >
        {list.isLoading ? (
          <Loading />
        ) : list.error ? (
          <ErrorBox error={list.error} retry={() => list.refetch()} />
        ) : !list.data?.items.length ? (
          <Empty>
            No campaign{status ? ` with status ${status}` : ""}.{" "}
            {canOperate && <Link to="/campaigns/new">Build one</Link>}
          </Empty>
        ) : (
          <>
            <table className="table" data-testid="campaigns">
              <thead>
                <tr>
                  <th>#</th>
                  <th>name</th>
                  <th>status</th>
                  <th>queue</th>
                  <th>runs</th>
                  <th style={{ width: "28%" }}>progress</th>
                  <th>created</th>
                </tr>
              </thead>
              <tbody>
                {list.data.items.map((c) => (
                  <tr key={c.id}>
                    <td>{c.id}</td>
                    <td>
                      <Link to={`/campaigns/${c.id}`}>{c.name}</Link>
                    </td>
                    <td>
                      <StatusBadge status={c.status} />
                    </td>
                    <td>{c.queue}</td>
                    <td>{c.n_runs}</td>
                    <td>
                      <Progress done={c.progress.done} total={c.progress.total} running={c.progress.running} failed={c.progress.failed} cancelled={c.progress.cancelled} />
                    </td>
                    <td>{fmtTime(c.created_at)}</td>
                  </tr>
                ))}
              </tbody>
            </table>
            <Pager offset={offset} total={list.data.total} page={PAGE} onChange={setOffset} />
          </>
        )}
      </Section>
    </div>
  );
}

export function Pager({ offset, total, page, onChange }: { offset: number; total: number; page: number; onChange: (o: number) => void }) {
  if (total <= page) return null;
  return (
    <div className="pager">
      <button type="button" disabled={offset === 0} onClick={() => onChange(Math.max(0, offset - page))}>
        ← previous
      </button>
      <span>
        {offset + 1}–{Math.min(total, offset + page)} of {total}
      </span>
      <button type="button" disabled={offset + page >= total} onClick={() => onChange(offset + page)}>
        next →
      </button>
    </div>
  );
}
