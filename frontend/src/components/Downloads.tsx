// Report and data-set links the browser opens or saves by itself (streamed, never held in page memory): plain
// anchors that carry a short-lived download token for their one path (POST /auth/download-token), renewed at
// half its life.
import { useQuery } from "@tanstack/react-query";
import { api, unwrap } from "../api/client";

export function useDownloadToken(path: string, enabled = true) {
  return useQuery({
    queryKey: ["download-token", path],
    enabled,
    queryFn: async () => unwrap(await api.POST("/api/v1/auth/download-token", { body: { path } })),
    refetchInterval: (q) => (q.state.data ? q.state.data.expires_in_s * 500 : false),
  });
}

/** `path?query&dl=token`, or undefined while the token is on its way (the link stays disabled). */
export function signedHref(path: string, token: string | undefined, query: Record<string, string>): string | undefined {
  if (!token) return undefined;
  const q = new URLSearchParams({ ...query, dl: token });
  return `${path}?${q.toString()}`;
}

/** "Report" (the HTML report in a new tab) and "PDF" (saved) for a run, campaign or flight-compare report path
 * (`query`: the report's own parameters, e.g. the run a flight is compared with). */
export function ReportLinks({ path, ready, query = {} }: { path: string; ready: boolean; query?: Record<string, string> }) {
  const tok = useDownloadToken(path, ready);
  if (!ready) return <span className="muted">report: once a run has completed</span>;
  const token = tok.data?.token;
  return (
    <>
      <a className="button small" data-testid="report-html" href={signedHref(path, token, { ...query, format: "html" })} target="_blank" rel="noopener">
        Report
      </a>
      <a className="button small" data-testid="report-pdf" href={signedHref(path, token, { ...query, format: "pdf" })} download>
        PDF
      </a>
    </>
  );
}

const DATASET_FORMATS = [
  ["parquet", "Parquet"],
  ["hdf5", "HDF5"],
] as const;

/** The campaign's labelled data set (docs/datasets.md) as a zip, in either sample format. */
export function DatasetLinks({ campaignId, ready }: { campaignId: number; ready: boolean }) {
  const path = `/api/v1/campaigns/${campaignId}/dataset`;
  const tok = useDownloadToken(path, ready);
  if (!ready) return null;
  return (
    <>
      {DATASET_FORMATS.map(([f, label]) => (
        <a key={f} className="button small" data-testid={`dataset-${f}`} href={signedHref(path, tok.data?.token, { format: f })} download>
          Data set ({label})
        </a>
      ))}
    </>
  );
}

/** One link per export format of a run or campaign export path (`<path>?format=f`), saved as `<name>.<suffix>`. */
export function ExportLinks({ path, name, formats, label = "" }: { path: string; name: string; formats: readonly string[]; label?: string }) {
  const tok = useDownloadToken(path);
  const token = tok.data?.token;
  return (
    <>
      {formats.map((f) => (
        <a key={f} className="button small" data-testid={`export-${f}`} href={signedHref(path, token, { format: f })} download={`${name}.${f}`}>
          {label}
          {f}
        </a>
      ))}
    </>
  );
}
