"""The UI's API client is generated from the backend's OpenAPI: the committed copies must be current."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
FRONTEND = ROOT / "frontend"


def test_openapi_json_is_current(tmp_path: Path) -> None:
    out = tmp_path / "openapi.json"
    subprocess.run([sys.executable, str(ROOT / "scripts" / "dump_openapi.py"), str(out)], check=True, cwd=ROOT)
    committed = (FRONTEND / "openapi.json").read_text(encoding="utf-8")
    assert out.read_text(encoding="utf-8") == committed, "frontend/openapi.json is stale: run `make frontend-client`"


def test_generated_schema_is_current(tmp_path: Path) -> None:
    gen = FRONTEND / "node_modules" / ".bin" / "openapi-typescript"
    if not gen.exists() or shutil.which("node") is None:
        pytest.fail("openapi-typescript is not installed: run `make frontend-deps`")
    out = tmp_path / "schema.ts"
    subprocess.run(
        [str(gen), str(FRONTEND / "openapi.json"), "-o", str(out), "--enum-values"],
        check=True,
        cwd=FRONTEND,
        capture_output=True,
    )
    committed = (FRONTEND / "src" / "api" / "schema.ts").read_text(encoding="utf-8")
    stale = "frontend/src/api/schema.ts is stale: run `make frontend-client`"
    assert out.read_text(encoding="utf-8") == committed, stale
