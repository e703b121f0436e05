// Users (admin; docs/user-guide.md "Users"): create users, change their role, activate or deactivate them, set a
// new password, delete them. A new password or a deactivation signs the user out everywhere.
import { useMutation, useQuery, useQueryClient } from "@tanstack/react-query";
import { useState } from "react";
import { api, type Schemas, unwrap } from "../api/client";
import { useAuth } from "../auth";
import { Empty, ErrorBox, Loading, Section } from "../components/ui";
import { fmtTime } from "../lib/format";

type Role = Schemas["Role"];
const ROLES: Role[] = ["viewer", "operator", "admin"];
type Update = Schemas["UserUpdate"];

export default function Users() {
  const { user: me, isAdmin } = useAuth();
  const qc = useQueryClient();
  const users = useQuery({
    queryKey: ["users"],
    enabled: isAdmin,
    queryFn: async () => unwrap(await api.GET("/api/v1/users")),
  });
  const [form, setForm] = useState({ username: "", password: "", role: "viewer" as Role, full_name: "" });
  const done = () => qc.invalidateQueries({ queryKey: ["users"] });
  const create = useMutation({
    mutationFn: async () => unwrap(await api.POST("/api/v1/users", { body: form })),
    onSuccess: () => {
      setForm({ username: "", password: "", role: "viewer", full_name: "" });
      void done();
    },
  });
  const update = useMutation({
    mutationFn: async ({ id, body }: { id: number; body: Update }) =>
      unwrap(await api.PATCH("/api/v1/users/{user_id}", { params: { path: { user_id: id } }, body })),
    onSuccess: done,
  });
  const remove = useMutation({
    mutationFn: async (id: number) => unwrap(await api.DELETE("/api/v1/users/{user_id}", { params: { path: { user_id: id } } })),
    onSuccess: done,
  });
  if (!isAdmin) return <ErrorBox error="Only administrators manage users." />;
  return (
    <div className="page">
      <h1>Users</h1>
      <Section title="New user">
        <form
          className="row"
          onSubmit={(e) => {
            e.preventDefault();
            create.mutate();
          }}
        >
          <label>
            user name{" "}
            <input
              value={form.username}
              onChange={(e) => setForm({ ...form, username: e.target.value })}
              pattern="[A-Za-z0-9_.@\-]+"
              maxLength={100}
              required
              aria-label="new user name"
            />
          </label>
          <label>
            full name <input value={form.full_name} onChange={(e) => setForm({ ...form, full_name: e.target.value })} maxLength={200} />
          </label>
          <label>
            password (8 or more){" "}
            <input
              type="password"
              value={form.password}
              minLength={8}
              maxLength={200}
              onChange={(e) => setForm({ ...form, password: e.target.value })}
              required
              aria-label="new user password"
              autoComplete="new-password"
            />
          </label>
          <label>
            role{" "}
            <select value={form.role} onChange={(e) => setForm({ ...form, role: e.target.value as Role })} aria-label="new user role">
              {ROLES.map((r) => (
                <option key={r}>{r}</option>
              ))}
            </select>
          </label>
          <button type="submit" disabled={create.isPending}>
            Create
          </button>
        </form>
        {create.error && <ErrorBox error={create.error} />}
      </Section>
      <Section title="All users">
        {users.isLoading ? (
          <Loading />
        ) : users.error ? (
          <ErrorBox error={users.error} retry={() => users.refetch()} />
        ) : !users.data?.length ? (
          <Empty>No users.</Empty>
        ) : (
          <div className="scroll-x">
            <table className="table" data-testid="users">
              <thead>
                <tr>
                  <th>user</th>
                  <th>full name</th>
                  <th>role</th>
                  <th>active</th>
                  <th>created</th>
                  <th />
                </tr>
              </thead>
              <tbody>
                {users.data.map((u) => {
                  const self = u.id === me?.id;
                  return (
                    <tr key={u.id} data-user={u.username}>
                      <td>{u.username}</td>
                      <td>{u.full_name || "—"}</td>
                      <td>
                        <select
                          value={u.role}
                          disabled={self}
                          aria-label={`role of ${u.username}`}
                          onChange={(e) => update.mutate({ id: u.id, body: { role: e.target.value as Role } })}
                        >
                          {ROLES.map((r) => (
                            <option key={r}>{r}</option>
                          ))}
                        </select>
                      </td>
                      <td>
                        <input
                          type="checkbox"
                          checked={u.is_active}
                          disabled={self}
                          aria-label={`${u.username} active`}
                          onChange={(e) => update.mutate({ id: u.id, body: { is_active: e.target.checked } })}
                        />
                      </td>
                      <td>{fmtTime(u.created_at)}</td>
                      <td className="row">
                        <button
                          type="button"
                          onClick={() => {
                            const pw = window.prompt(`New password for ${u.username} (8 or more characters):`);
                            if (pw) update.mutate({ id: u.id, body: { password: pw } });
                          }}
                        >
                          Set password
                        </button>
                        {!self && (
                          <button
                            type="button"
                            onClick={() => {
                              if (window.confirm(`Delete user ${u.username}? Their API tokens go too; their campaigns stay.`)) remove.mutate(u.id);
                            }}
                          >
                            Delete
                          </button>
                        )}
                      </td>
                    </tr>
                  );
                })}
              </tbody>
            </table>
          </div>
        )}
        {(update.error || remove.error) && <ErrorBox error={update.error ?? remove.error} />}
      </Section>
    </div>
  );
}
