import { useMutation } from "@tanstack/react-query";
import { useEffect, useMemo, useState } from "react";
import { Link, useNavigate, useSearchParams } from "react-router-dom";
import { type FaultInfo, type FaultParamInfo, api, errorMessage, unwrap } from "../api/client";
import { useAircraft, useCampaign, useCatalog, useMissions } from "../api/queries";
import { useAuth } from "../auth";
import { ErrorBox, Loading, Section } from "../components/ui";
import {
  type BuilderState,
  type Errors,
  type FaultLine,
  PHASES,
  countRuns,
  emptyState,
  fromSpec,
  newFaultLine,
  referenceState,
  toSpec,
  validate,
} from "../lib/builder";

function Field({ label, error, children, hint }: { label: string; error?: string; children: React.ReactNode; hint?: string }) {
  return (
    <label className={`field${error ? " invalid" : ""}`}>
      <span className="flabel">{label}</span>
      {children}
      {hint && !error && <span className="hint">{hint}</span>}
      {error && (
        <span className="ferror" role="alert">
          {error}
        </span>
      )}
    </label>
  );
}

function PhasePicker({ value, onChange, label }: { value: string[]; onChange: (v: string[]) => void; label: string }) {
  return (
    <fieldset className="phases">
      <legend>{label}</legend>
      {PHASES.map((p) => (
        <label key={p} className="check">
          <input
            type="checkbox"
            checked={value.includes(p)}
            onChange={(e) => onChange(e.target.checked ? PHASES.filter((x) => x === p || value.includes(x)) : value.filter((x) => x !== p))}
          />
          {p}
        </label>
      ))}
    </fieldset>
  );
}

function paramRange(p: FaultParamInfo): string {
  if (p.type === "choice") return (p.choices ?? []).join(" | ");
  const lo = p.min ?? "−∞";
  const hi = p.max ?? "∞";
  return `${lo} … ${hi}${p.unit && p.unit !== "1" ? ` ${p.unit}` : ""}`;
}

