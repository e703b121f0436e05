"""Secrets of the embedded default: generated once, kept in the data directory; placeholders recognised.

The API process and the worker processes `uavsim serve` starts read the same `DATA_DIR/secrets.json`, so
they agree on the signing key and the worker token without anyone choosing one.
"""

import fcntl
import json
import os
import secrets
from pathlib import Path

GENERATED = ("SECRET_KEY", "WORKER_TOKEN")
MIN_SECRET_BYTES = 32
SECRETS_FILE = "secrets.json"
# Values shipped in examples and older defaults: never a secret.
PLACEHOLDERS = frozenset(
    {
        "",
        "change-me",
        "changeme",
        "secret",
        "generate-with-openssl-rand-hex-32",
        "change-this-admin-password",
        "change-this-db-password",
    }
)
_PLACEHOLDER_PREFIXES = ("change-me", "change-this", "generate-with", "replace-with", "your-")


def is_placeholder(value: str) -> bool:
    """True for an empty value or one of the example/placeholder values."""
    v = value.strip().lower()
    return v in PLACEHOLDERS or v.startswith(_PLACEHOLDER_PREFIXES)


def _read(path: Path) -> dict[str, str]:
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return {}
    return {k: v for k, v in data.items() if isinstance(v, str)} if isinstance(data, dict) else {}


def kept_secret(*, data_dir: str, name: str) -> str:
    """The secret `name` from DATA_DIR/secrets.json; on first use every missing one of GENERATED is drawn
    (48 random bytes each) and stored (mode 0600) under a file lock, so concurrent starts agree."""
    folder = Path(data_dir)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / SECRETS_FILE
    kept = _read(path)
    if kept.get(name):
        return kept[name]
    lock_fd = os.open(folder / f".{SECRETS_FILE}.lock", os.O_WRONLY | os.O_CREAT, 0o600)
    try:
        fcntl.flock(lock_fd, fcntl.LOCK_EX)
        kept = _read(path)  # another process may have written it while we waited
        missing = [n for n in (*GENERATED, name) if not kept.get(n)]
        if missing:
            kept.update({n: secrets.token_urlsafe(48) for n in missing})
            tmp = folder / f".{SECRETS_FILE}.{os.getpid()}.tmp"
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
            with os.fdopen(fd, "w") as fh:
                json.dump(kept, fh)
            os.replace(tmp, path)
        return kept[name]
    finally:
        fcntl.flock(lock_fd, fcntl.LOCK_UN)
        os.close(lock_fd)
