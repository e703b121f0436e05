import { keepPreviousData, useQuery } from "@tanstack/react-query";
import { useSearchParams } from "react-router-dom";
import { api, type Schemas, unwrap } from "../api/client";
import RunTable from "../components/RunTable";
import { Empty, ErrorBox, Loading, Section } from "../components/ui";
import { OUTCOMES } from "../lib/outcome";
import { PHASES } from "../lib/builder";
import { Pager } from "./Campaigns";

const PAGE = 50;
type S = Schemas;

export default function Runs() {
  const [sp, setSp] = useSearchParams();
  const campaign = sp.get("campaign_id") ?? "";
  const fault = sp.get("fault_id") ?? "";
  const phase = sp.get("phase") ?? "";
  const outcome = sp.get("outcome") ?? "";
  const offset = Number(sp.get("offset") ?? 0);
  const set = (k: string, v: string) => {
    const n = new URLSearchParams(sp);
    if (v) n.set(k, v);
    else n.delete(k);
    if (k !== "offset") n.delete("offset");
    setSp(n, { replace: true });
  };
  const runs = useQuery({
    queryKey: ["runs", campaign, fault, phase, outcome, offset],
    queryFn: async () => {
      const query = {
        campaign_id: campaign ? Number(campaign) : undefined,
        fault_id: fault || undefined,
        phase: (phase || undefined) as S["Phase"] | undefined,
        outcome: (outcome || undefined) as S["Outcome"] | undefined,
        offset,
        limit: PAGE,
      };
      return unwrap(await api.GET("/api/v1/runs", { params: { query } }));
    },
    placeholderData: keepPreviousData,
    refetchInterval: 3000,
  });
  return (
    <div className="page">
      <h1>Runs</h1>
      <Section
        title="Filter"
        actions={
          <>
            <label className="inline">
              campaign #
              <input value={campaign} size={5} onChange={(e) => set("campaign_id", e.target.value.replace(/\D/g, ""))} />
            </label>
            <label className="inline">
              fault id
              <input value={fault} size={16} onChange={(e) => set("fault_id", e.target.value)} placeholder="e.g. imu.bias" />
            </label>
            <label className="inline">
              phase
              <select value={phase} onChange={(e) => set("phase", e.target.value)}>
                <option value="">any</option>
                {PHASES.map((p) => (
                  <option key={p}>{p}</option>
                ))}
              </select>
            </label>
            <label className="inline">
              outcome
              <select value={outcome} onChange={(e) => set("outcome", e.target.value)}>
                <option value="">any</option>
                {OUTCOMES.map((o) => (
                  <option key={o}>{o}</option>
                ))}
              </select>
            </label>
          </>
        }
      >
        {runs.isLoading ? (
          <Loading />
        ) : runs.error ? (
          <ErrorBox error={runs.error} />
        ) : !runs.data?.items.length ? (
          <Empty>No run matches.</Empty>
        ) : (
          <>
            <RunTable runs={runs.data.items} showCampaign />
            <Pager offset={offset} total={runs.data.total} page={PAGE} onChange={(o) => set("offset", String(o))} />
          </>
        )}
      </Section>
    </div>
  );
}
