"""Start a real Celery worker (the real simulation core) for the tests. Argv: celery worker arguments."""

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from backend.taskqueue.celery_app import celery_app  # noqa: E402  (after the path set-up)

celery_app.worker_main(sys.argv[1:])