function FaultEditor(props: {
  line: FaultLine;
  index: number;
  catalog: FaultInfo[];
  errors: Errors;
  onChange: (l: FaultLine) => void;
  onRemove: () => void;
}) {
  const { line, index, catalog, errors, onChange, onRemove } = props;
  const at = `faults[${index}]`;
  const f = catalog.find((x) => x.id === line.id);
  const set = (patch: Partial<FaultLine>) => onChange({ ...line, ...patch });
  return (
    <div className="fault-line" data-testid={`fault-${index}`}>
      <header>
        <strong>
          {index + 1}. {line.random ? `random of ${line.random_of.length} faults` : line.id}
        </strong>
        <span className="muted">{f ? ` — ${f.description}` : ""}</span>
        <button type="button" className="small danger" onClick={onRemove} aria-label={`remove fault ${index + 1}`}>
          remove
        </button>
      </header>
      {f?.reference && <div className="hint">reference injection: {f.reference}</div>}
      <div className="row">
        <Field label="mode" hint="one fault, or one drawn at random per run">
          <select value={line.random ? "random" : "fixed"} onChange={(e) => set({ random: e.target.value === "random", random_of: line.random_of.length ? line.random_of : [line.id].filter(Boolean) })}>
            <option value="fixed">this fault</option>
            <option value="random">random mode</option>
          </select>
        </Field>
        {line.random ? (
          <Field label="draw from" error={errors[`${at}.random_of`]}>
            <select
              multiple
              size={5}
              value={line.random_of}
              onChange={(e) => set({ random_of: Array.from(e.target.selectedOptions).map((o) => o.value) })}
            >
              {catalog.map((c) => (
                <option key={c.id} value={c.id}>
                  {c.id}
                </option>
              ))}
            </select>
          </Field>
        ) : (
          <Field label="fault" error={errors[`${at}.id`]}>
            <select value={line.id} onChange={(e) => set({ id: e.target.value, params: {}, sweep: {}, channels: [], channelMode: "default" })}>
              {catalog.map((c) => (
                <option key={c.id} value={c.id}>
                  {c.id}
                </option>
              ))}
            </select>
          </Field>
        )}
        <Field label="location (channels)" error={errors[`${at}.channels`]} hint={f ? `default: ${f.channels.default.join(", ")}` : undefined}>
          <select value={line.channelMode} onChange={(e) => set({ channelMode: e.target.value as FaultLine["channelMode"] })}>
            <option value="default">catalog default</option>
            {!line.random && <option value="pick">pick channels</option>}
            <option value="random">random channel per run</option>
          </select>
        </Field>
        {line.channelMode === "pick" && f && (
          <fieldset className="phases">
            <legend>channels</legend>
            {f.channels.allowed.map((c) => (
              <label key={c} className="check">
                <input
                  type="checkbox"
                  checked={line.channels.includes(c)}
                  onChange={(e) => set({ channels: e.target.checked ? [...line.channels, c] : line.channels.filter((x) => x !== c) })}
                />
                {c}
              </label>
            ))}
          </fieldset>
        )}
      </div>
      {f && f.params.length > 0 && (
        <table className="params">
          <thead>
            <tr>
              <th>parameter</th>
              <th>value</th>
              <th>sweep (comma list)</th>
              <th>default</th>
              <th>range / unit</th>
            </tr>
          </thead>
          <tbody>
            {f.params.map((p) => {
              const err = errors[`${at}.params.${p.name}`];
              const serr = errors[`${at}.sweep.${p.name}`];
              return (
                <tr key={p.name} title={p.description}>
                  <td>
                    <code>{p.name}</code>
                    <div className="hint">{p.description}</div>
                  </td>
                  <td>
                    {p.type === "choice" ? (
                      <select aria-label={`${p.name} value`} value={line.params[p.name] ?? ""} onChange={(e) => set({ params: { ...line.params, [p.name]: e.target.value } })}>
                        <option value="">default ({String(p.default)})</option>
                        {(p.choices ?? []).map((c) => (
                          <option key={c}>{c}</option>
                        ))}
                      </select>
                    ) : (
                      <input
                        aria-label={`${p.name} value`}
                        data-param={p.name}
                        className={err ? "bad" : ""}
                        inputMode="decimal"
                        placeholder={String(p.default ?? "")}
                        value={line.params[p.name] ?? ""}
                        onChange={(e) => set({ params: { ...line.params, [p.name]: e.target.value } })}
                        aria-invalid={!!err}
                      />
                    )}
                    {err && (
                      <div className="ferror" role="alert">
                        {err}
                      </div>
                    )}
                  </td>
                  <td>
                    {p.type !== "choice" && (
                      <input
                        aria-label={`${p.name} sweep`}
                        className={serr ? "bad" : ""}
                        placeholder="e.g. 1, 2, 3"
                        value={line.sweep[p.name] ?? ""}
                        onChange={(e) => set({ sweep: { ...line.sweep, [p.name]: e.target.value } })}
                      />
                    )}
                    {serr && <div className="ferror">{serr}</div>}
                  </td>
                  <td>{String(p.default ?? "—")}</td>
                  <td className="muted">{paramRange(p)}</td>
                </tr>
              );
            })}
          </tbody>
        </table>
      )}
      <div className="row">
        <Field label="onset" error={errors[`${at}.onset_offset_s`] ?? errors[`${at}.onset_time_s`]}>
          <select value={line.onsetKind} onChange={(e) => set({ onsetKind: e.target.value as FaultLine["onsetKind"] })}>
            <option value="campaign">campaign setting</option>
            <option value="offset">fixed time into the phase</option>
            <option value="offset_random">random time into the phase</option>
            <option value="time">fixed time after launch</option>
            <option value="time_random">random time after launch</option>
          </select>
        </Field>
        {(line.onsetKind === "offset" || line.onsetKind === "time") && (
          <Field label="at (s)">
            <input value={line.onset} onChange={(e) => set({ onset: e.target.value })} size={6} />
          </Field>
        )}
        {(line.onsetKind === "offset_random" || line.onsetKind === "time_random") && (
          <>
            <Field label="min (s)">
              <input value={line.onsetMin} onChange={(e) => set({ onsetMin: e.target.value })} size={6} />
            </Field>
            <Field label="max (s)">
              <input value={line.onsetMax} onChange={(e) => set({ onsetMax: e.target.value })} size={6} />
            </Field>
          </>
        )}
        <Field label="duration (s)" error={errors[`${at}.duration_s`]} hint={f?.default_duration_s ? `default ${f.default_duration_s} s` : "blank: permanent"}>
          <input value={line.duration} onChange={(e) => set({ duration: e.target.value })} size={6} placeholder="permanent" />
        </Field>
        {line.onsetKind !== "time" && line.onsetKind !== "time_random" && (
          <div>
            <label className="check">
              <input type="checkbox" checked={line.phases !== null} onChange={(e) => set({ phases: e.target.checked ? ["level"] : null })} /> own phases
            </label>
            {line.phases !== null && <PhasePicker value={line.phases} onChange={(v) => set({ phases: v })} label="phases of this fault" />}
            {errors[`${at}.phases`] && <div className="ferror">{errors[`${at}.phases`]}</div>}
          </div>
        )}
      </div>
    </div>
  );
}

