// Flights (docs/user-guide.md "Flights"): real flight logs taken in beside the simulated runs. Upload with a
// progress bar, list and search, delete (operators, after a confirmation).
import { keepPreviousData, useMutation, useQuery, useQueryClient } from "@tanstack/react-query";
import { useRef, useState } from "react";
import { Link, useNavigate } from "react-router-dom";
import { api, unwrap } from "../api/client";
import { flightOutSource_formatValues } from "../api/schema";
import { useAuth } from "../auth";
import { Empty, ErrorBox, Loading, Section } from "../components/ui";
import { fmt, fmtDuration, fmtTime } from "../lib/format";
import { type Flight, type FlightDetail, type UploadProgress, fmtBytes, uploadFlight, uploadFraction } from "../lib/flights";
import { Pager } from "./Campaigns";

const PAGE = 25;
type SourceFormat = Flight["source_format"];

/** An upload's progress as a bar with the bytes sent. */
export function UploadBar({ progress }: { progress: UploadProgress | null }) {
  const p = Math.round(100 * uploadFraction(progress));
  return (
    <div className="progress" role="progressbar" aria-valuemin={0} aria-valuemax={100} aria-valuenow={p} aria-label="upload progress" data-testid="upload-progress">
      <div className="bar running" style={{ width: `${p}%` }} />
      <span className="label">
        {p} %{progress ? ` · ${fmtBytes(progress.loaded)} of ${fmtBytes(progress.total)}` : ""}
      </span>
    </div>
  );
}

export type Uploader = typeof uploadFlight;

/** Choose a log (and a mapping for CSV/Parquet), send it with a progress bar, show what the server said. */
export function UploadForm({ onDone, upload = uploadFlight }: { onDone: (f: FlightDetail) => void; upload?: Uploader }) {
  const [file, setFile] = useState<File | null>(null);
  const [mapping, setMapping] = useState<File | null>(null);
  const [name, setName] = useState("");
  const [progress, setProgress] = useState<UploadProgress | null>(null);
  const [busy, setBusy] = useState(false);
  const [error, setError] = useState<unknown>(null);
  const abort = useRef<(() => void) | null>(null);
  const tabular = !!file && /\.(csv|parquet|pq)$/i.test(file.name);
  const send = async () => {
    if (!file) return;
    setBusy(true);
    setError(null);
    setProgress({ loaded: 0, total: file.size });
    const req = upload({ file, mapping, name, onProgress: setProgress });
    abort.current = req.abort;
    try {
      const f = await req.promise;
      setFile(null);
      setMapping(null);
      setName("");
      setProgress(null);
      onDone(f);
    } catch (e) {
      setError(e);
    } finally {
      setBusy(false);
      abort.current = null;
    }
  };
  return (
    <form
      data-testid="upload-form"
      onSubmit={(e) => {
        e.preventDefault();
        void send();
      }}
    >
      <label className="inline">
        log file
        <input
          type="file"
          aria-label="flight log file"
          accept=".ulg,.bin,.tlog,.csv,.parquet,.pq,application/octet-stream,text/csv"
          onChange={(e) => (setFile(e.target.files?.[0] ?? null), setError(null))}
        />
      </label>
      {file && (
        <span className="muted" data-testid="upload-size">
          {file.name} · {fmtBytes(file.size)}
        </span>
      )}
      <label className="inline">
        column mapping{tabular ? " (needed for CSV/Parquet)" : " (optional)"}
        <input type="file" aria-label="column mapping file" accept=".yaml,.yml,.json,.toml" onChange={(e) => setMapping(e.target.files?.[0] ?? null)} />
      </label>
      <label className="inline">
        name
        <input value={name} maxLength={200} onChange={(e) => setName(e.target.value)} placeholder="the file's name" />
      </label>
      <button type="submit" className="primary" disabled={!file || busy}>
        Upload
      </button>
      {busy && (
        <button type="button" onClick={() => abort.current?.()}>
          Cancel
        </button>
      )}
      {(busy || progress) && <UploadBar progress={progress} />}
      {busy && progress && progress.total > 0 && progress.loaded >= progress.total && (
        <span className="muted" data-testid="upload-importing">
          sent; the server is importing it…
        </span>
      )}
      {error !== null && <ErrorBox error={error} />}
    </form>
  );
}

