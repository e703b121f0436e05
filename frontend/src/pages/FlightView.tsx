// One flight (docs/user-guide.md "Flights"): what the log was, where each channel came from, the importer's
// warnings, its events, and its channels charted like a run's (the same series endpoint shape and charts).
import { useQuery } from "@tanstack/react-query";
import { useMemo } from "react";
import { Link, useParams } from "react-router-dom";
import { api, unwrap } from "../api/client";
import FlightCompare from "../components/FlightCompare";
import TimeChart, { type Marker } from "../components/TimeChart";
import { Empty, ErrorBox, Loading, Section } from "../components/ui";
import { fmt, fmtDuration, fmtTime } from "../lib/format";
import { commandPanel, flightPanels, fmtBytes, type Panel } from "../lib/flights";
import { joinSeries, unwrapSeries } from "../lib/series";

const EVENT_COLOR: Record<string, string> = { mode: "#4dd0e1", phase: "#90a4ae", detection: "#ffd54f" };

export default function FlightView() {
  const id = Number(useParams().id);
  const flight = useQuery({
    queryKey: ["flight", id],
    enabled: id > 0,
    queryFn: async () => unwrap(await api.GET("/api/v1/flights/{flight_id}", { params: { path: { flight_id: id } } })),
  });
  const f = flight.data;
  const panels: Panel[] = useMemo(() => {
    if (!f) return [];
    const cmd = commandPanel(f.meta.channels);
    return [...flightPanels(f.meta.channels), ...(cmd ? [cmd] : [])];
  }, [f]);
  const wanted = [...new Set(panels.flatMap((p) => p.ch))].join(",");
  const series = useQuery({
    queryKey: ["flight-series", id, wanted],
    enabled: !!f && wanted.length > 0,
    staleTime: 600_000,
    queryFn: async () =>
      unwrap(
        await api.GET("/api/v1/flights/{flight_id}/timeseries", {
          params: { path: { flight_id: id }, query: { channels: wanted, max_points: 2000 } },
        }),
      ).channels,
  });
  const markers: Marker[] = useMemo(
    () => (f?.events ?? []).filter((e) => e.kind in EVENT_COLOR).map((e) => ({ t: e.t_s, label: e.name, color: EVENT_COLOR[e.kind] })),
    [f],
  );
  if (flight.isLoading) return <Loading />;
  if (flight.error) return <ErrorBox error={flight.error} retry={() => flight.refetch()} />;
  if (!f) return null;
  const m = f.meta;
  const raw = Object.entries(m.raw_names ?? {});
  const vehicle = Object.entries(m.vehicle ?? {});
  const warnings = m.warnings ?? [];
  return (
    <div className="page">
      <h1>
        Flight {f.id}: {f.name}
      </h1>
      <p>
        <Link to="/flights">← all flights</Link>
      </p>
      <div className="grid2">
        <Section title="Log">
          <dl className="kv" data-testid="flight-meta">
            <dt>format</dt>
            <dd>
              <code>{f.source_format}</code>
            </dd>
            <dt>file</dt>
            <dd>
              {fmtBytes(f.size_bytes)} · sha256 <code title={f.sha256}>{f.sha256.slice(0, 16)}…</code>
            </dd>
            <dt>extent</dt>
            <dd>
              {fmtDuration(f.duration_s)} · {f.n_samples} samples at {fmt(f.rate_hz, 1)} Hz · {m.channels.length} channels
            </dd>
            <dt>log start</dt>
            <dd>{f.start_time_utc ? fmtTime(f.start_time_utc) : "no wall clock in the log"}</dd>
            <dt>vehicle</dt>
            <dd>
              {vehicle.length
                ? vehicle
                    .map(([k, v]) => `${k}: ${String(v)}`)
                    .join(" · ")
                : "—"}
            </dd>
            <dt>uploaded</dt>
            <dd>
              {fmtTime(f.created_at)}
              {f.created_by ? ` by ${f.created_by}` : ""}
            </dd>
          </dl>
          {warnings.length > 0 && (
            <ul className="state warning" data-testid="flight-warnings">
              {warnings.map((w) => (
                <li key={w}>{w}</li>
              ))}
            </ul>
          )}
        </Section>
        <Section title="Channels and their source">
          {raw.length ? (
            <table className="table compact" data-testid="raw-names">
              <thead>
                <tr>
                  <th>channel</th>
                  <th>from</th>
                </tr>
              </thead>
              <tbody>
                {raw.map(([ch, src]) => (
                  <tr key={ch}>
                    <td>
                      <code>{ch}</code>
                    </td>
                    <td>
                      <code>{src}</code>
                    </td>
                  </tr>
                ))}
              </tbody>
            </table>
          ) : (
            <Empty>{m.channels.join(", ")}</Empty>
          )}
        </Section>
      </div>
      <Section title="Time series">
        {!panels.length ? (
          <Empty>None of the charted channels is in this flight.</Empty>
        ) : series.isLoading ? (
          <Loading what="loading the series" />
        ) : series.error ? (
          <ErrorBox error={series.error} retry={() => series.refetch()} />
        ) : (
          <div className="charts" data-testid="flight-charts">
            {panels.map((p) => {
              const s = p.ch.map((c) => (p.unwrap ? unwrapSeries(series.data?.[c]) : series.data?.[c]));
              return (
                <TimeChart
                  key={p.title}
                  title={p.title}
                  syncKey={`flight-${id}`}
                  series={p.labels.map((label, k) => ({ label, color: p.colors[k] }))}
                  data={joinSeries(s, p.scale)}
                  markers={markers}
                  testId={`chart-${p.ch[0]}`}
                />
              );
            })}
          </div>
        )}
      </Section>
      <Section title="Compare with a run or another flight">
        <FlightCompare flightId={f.id} />
      </Section>
      <Section title={`Events (${f.events.length})`}>
        {!f.events.length ? (
          <Empty>The log has no events the importer keeps.</Empty>
        ) : (
          <table className="table compact" data-testid="flight-events">
            <thead>
              <tr>
                <th>t (s)</th>
                <th>kind</th>
                <th>name</th>
                <th>reason</th>
              </tr>
            </thead>
            <tbody>
              {f.events.slice(0, 500).map((e, i) => (
                <tr key={i}>
                  <td>{fmt(e.t_s, 2)}</td>
                  <td>{e.kind}</td>
                  <td>{e.name}</td>
                  <td>{e.reason}</td>
                </tr>
              ))}
            </tbody>
          </table>
        )}
      </Section>
    </div>
  );
}
