"""What the tests share: flown runs, free ports, the test services (PostgreSQL, Redis, settings), a running
platform stack. On the path through pytest's `pythonpath` (pyproject.toml): `from support.net import free_port`."""
