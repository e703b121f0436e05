"""The audit log: who did what to which campaign, run, user or token, and when."""
