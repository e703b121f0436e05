"""Bounded inputs, measured (figures printed, no timed assertions): a 10^9-run sweep is refused by the API in
milliseconds, against a baseline measured in the same run (validating a small, valid campaign)."""

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from support.timing import wall_times_s

pytestmark = pytest.mark.bench
REPEAT = 15
SMALL: dict[str, Any] = {"name": "small", "mission": "short", "phases": ["level"], "faults": [{"id": "imu.bias"}]}
GIANT: dict[str, Any] = {
    "name": "giant",
    "phases": ["level"],
    "faults": [{"id": "imu.bias", "sweep": {f"p{i}": list(range(10)) for i in range(9)}}],  # 10^9 combinations
}


def _median_ms(fn: Any) -> float:
    return float(np.median(wall_times_s(fn, repeat=REPEAT))) * 1e3


def test_billion_run_sweep_refused_in_milliseconds(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from fastapi.testclient import TestClient

    from backend.core.db import reset_caches
    from backend.core.migrate import upgrade
    from sim_worker.campaign.load import SpecError, campaign_from_data

    url = f"sqlite:///{tmp_path}/b.db"
    upgrade(url)
    env = {
        "DATABASE_URL": url,
        "DATA_DIR": str(tmp_path),
        "ADMIN_PASSWORD": "bench-admin-pass",
        "REAPER_INTERVAL_S": "0",
        "VISER_PORT": "0",
        "REDIS_URL": "",
    }
    for k, v in env.items():
        monkeypatch.setenv(f"UAVSIM_{k}", v)
    reset_caches()
    from backend.main import create_app

    # the core alone: the count comes from the list lengths, nothing is expanded
    def core_refusal() -> None:
        with pytest.raises(SpecError):
            campaign_from_data(GIANT)

    core_ms = _median_ms(core_refusal)
    core_small_ms = _median_ms(lambda: campaign_from_data(SMALL))
    with TestClient(create_app()) as c:
        tok = c.post("/api/v1/auth/token", data={"username": "admin", "password": "bench-admin-pass"}).json()
        h = {"Authorization": f"Bearer {tok['access_token']}"}

        def api(spec: dict[str, Any], path: str, code: int) -> Any:
            def call() -> None:
                r = c.post(path, json=spec, headers=h)
                assert r.status_code == code, r.text

            return call

        base_ms = _median_ms(api(SMALL, "/api/v1/campaigns/validate", 200))
        validate_ms = _median_ms(api(GIANT, "/api/v1/campaigns/validate", 422))
        create_ms = _median_ms(api(GIANT, "/api/v1/campaigns", 422))
    reset_caches()
    print(
        f"\n[bench] 10^9-run sweep refused: core {core_ms:.2f} ms (a valid 2-run spec: {core_small_ms:.2f} ms); "
        f"POST /campaigns/validate {validate_ms:.1f} ms, POST /campaigns {create_ms:.1f} ms "
        f"(target < 100 ms; ratio {100 / max(validate_ms, create_ms):.1f}x under); "
        f"baseline: validating a valid 2-run spec over HTTP {base_ms:.1f} ms "
        f"(refusal / baseline {max(validate_ms, create_ms) / base_ms:.2f})"
    )
