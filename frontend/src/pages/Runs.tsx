import { keepPreviousData, useQuery } from "@tanstack/react-query";
import { useEffect, useState } from "react";
import { useSearchParams } from "react-router-dom";
import { api, type Schemas, unwrap } from "../api/client";
import { runStatusValues } from "../api/schema";
import RunTable from "../components/RunTable";
import { Empty, ErrorBox, Loading, Section } from "../components/ui";
import { PHASES } from "../lib/builder";
import { OUTCOMES, outcomeLabel } from "../lib/outcome";
import { PAGE_SIZES, type RunsListState, apiQuery, pageCount, parseRunsList, runsListQuery, toggleSort, updateRunsList } from "../lib/runsList";

type S = Schemas;

/** A text filter that updates the URL once typing pauses (one request per word, not per key). */
function useDebounced(value: string, apply: (v: string) => void, ms = 300): [string, (v: string) => void] {
  const [text, setText] = useState(value);
  useEffect(() => setText(value), [value]);
  useEffect(() => {
    if (text === value) return;
    const h = setTimeout(() => apply(text), ms);
    return () => clearTimeout(h);
    // eslint-disable-next-line react-hooks/exhaustive-deps
  }, [text]);
  return [text, setText];
}

export default function Runs() {
  const [sp, setSp] = useSearchParams();
  const st = parseRunsList(sp);
  const go = (n: RunsListState) => setSp(runsListQuery(n), { replace: true });
  const set = (change: Partial<RunsListState>) => go(updateRunsList(st, change));
  const [faultText, setFaultText] = useDebounced(st.faultQ, (v) => set({ faultQ: v.slice(0, 100) }));
  const [campaignText, setCampaignText] = useDebounced(st.campaign === null ? "" : String(st.campaign), (v) =>
    set({ campaign: v ? Math.min(Number(v), 2_147_483_647) || null : null }),
  );
  const runs = useQuery({
    queryKey: ["runs", runsListQuery(st).toString()],
    queryFn: async () => unwrap(await api.GET("/api/v1/runs", { params: { query: apiQuery(st) } })),
    placeholderData: keepPreviousData,
    refetchInterval: 3000,
  });
  const total = runs.data?.total ?? 0;
  const pages = pageCount(total, st.size);
  return (
    <div className="page">
      <h1>Runs</h1>
      <Section
        title="Filter"
        actions={
          <div className="filters" data-testid="runs-filters">
            <label className="inline">
              campaign #
              <input value={campaignText} size={5} inputMode="numeric" onChange={(e) => setCampaignText(e.target.value.replace(/\D/g, "").slice(0, 10))} />
            </label>
            <label className="inline">
              fault contains
              <input value={faultText} size={14} maxLength={100} onChange={(e) => setFaultText(e.target.value)} placeholder="e.g. gps. or stuck" />
            </label>
            {st.faultId && (
              <button type="button" className="small" onClick={() => set({ faultId: "" })} title="clear the exact fault filter">
                fault = {st.faultId} ✕
              </button>
            )}
            <label className="inline">
              status
              <select value={st.status} onChange={(e) => set({ status: e.target.value as S["RunStatus"] | "" })}>
                <option value="">any</option>
                {runStatusValues.map((s) => (
                  <option key={s}>{s}</option>
                ))}
              </select>
            </label>
            <label className="inline">
              phase
              <select value={st.phase} onChange={(e) => set({ phase: e.target.value as S["Phase"] | "" })}>
                <option value="">any</option>
                {PHASES.map((p) => (
                  <option key={p}>{p}</option>
                ))}
              </select>
            </label>
            <label className="inline">
              outcome
              <select value={st.outcome} onChange={(e) => set({ outcome: e.target.value as S["Outcome"] | "" })}>
                <option value="">any</option>
                {OUTCOMES.map((o) => (
                  <option key={o} value={o}>
                    {outcomeLabel(o)}
                  </option>
                ))}
              </select>
            </label>
          </div>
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
            <RunTable runs={runs.data.items} showCampaign sort={{ sort: st.sort, order: st.order, onSort: (c) => go(toggleSort(st, c)) }} />
            <div className="pager" data-testid="runs-pager" data-total={total} data-page={st.page} data-pages={pages}>
              <button type="button" disabled={st.page <= 1} onClick={() => set({ page: 1 })} aria-label="first page">
                «
              </button>
              <button type="button" disabled={st.page <= 1} onClick={() => set({ page: st.page - 1 })}>
                ← previous
              </button>
              <span>
                page {Math.min(st.page, pages)} of {pages} · runs {Math.min(total, (st.page - 1) * st.size + 1)}–{Math.min(total, st.page * st.size)} of {total}
              </span>
              <button type="button" disabled={st.page >= pages} onClick={() => set({ page: st.page + 1 })}>
                next →
              </button>
              <button type="button" disabled={st.page >= pages} onClick={() => set({ page: pages })} aria-label="last page">
                »
              </button>
              <label className="inline">
                per page
                <select value={st.size} onChange={(e) => set({ size: Number(e.target.value) })}>
                  {PAGE_SIZES.map((n) => (
                    <option key={n}>{n}</option>
                  ))}
                </select>
              </label>
            </div>
          </>
        )}
      </Section>
    </div>
  );
}