export default function CampaignBuilder() {
  const nav = useNavigate();
  const [sp] = useSearchParams();
  const from = sp.get("from");
  const { canOperate } = useAuth();
  const catalog = useCatalog();
  const missions = useMissions();
  const aircraft = useAircraft();
  const source = useCampaign(Number(from ?? 0));
  const [initial] = useState<BuilderState>(emptyState);
  const [s, setS] = useState<BuilderState>(initial);
  const [serverCheck, setServerCheck] = useState<{ ok: boolean; msg: string; field?: string } | null>(null);
  const [addId, setAddId] = useState("");
  const [loadedFrom, setLoadedFrom] = useState<string | null>(null);

  useEffect(() => {
    if (from && source.data && loadedFrom !== from) {
      const st = fromSpec(source.data.spec as Record<string, unknown>, source.data.queue);
      st.name = `${st.name} (copy)`;
      setS(st);
      setLoadedFrom(from);
    }
  }, [from, source.data, loadedFrom]);

  const cat = catalog.data ?? [];
  const errors = useMemo(() => validate(s, cat), [s, cat]);
  const valid = Object.keys(errors).length === 0;
  // no error before the operator has typed or loaded anything: an empty form is not a mistake
  const pristine = s === initial;
  const shown: typeof errors = pristine ? {} : errors;
  const nRuns = countRuns(s);

  // the server's own check of the spec, debounced, once the form is valid locally
  useEffect(() => {
    if (!valid || !cat.length) {
      setServerCheck(null);
      return;
    }
    const spec = toSpec(s, cat);
    const h = setTimeout(async () => {
      const res = await api.POST("/api/v1/campaigns/validate", { body: spec });
      if (res.response.ok) setServerCheck({ ok: true, msg: "the server accepts this campaign" });
      else {
        const e = res.error as { field?: string } | undefined;
        setServerCheck({ ok: false, msg: errorMessage(res.error), field: e?.field });
      }
    }, 350);
    return () => clearTimeout(h);
  }, [s, cat, valid]);

  const save = useMutation({
    mutationFn: async (start: boolean) => {
      const spec = toSpec(s, cat);
      const c = unwrap(await api.POST("/api/v1/campaigns", { params: { query: { start, queue: s.queue } }, body: spec }));
      return c;
    },
    onSuccess: (c) => nav(`/campaigns/${c.id}`),
  });

  if (!canOperate) return <ErrorBox error="Your role (viewer) cannot create campaigns." />;
  if (catalog.isLoading || missions.isLoading) return <Loading what="loading the fault catalog" />;
  if (catalog.error) return <ErrorBox error={catalog.error} retry={() => catalog.refetch()} />;
  const set = (patch: Partial<BuilderState>) => setS((x) => ({ ...x, ...patch }));
  const mission = missions.data?.find((m) => m.id === s.mission);

  return (
    <div className="page builder">
      <div className="titlebar">
        <h1>{from ? `New campaign from #${from}` : "New campaign"}</h1>
        <div className="actions">
          <span className="runcount" data-testid="run-count" aria-live="polite">
            {nRuns} run{nRuns === 1 ? "" : "s"}
          </span>
          <button type="button" onClick={() => save.mutate(false)} disabled={!valid || save.isPending}>
            Save draft
          </button>
          <button type="button" className="primary" onClick={() => save.mutate(true)} disabled={!valid || save.isPending} data-testid="save-start">
            Save and start
          </button>
        </div>
      </div>
      {save.error && <ErrorBox error={save.error} />}
      <Section title="Campaign">
        <div className="row">
          <Field label="name" error={shown.name}>
            <input name="name" value={s.name} onChange={(e) => set({ name: e.target.value })} placeholder="e.g. imu bias sweep" />
          </Field>
          <Field label="description">
            <input value={s.description} onChange={(e) => set({ description: e.target.value })} size={40} />
          </Field>
        </div>
        <div className="row">
          <Field label="aircraft">
            <select value={s.aircraft} onChange={(e) => set({ aircraft: e.target.value })}>
              {(aircraft.data ?? [{ id: "coyote", name: "coyote" }]).map((a) => (
                <option key={a.id} value={a.id}>
                  {a.id}
                </option>
              ))}
            </select>
          </Field>
          <Field label="aircraft variant (JSON, optional)" error={shown.variant} hint="a fitted variant: the file of uavsim validate fit --out v.json; empty: the aircraft as documented">
            <textarea
              name="variant"
              aria-label="aircraft variant"
              rows={s.variant ? 4 : 1}
              cols={40}
              value={s.variant}
              onChange={(e) => set({ variant: e.target.value })}
              placeholder='{"variant": "my-fit", "base": "coyote", "scales": {"pitch_damping": 1.3}}'
            />
          </Field>
          <Field label="mission" hint={mission ? `target ${mission.target_north_m / 1000} km N, ${mission.target_east_m} m E · cruise ${mission.cruise_alt_agl_m} m at ${mission.cruise_speed_mps} m/s` : undefined}>
            <select name="mission" value={s.mission} onChange={(e) => set({ mission: e.target.value })}>
              {(missions.data ?? []).map((m) => (
                <option key={m.id} value={m.id}>
                  {m.id}
                </option>
              ))}
            </select>
          </Field>
          <Field label="seed" error={shown.seed}>
            <input value={s.seed} onChange={(e) => set({ seed: e.target.value })} size={8} />
          </Field>
          <Field label="repetitions" error={shown.repetitions}>
            <input value={s.repetitions} onChange={(e) => set({ repetitions: e.target.value })} size={4} />
          </Field>
          <Field label="queue" hint="sitl, or hil.<bench>">
            <input value={s.queue} onChange={(e) => set({ queue: e.target.value })} size={10} />
          </Field>
          <Field label="pacing" hint="realtime: watchable live at 1×">
            <select name="pacing" value={s.pacing} onChange={(e) => set({ pacing: e.target.value as "fast" | "realtime" })}>
              <option value="fast">fast</option>
              <option value="realtime">realtime</option>
            </select>
          </Field>
        </div>
        <div className="row">
          <PhasePicker value={s.phases} onChange={(v) => set({ phases: v })} label="phases of onset" />
          {shown.phases && <span className="ferror">{shown.phases}</span>}
          <Field label="onset into the phase" error={shown.onset_offset_s}>
            <select value={s.onsetRandom ? "random" : "fixed"} onChange={(e) => set({ onsetRandom: e.target.value === "random" })}>
              <option value="fixed">fixed</option>
              <option value="random">random (uniform)</option>
            </select>
          </Field>
          {s.onsetRandom ? (
            <>
              <Field label="min (s)">
                <input value={s.onsetMin} onChange={(e) => set({ onsetMin: e.target.value })} size={5} />
              </Field>
              <Field label="max (s)">
                <input value={s.onsetMax} onChange={(e) => set({ onsetMax: e.target.value })} size={5} />
              </Field>
            </>
          ) : (
            <Field label="at (s)">
              <input name="onset" value={s.onset} onChange={(e) => set({ onset: e.target.value })} size={5} />
            </Field>
          )}
          <label className="check">
            <input type="checkbox" checked={s.baselines} onChange={(e) => set({ baselines: e.target.checked })} /> fault-free baselines
          </label>
        </div>
      </Section>
      <Section
        title={`Faults (${s.faults.length})`}
        actions={
          <>
            <label className="inline">
              add from catalog
              <select aria-label="fault to add" value={addId} onChange={(e) => setAddId(e.target.value)} data-testid="add-fault-select">
                <option value="">choose…</option>
                {cat.map((f) => (
                  <option key={f.id} value={f.id}>
                    {f.id} ({f.location})
                  </option>
                ))}
              </select>
            </label>
            <button
              type="button"
              disabled={!addId}
              onClick={() => {
                set({ faults: [...s.faults, newFaultLine(addId)] });
                setAddId("");
              }}
            >
              Add fault
            </button>
            <button
              type="button"
              onClick={() => setS(referenceState(cat))}
              title="every catalog fault at its reference injection, level and glide phases, with baselines"
              data-testid="load-reference"
            >
              Reference campaign
            </button>
          </>
        }
      >
        {shown.faults && <div className="ferror">{shown.faults}</div>}
        {!s.faults.length && <div className="state empty">No fault yet: pick one from the catalog above.</div>}
        {s.faults.map((line, i) => (
          <FaultEditor
            key={line.key}
            line={line}
            index={i}
            catalog={cat}
            errors={shown}
            onChange={(l) => set({ faults: s.faults.map((x) => (x.key === l.key ? l : x)) })}
            onRemove={() => set({ faults: s.faults.filter((x) => x.key !== line.key) })}
          />
        ))}
      </Section>
      <div className="footerbar">
        {valid ? (
          serverCheck ? (
            <span className={serverCheck.ok ? "ok" : "ferror"} data-testid="server-check">
              {serverCheck.ok ? "✓ " : "✗ "}
              {serverCheck.msg}
            </span>
          ) : (
            <span className="muted">checking…</span>
          )
        ) : pristine ? (
          <span className="muted" data-testid="builder-pristine">name the campaign and pick a fault from the catalog</span>
        ) : (
          <span className="ferror">{Object.keys(errors).length} problem(s) to fix before saving</span>
        )}
        <span className="spacer" />
        <Link to="/campaigns">cancel</Link>
      </div>
    </div>
  );
}