/** The flights with their format, extent and size; delete asks once more before it acts. */
export function FlightTable({ items, canOperate, onDelete }: { items: Flight[]; canOperate: boolean; onDelete: (id: number) => void }) {
  const [confirm, setConfirm] = useState<number | null>(null);
  return (
    <table className="table" data-testid="flights">
      <thead>
        <tr>
          <th>#</th>
          <th>name</th>
          <th>format</th>
          <th>duration</th>
          <th>rate</th>
          <th>channels</th>
          <th>size</th>
          <th>uploaded</th>
          {canOperate && <th>actions</th>}
        </tr>
      </thead>
      <tbody>
        {items.map((f) => (
          <tr key={f.id} data-testid={`flight-${f.id}`}>
            <td>{f.id}</td>
            <td>
              <Link to={`/flights/${f.id}`}>{f.name}</Link>
              {f.n_warnings > 0 && (
                <span className="badge" title="the importer's warnings are on the flight's page">
                  {f.n_warnings} warning{f.n_warnings > 1 ? "s" : ""}
                </span>
              )}
            </td>
            <td>
              <code>{f.source_format}</code>
            </td>
            <td>{fmtDuration(f.duration_s)}</td>
            <td>{fmt(f.rate_hz, 1)} Hz</td>
            <td>{f.n_channels}</td>
            <td>{fmtBytes(f.size_bytes)}</td>
            <td>
              {fmtTime(f.created_at)}
              {f.created_by ? ` · ${f.created_by}` : ""}
            </td>
            {canOperate && (
              <td>
                {confirm === f.id ? (
                  <>
                    <button type="button" className="danger" onClick={() => (setConfirm(null), onDelete(f.id))}>
                      Delete {f.name}?
                    </button>
                    <button type="button" onClick={() => setConfirm(null)}>
                      Keep
                    </button>
                  </>
                ) : (
                  <button type="button" onClick={() => setConfirm(f.id)}>
                    Delete
                  </button>
                )}
              </td>
            )}
          </tr>
        ))}
      </tbody>
    </table>
  );
}

export default function Flights() {
  const { canOperate } = useAuth();
  const qc = useQueryClient();
  const nav = useNavigate();
  const [q, setQ] = useState("");
  const [format, setFormat] = useState<string>("");
  const [offset, setOffset] = useState(0);
  const [actionError, setActionError] = useState<unknown>(null);
  const list = useQuery({
    queryKey: ["flights", q, format, offset],
    queryFn: async () =>
      unwrap(
        await api.GET("/api/v1/flights", {
          params: { query: { q: q || undefined, source_format: (format || undefined) as SourceFormat | undefined, offset, limit: PAGE } },
        }),
      ),
    placeholderData: keepPreviousData,
  });
  const del = useMutation({
    mutationFn: async (flight_id: number) => {
      const res = await api.DELETE("/api/v1/flights/{flight_id}", { params: { path: { flight_id } } });
      if (!res.response.ok) unwrap(res);
    },
    onSuccess: () => (setActionError(null), qc.invalidateQueries({ queryKey: ["flights"] })),
    onError: setActionError,
  });
  return (
    <div className="page">
      <h1>Flights</h1>
      {canOperate && (
        <Section title="Upload a flight log">
          <p className="muted">
            PX4 ULog (.ulg), ArduPilot DataFlash (.bin), MAVLink telemetry (.tlog), or CSV/Parquet with a column mapping. The format is read
            from the file's content.
          </p>
          <UploadForm
            onDone={(f) => {
              void qc.invalidateQueries({ queryKey: ["flights"] });
              nav(`/flights/${f.id}`);
            }}
          />
        </Section>
      )}
      {actionError !== null && <ErrorBox error={actionError} />}
      <Section
        title="All flights"
        actions={
          <>
            <label className="inline">
              format
              <select value={format} onChange={(e) => (setFormat(e.target.value), setOffset(0))}>
                {["", ...flightOutSource_formatValues].map((s) => (
                  <option key={s} value={s}>
                    {s || "any"}
                  </option>
                ))}
              </select>
            </label>
            <label className="inline">
              name
              <input type="search" aria-label="search flights" value={q} onChange={(e) => (setQ(e.target.value), setOffset(0))} placeholder="contains…" />
            </label>
          </>
        }
      >
        {list.isLoading ? (
          <Loading />
        ) : list.error ? (
          <ErrorBox error={list.error} retry={() => list.refetch()} />
        ) : !list.data?.items.length ? (
          <Empty>{q || format ? "No flight matches." : "No flight yet."}</Empty>
        ) : (
          <>
            <FlightTable items={list.data.items} canOperate={canOperate} onDelete={(id) => del.mutate(id)} />
            <Pager offset={offset} total={list.data.total} page={PAGE} onChange={setOffset} />
          </>
        )}
      </Section>
    </div>
  );
}
