import { keepPreviousData, useMutation, useQuery, useQueryClient } from "@tanstack/react-query";
import { useState } from "react";
import { Link, useNavigate, useParams } from "react-router-dom";
import { api, errorMessage, unwrap } from "../api/client";
import { aircraftText } from "../lib/flights";
import { exportFormatValues } from "../api/schema";
import { useCampaign } from "../api/queries";
import { useAuth } from "../auth";
import { DatasetLinks, ExportLinks, ReportLinks } from "../components/Downloads";
import RunTable from "../components/RunTable";
import { Empty, ErrorBox, Loading, OutcomeBadge, Progress, Section, StatusBadge } from "../components/ui";
import { fmtTime } from "../lib/format";
import { Pager } from "./Campaigns";

const FORMATS = exportFormatValues;
const PAGE = 50;

export default function CampaignDetail() {
  const id = Number(useParams().id);
  const nav = useNavigate();
  const qc = useQueryClient();
  const { canOperate } = useAuth();
  const [offset, setOffset] = useState(0);
  const [msg, setMsg] = useState<string | null>(null);
  const campaign = useCampaign(id, 2000);
  const runs = useQuery({
    queryKey: ["runs", "campaign", id, offset],
    queryFn: async () => unwrap(await api.GET("/api/v1/runs", { params: { query: { campaign_id: id, offset, limit: PAGE } } })),
    refetchInterval: campaign.data?.ended ? false : 2000,
    placeholderData: keepPreviousData,
  });
  const act = useMutation({
    mutationFn: async (what: "start" | "cancel" | "clone" | "delete") => {
      const path = { params: { path: { campaign_id: id } } };
      if (what === "start") return unwrap(await api.POST("/api/v1/campaigns/{campaign_id}/start", path));
      if (what === "cancel")
        return unwrap(await api.POST("/api/v1/campaigns/{campaign_id}/cancel", { ...path, body: { reason: "cancelled from the UI" } }));
      if (what === "clone") {
        const c = unwrap(await api.POST("/api/v1/campaigns/{campaign_id}/clone", path));
        nav(`/campaigns/${c.id}`);
        return c;
      }
      const res = await api.DELETE("/api/v1/campaigns/{campaign_id}", path);
      if (!res.response.ok) unwrap(res);
      nav("/campaigns");
      return null;
    },
    onSuccess: () => {
      setMsg(null);
      qc.invalidateQueries({ queryKey: ["campaign", id] });
      qc.invalidateQueries({ queryKey: ["runs"] });
    },
    onError: (e) => setMsg(errorMessage(e)),
  });

  if (campaign.isLoading) return <Loading what="loading campaign" />;
  if (campaign.error) return <ErrorBox error={campaign.error} retry={() => campaign.refetch()} />;
  const c = campaign.data!;
  const p = c.progress;
  const spec = c.spec as Record<string, unknown>;
  const active = c.status === "running" || c.status === "queued";
  return (
    <div className="page">
      <div className="titlebar">
        <h1>
          Campaign #{c.id} · {c.name} <StatusBadge status={c.status} />
        </h1>
        <div className="actions">
          {canOperate && c.status === "draft" && (
            <button type="button" className="primary" onClick={() => act.mutate("start")} disabled={act.isPending}>
              Start
            </button>
          )}
          {canOperate && active && (
            <button type="button" className="danger" onClick={() => {
                if (confirm(`Cancel campaign #${c.id}? Runs in flight stop; finished runs are kept.`)) act.mutate("cancel");
              }} disabled={act.isPending}>
              Cancel
            </button>
          )}
          {canOperate && (
            <button type="button" onClick={() => act.mutate("clone")} disabled={act.isPending}>
              Clone
            </button>
          )}
          {canOperate && (
            <Link className="button" to={`/campaigns/new?from=${c.id}`}>
              Edit a copy
            </Link>
          )}
          <Link className="button" to={`/campaigns/${c.id}/report`}>
            Report
          </Link>
          {canOperate && !active && (
            <button
              type="button"
              className="danger"
              onClick={() => {
                if (confirm(`Delete campaign #${c.id} and its runs?`)) act.mutate("delete");
              }}
              disabled={act.isPending}
            >
              Delete
            </button>
          )}
        </div>
      </div>
      {msg && <ErrorBox error={msg} />}
      <div className="grid2">
        <Section title="Progress">
          <Progress done={p.done} total={p.total} running={p.running} failed={p.failed} cancelled={p.cancelled} />
          <dl className="kv">
            <dt>runs</dt>
            <dd>
              {p.total} · {p.pending} pending · {p.queued} queued · {p.running} running · {p.completed} completed · {p.failed} failed · {p.cancelled} cancelled
            </dd>
            <dt>outcomes</dt>
            <dd>
              {Object.keys(p.outcomes ?? {}).length
                ? Object.entries(p.outcomes).map(([o, n]) => (
                    <span key={o} className="count">
                      <OutcomeBadge outcome={o} /> {n}
                    </span>
                  ))
                : "—"}
            </dd>
            <dt>queue</dt>
            <dd>{c.queue}</dd>
            <dt>created</dt>
            <dd>{fmtTime(c.created_at)}</dd>
            <dt>started</dt>
            <dd>{fmtTime(c.started_at)}</dd>
            <dt>finished</dt>
            <dd>{fmtTime(c.finished_at)}</dd>
            {c.cancel_reason && (
              <>
                <dt>cancelled</dt>
                <dd>{c.cancel_reason}</dd>
              </>
            )}
            {c.cloned_from_id && (
              <>
                <dt>cloned from</dt>
                <dd>
                  <Link to={`/campaigns/${c.cloned_from_id}`}>#{c.cloned_from_id}</Link>
                </dd>
              </>
            )}
          </dl>
        </Section>
        <Section title="Spec">
          <dl className="kv">
            <dt>mission</dt>
            <dd>{typeof spec.mission === "string" ? spec.mission : "custom"}</dd>
            <dt>aircraft</dt>
            <dd data-testid="campaign-aircraft">{aircraftText(spec)}</dd>
            <dt>phases</dt>
            <dd>{(spec.phases as string[]).join(", ")}</dd>
            <dt>faults</dt>
            <dd>{(spec.faults as { id?: string; random_of?: string[] }[]).map((f) => f.id ?? `random of ${f.random_of?.join("/")}`).join(", ") || "—"}</dd>
            <dt>seed · reps</dt>
            <dd>
              {String(spec.seed)} · {String(spec.repetitions)}
            </dd>
            <dt>baselines</dt>
            <dd>{spec.baselines ? "yes" : "no"}</dd>
          </dl>
          <details>
            <summary>full spec (JSON)</summary>
            <pre className="code">{JSON.stringify(spec, null, 2)}</pre>
          </details>
          <div className="exports">
            export all runs:{" "}
            <ExportLinks path={`/api/v1/campaigns/${c.id}/export`} name={`campaign_${c.id}`} formats={FORMATS} />
            <DatasetLinks campaignId={c.id} ready={c.progress.completed > 0} />
          </div>
          <div className="exports" data-testid="reports">
            campaign report (document): <ReportLinks path={`/api/v1/campaigns/${c.id}/report`} ready={c.progress.completed > 0} />
          </div>
        </Section>
      </div>
      <Section title="Runs">
        {runs.isLoading ? (
          <Loading />
        ) : runs.error ? (
          <ErrorBox error={runs.error} />
        ) : !runs.data?.items.length ? (
          <Empty>{c.status === "draft" ? "Not started: runs are planned when the campaign starts." : "No runs."}</Empty>
        ) : (
          <>
            <RunTable runs={runs.data.items} />
            <Pager offset={offset} total={runs.data.total} page={PAGE} onChange={setOffset} />
          </>
        )}
      </Section>
    </div>
  );
}
