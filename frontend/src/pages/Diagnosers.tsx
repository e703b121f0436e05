// Diagnosers (docs/user-guide.md "Diagnosers"): the built-in one and those trained on the platform's campaigns;
// train from finished campaigns, evaluate on another, make one the default new runs are analysed with, download.
import { useMutation, useQuery, useQueryClient } from "@tanstack/react-query";
import { useState } from "react";
import { Link } from "react-router-dom";
import { api, download, type Schemas, unwrap } from "../api/client";
import { useAuth } from "../auth";
import { Empty, ErrorBox, Loading, Section, StatusBadge } from "../components/ui";
import { fmt, fmtTime } from "../lib/format";

export type Diagnoser = Schemas["DiagnoserOut"];
type Campaign = Schemas["CampaignOut"];

function pct(v: unknown): string {
  return typeof v === "number" ? `${fmt(100 * v, 1)} %` : "–";
}

/** A job's progress as a bar (0..1). */
export function Fraction({ value, label }: { value: number; label: string }) {
  const p = Math.round(100 * Math.min(1, Math.max(0, value)));
  return (
    <div className="progress" role="progressbar" aria-valuemin={0} aria-valuemax={100} aria-valuenow={p} aria-label={label}>
      <div className="bar running" style={{ width: `${p}%` }} />
      <span className="label">{p} %</span>
    </div>
  );
}

/** The latest figures of a diagnoser: its evaluations, one line per campaign. */
export function Evaluations({ d }: { d: Diagnoser }) {
  const rows = Object.entries(d.evaluations);
  if (!rows.length) return <span className="muted">not evaluated</span>;
  return (
    <table className="table compact" data-testid={`evaluations-${d.id}`}>
      <thead>
        <tr>
          <th>campaign</th>
          <th>mode</th>
          <th>component</th>
          <th>channel</th>
          <th>delay p50</th>
          <th>false alarms</th>
        </tr>
      </thead>
      <tbody>
        {rows.map(([cid, m]) => {
          const delay = (m.detection_delay_s as { p50?: number | null } | undefined)?.p50;
          return (
            <tr key={cid}>
              <td>
                <Link to={`/campaigns/${cid}`}>#{cid}</Link>
              </td>
              <td>{pct(m.mode_accuracy)}</td>
              <td>{pct(m.component_accuracy)}</td>
              <td>{pct(m.channel_accuracy)}</td>
              <td>{typeof delay === "number" ? `${fmt(delay, 2)} s` : "–"}</td>
              <td>
                {String(m.false_alarms ?? "–")} in {fmt(m.fault_free_hours as number | undefined, 2)} h
              </td>
            </tr>
          );
        })}
      </tbody>
    </table>
  );
}

export interface TableProps {
  items: Diagnoser[];
  campaigns: Campaign[];
  canOperate: boolean;
  onEvaluate: (id: number, campaignId: number) => void;
  onDefault: (id: number) => void;
  onDownload: (d: Diagnoser) => void;
  onDelete: (id: number) => void;
}

function EvaluateControl({ d, campaigns, onEvaluate }: { d: Diagnoser; campaigns: Campaign[]; onEvaluate: TableProps["onEvaluate"] }) {
  const [cid, setCid] = useState<number>(0);
  const busy = d.evaluation?.status === "pending" || d.evaluation?.status === "running";
  return (
    <span className="inline">
      <select aria-label={`campaign to evaluate ${d.name} on`} value={cid} onChange={(e) => setCid(Number(e.target.value))}>
        <option value={0}>campaign…</option>
        {campaigns.map((c) => (
          <option key={c.id} value={c.id}>
            #{c.id} {c.name}
          </option>
        ))}
      </select>
      <button type="button" disabled={!cid || busy} onClick={() => onEvaluate(d.id, cid)}>
        Evaluate
      </button>
    </span>
  );
}

/** The diagnosers with their state, figures and actions. */
export function DiagnoserTable({ items, campaigns, canOperate, onEvaluate, onDefault, onDownload, onDelete }: TableProps) {
  return (
    <table className="table" data-testid="diagnosers">
      <thead>
        <tr>
          <th>#</th>
          <th>name</th>
          <th>status</th>
          <th>trained on</th>
          <th>figures</th>
          <th>created</th>
          <th>actions</th>
        </tr>
      </thead>
      <tbody>
        {items.map((d) => {
          const ready = d.status === "ready";
          return (
            <tr key={d.id} data-testid={`diagnoser-${d.id}`}>
              <td>{d.id}</td>
              <td>
                {d.name} {d.builtin && <span className="badge">built-in</span>}{" "}
                {d.is_default && (
                  <span className="badge" style={{ background: "#2e7d32", color: "#fff" }} data-testid="default">
                    default
                  </span>
                )}
              </td>
              <td>
                <StatusBadge status={d.status} />
                {(d.status === "pending" || d.status === "training") && (
                  <>
                    <Fraction value={d.progress} label={`training ${d.name}`} />
                    <div className="muted">{d.stage}</div>
                  </>
                )}
                {d.error && <div className="state error">{d.error}</div>}
              </td>
              <td>
                {d.builtin
                  ? "examples/diagnosis-train.yaml"
                  : d.campaign_ids.length
                    ? d.campaign_ids.map((c) => (
                        <Link key={c} to={`/campaigns/${c}`}>
                          #{c}{" "}
                        </Link>
                      ))
                    : "uploaded file"}
              </td>
              <td>
                <Evaluations d={d} />
                {d.evaluation && d.evaluation.status !== "done" && (
                  <div>
                    evaluation on #{d.evaluation.campaign_id}: <StatusBadge status={d.evaluation.status} />
                    {d.evaluation.status !== "failed" ? (
                      <Fraction value={d.evaluation.progress} label={`evaluating ${d.name}`} />
                    ) : (
                      <div className="state error">{d.evaluation.error}</div>
                    )}
                  </div>
                )}
              </td>
              <td>{fmtTime(d.created_at)}</td>
              <td>
                {ready && (
                  <button type="button" onClick={() => onDownload(d)}>
                    Download
                  </button>
                )}
                {canOperate && ready && !d.is_default && (
                  <button type="button" onClick={() => onDefault(d.id)}>
                    Make default
                  </button>
                )}
                {canOperate && ready && !d.builtin && <EvaluateControl d={d} campaigns={campaigns} onEvaluate={onEvaluate} />}
                {canOperate && !d.builtin && !d.is_default && (
                  <button type="button" onClick={() => onDelete(d.id)}>
                    Delete
                  </button>
                )}
              </td>
            </tr>
          );
        })}
      </tbody>
    </table>
  );
}

