// API tokens (docs/user-guide.md "API tokens"): the signed-in user's long-lived tokens for scripts and CI; the
// secret is shown once, at creation.
import { useMutation, useQuery, useQueryClient } from "@tanstack/react-query";
import { useState } from "react";
import { api, unwrap } from "../api/client";
import { Empty, ErrorBox, Loading, Section } from "../components/ui";
import { fmtTime } from "../lib/format";

export default function Tokens() {
  const qc = useQueryClient();
  const tokens = useQuery({ queryKey: ["tokens"], queryFn: async () => unwrap(await api.GET("/api/v1/auth/tokens")) });
  const [name, setName] = useState("");
  const [days, setDays] = useState("90");
  const [secret, setSecret] = useState<string | null>(null);
  const create = useMutation({
    mutationFn: async () =>
      unwrap(
        await api.POST("/api/v1/auth/tokens", {
          body: { name: name.trim(), expires_days: days ? Number(days) : null },
        }),
      ),
    onSuccess: (t) => {
      setSecret(t.token ?? null);
      setName("");
      qc.invalidateQueries({ queryKey: ["tokens"] });
    },
  });
  const revoke = useMutation({
    mutationFn: async (id: number) => unwrap(await api.DELETE("/api/v1/auth/tokens/{token_id}", { params: { path: { token_id: id } } })),
    onSuccess: () => qc.invalidateQueries({ queryKey: ["tokens"] }),
  });
  return (
    <div className="page">
      <h1>API tokens</h1>
      <Section title="New token">
        <form
          className="row"
          onSubmit={(e) => {
            e.preventDefault();
            create.mutate();
          }}
        >
          <label>
            name <input value={name} onChange={(e) => setName(e.target.value)} maxLength={100} required aria-label="token name" />
          </label>
          <label>
            expires after (days, empty: never){" "}
            <input type="number" min={1} max={3650} value={days} onChange={(e) => setDays(e.target.value)} aria-label="expires days" />
          </label>
          <button type="submit" disabled={!name.trim() || create.isPending}>
            Create
          </button>
        </form>
        {create.error && <ErrorBox error={create.error} />}
        {secret && (
          <div className="state" role="status" data-testid="token-secret">
            Copy this token now, it is not shown again: <code>{secret}</code>{" "}
            <button type="button" onClick={() => void navigator.clipboard?.writeText(secret)}>
              copy
            </button>
          </div>
        )}
      </Section>
      <Section title="Your tokens">
        {tokens.isLoading ? (
          <Loading />
        ) : tokens.error ? (
          <ErrorBox error={tokens.error} retry={() => tokens.refetch()} />
        ) : !tokens.data?.length ? (
          <Empty>No API token yet.</Empty>
        ) : (
          <div className="scroll-x">
            <table className="table" data-testid="tokens">
              <thead>
                <tr>
                  <th>name</th>
                  <th>prefix</th>
                  <th>created</th>
                  <th>last used</th>
                  <th>expires</th>
                  <th>state</th>
                  <th />
                </tr>
              </thead>
              <tbody>
                {tokens.data.map((t) => (
                  <tr key={t.id} data-token={t.name}>
                    <td>{t.name}</td>
                    <td>
                      <code>{t.prefix}…</code>
                    </td>
                    <td>{fmtTime(t.created_at)}</td>
                    <td>{t.last_used_at ? fmtTime(t.last_used_at) : "never"}</td>
                    <td>{t.expires_at ? fmtTime(t.expires_at) : "never"}</td>
                    <td data-testid="token-state">{t.revoked ? "revoked" : "active"}</td>
                    <td>
                      {!t.revoked && (
                        <button
                          type="button"
                          onClick={() => {
                            if (window.confirm(`Revoke token "${t.name}"? Scripts using it stop working.`)) revoke.mutate(t.id);
                          }}
                        >
                          Revoke
                        </button>
                      )}
                    </td>
                  </tr>
                ))}
              </tbody>
            </table>
          </div>
        )}
        {revoke.error && <ErrorBox error={revoke.error} />}
      </Section>
    </div>
  );
}
