"""Write the backend's OpenAPI document (the source of the UI's generated API client).

    .venv/bin/python scripts/dump_openapi.py [OUT]     # default: frontend/openapi.json

The output is deterministic (sorted keys, 2-space indent, trailing newline) so the committed copy can be
compared with a fresh dump (tests/e2e/test_api_client.py).
"""

import json
import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def openapi_text() -> str:
    """The OpenAPI document of the FastAPI app, as stable JSON text."""
    os.environ.setdefault("UAVSIM_ENVIRONMENT", "local")
    from backend.main import create_app

    doc = create_app().openapi()
    return json.dumps(doc, indent=2, sort_keys=True, ensure_ascii=False) + "\n"


def main() -> None:
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "frontend" / "openapi.json"
    text = openapi_text()
    if out.exists() and out.read_text(encoding="utf-8") == text:
        return
    out.write_text(text, encoding="utf-8")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