/** Name a new diagnoser and choose the finished campaigns it learns from. */
export function TrainForm({ campaigns, onTrain, busy }: { campaigns: Campaign[]; onTrain: (name: string, ids: number[]) => void; busy: boolean }) {
  const [name, setName] = useState("");
  const [chosen, setChosen] = useState<number[]>([]);
  const toggle = (id: number) => setChosen((c) => (c.includes(id) ? c.filter((x) => x !== id) : [...c, id]));
  if (!campaigns.length) return <Empty>No finished campaign to train on yet.</Empty>;
  return (
    <form
      onSubmit={(e) => {
        e.preventDefault();
        onTrain(name.trim(), chosen);
      }}
    >
      <label className="inline">
        name
        <input value={name} maxLength={200} onChange={(e) => setName(e.target.value)} placeholder="e.g. bench-2 winter" />
      </label>
      <fieldset>
        <legend>training campaigns (baselines calibrate, detected fault runs teach the classifier)</legend>
        {campaigns.map((c) => (
          <label key={c.id} className="inline">
            <input type="checkbox" checked={chosen.includes(c.id)} onChange={() => toggle(c.id)} />#{c.id} {c.name} ({c.progress.completed}{" "}
            runs)
          </label>
        ))}
      </fieldset>
      <button type="submit" className="primary" disabled={busy || !name.trim() || !chosen.length}>
        Train
      </button>
    </form>
  );
}

export default function Diagnosers() {
  const { canOperate } = useAuth();
  const qc = useQueryClient();
  const [actionError, setActionError] = useState<unknown>(null);
  const list = useQuery({
    queryKey: ["diagnosers"],
    queryFn: async () => unwrap(await api.GET("/api/v1/diagnosers", { params: { query: { limit: 200 } } })),
    refetchInterval: (q) =>
      q.state.data?.items.some(
        (d) => d.status === "pending" || d.status === "training" || d.evaluation?.status === "pending" || d.evaluation?.status === "running",
      )
        ? 1000
        : 5000,
  });
  const campaigns = useQuery({
    queryKey: ["campaigns", "finished"],
    // finished campaigns (their finished_at is set) with completed runs: what a training or evaluation reads
    queryFn: async () => unwrap(await api.GET("/api/v1/campaigns", { params: { query: { limit: 500 } } })),
    select: (page) => page.items.filter((c) => c.finished_at !== null && c.progress.completed > 0),
  });
  const act = useMutation({
    mutationFn: async (fn: () => Promise<unknown>) => fn(),
    onSuccess: () => (setActionError(null), qc.invalidateQueries({ queryKey: ["diagnosers"] })),
    onError: setActionError,
  });
  const id = (diagnoser_id: number) => ({ params: { path: { diagnoser_id } } });
  const finished = campaigns.data ?? [];
  return (
    <div className="page">
      <h1>Diagnosers</h1>
      {actionError !== null && <ErrorBox error={actionError} />}
      <Section title="All diagnosers">
        {list.isLoading ? (
          <Loading />
        ) : list.error ? (
          <ErrorBox error={list.error} retry={() => list.refetch()} />
        ) : (
          <DiagnoserTable
            items={list.data?.items ?? []}
            campaigns={finished}
            canOperate={canOperate}
            onEvaluate={(d, campaign_id) =>
              act.mutate(async () => unwrap(await api.POST("/api/v1/diagnosers/{diagnoser_id}/evaluate", { ...id(d), body: { campaign_id } })))
            }
            onDefault={(d) => act.mutate(async () => unwrap(await api.POST("/api/v1/diagnosers/{diagnoser_id}/default", id(d))))}
            onDownload={(d) => act.mutate(() => download(`/api/v1/diagnosers/${d.id}/file`, `${d.name}.skops`))}
            onDelete={(d) =>
              act.mutate(async () => {
                const res = await api.DELETE("/api/v1/diagnosers/{diagnoser_id}", id(d));
                if (!res.response.ok) unwrap(res);
              })
            }
          />
        )}
      </Section>
      {canOperate && (
        <Section title="Train a diagnoser">
          {campaigns.isLoading ? (
            <Loading />
          ) : (
            <TrainForm
              campaigns={finished}
              busy={act.isPending}
              onTrain={(name, campaign_ids) =>
                act.mutate(async () => unwrap(await api.POST("/api/v1/diagnosers", { body: { name, campaign_ids } })))
              }
            />
          )}
        </Section>
      )}
    </div>
  );
}
