"""Probes: liveness (`/healthz`) and readiness (`/readyz`, the database and the broker apart)."""
