"""Helpers for the ArduPilot tests: the example bench with the ArduPlane stand-in as its SITL, recordings."""

import json
import socket
import sys
from pathlib import Path
from typing import Any

from sim_worker.hil.bench import BenchSpec, load_bench

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"
STANDIN = Path(__file__).with_name("arduplane_standin.py")


def free_tcp_port() -> int:
    """A TCP port nothing listens on now (for the stand-in's SERIAL0)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def standin_bench(
    tmp_path: Path, *, record: bool = True, extra: list[str] | None = None, **ardupilot: Any
) -> BenchSpec:
    """examples/hil-ardupilot.yaml with the stand-in in place of `arduplane`, on free local ports."""
    b = load_bench(EXAMPLES / "hil-ardupilot.yaml")
    ap = b.link.ardupilot
    cmd = [sys.executable, str(STANDIN), *ap.command[1:], *(extra or [])]
    if record:
        cmd += ["--record", str(tmp_path / "frames.jsonl")]
    ap_update = {
        "command": cmd,
        "mavlink": f"tcp:127.0.0.1:{free_tcp_port()}",
        "sitl_log": str(tmp_path / "sitl.log"),
        "workdir": str(tmp_path / "sitl"),
        **ardupilot,
    }
    link = b.link.model_copy(
        update={"endpoint": "udp:127.0.0.1:0", "ardupilot": ap.model_copy(update=ap_update), "connect_timeout_s": 20.0}
    )
    return b.model_copy(update={"link": link})


def recording(tmp_path: Path) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """(JSON frames, PARAM_SETs) the stand-in received, in order."""
    frames: list[dict[str, Any]] = []
    params: list[dict[str, Any]] = []
    path = tmp_path / "frames.jsonl"
    if not path.exists():
        return frames, params
    for line in path.read_text().splitlines():
        obj = json.loads(line)
        (params if "param" in obj else frames).append(obj)
    return frames, params


def launch_t0(events: list[Any]) -> float:
    """The JSON timestamp of the run's t = 0 (the fc_launch event)."""
    for e in events:
        if e.kind == "fc_launch":
            return float(e.data["json_t0_s"])
    raise AssertionError("no fc_launch event")
