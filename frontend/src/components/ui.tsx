import type { ReactNode } from "react";
import { errorMessage } from "../api/client";
import { outcomeColors, outcomeLabel } from "../lib/outcome";

export function Loading({ what = "loading" }: { what?: string }) {
  return (
    <div className="state loading" role="status" aria-live="polite">
      <span className="spinner" aria-hidden="true" /> {what}…
    </div>
  );
}

export function ErrorBox({ error, retry }: { error: unknown; retry?: () => void }) {
  return (
    <div className="state error" role="alert">
      <strong>Error:</strong> {errorMessage(error)}
      {retry && (
        <button type="button" onClick={retry}>
          retry
        </button>
      )}
    </div>
  );
}

export function Empty({ children }: { children: ReactNode }) {
  return <div className="state empty">{children}</div>;
}

export function OutcomeBadge({ outcome }: { outcome: string | null | undefined }) {
  const c = outcomeColors(outcome);
  return (
    <span className="badge" style={{ background: c.bg, color: c.fg }} data-outcome={outcome ?? ""}>
      {outcomeLabel(outcome)}
    </span>
  );
}

const STATUS_COLOR: Record<string, string> = {
  draft: "#546e7a",
  pending: "#546e7a",
  queued: "#5c6bc0",
  running: "#0288d1",
  training: "#0288d1",
  ready: "#2e7d32",
  done: "#2e7d32",
  completed: "#2e7d32",
  failed: "#c62828",
  cancelled: "#6d4c41",
  idle: "#2e7d32",
  busy: "#0288d1",
  offline: "#616161",
};

export function StatusBadge({ status }: { status: string }) {
  return (
    <span className="badge" style={{ background: STATUS_COLOR[status] ?? "#546e7a", color: "#fff" }} data-status={status}>
      {status}
    </span>
  );
}

/** Runs done (completed green, failed red, cancelled grey) and running, out of the total. */
export function Progress({
  done,
  total,
  running = 0,
  failed = 0,
  cancelled = 0,
}: {
  done: number;
  total: number;
  running?: number;
  failed?: number;
  cancelled?: number;
}) {
  const pct = (n: number) => (total > 0 ? (100 * n) / total : 0);
  const completed = Math.max(0, done - failed - cancelled);
  const failedLabel = failed ? `, ${failed} failed` : "";
  const cancelledLabel = cancelled ? `, ${cancelled} cancelled` : "";
  return (
    <div
      className="progress"
      role="progressbar"
      aria-valuemin={0}
      aria-valuemax={total}
      aria-valuenow={done}
      aria-label={`${done} of ${total} runs done${failedLabel}${cancelledLabel}`}
    >
      <div className="bar done" style={{ width: `${pct(completed)}%` }} />
      <div className="bar failed" style={{ width: `${pct(failed)}%` }} />
      <div className="bar cancelled" style={{ width: `${pct(cancelled)}%` }} />
      <div className="bar running" style={{ width: `${pct(running)}%` }} />
      <span className="label">
        {done}/{total}
      </span>
    </div>
  );
}

export function Section({ title, children, actions }: { title: string; children: ReactNode; actions?: ReactNode }) {
  return (
    <section className="panel">
      <header>
        <h2>{title}</h2>
        {actions && <div className="actions">{actions}</div>}
      </header>
      {children}
    </section>
  );
}
