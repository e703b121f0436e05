"""MAVLink telemetry logs (`.tlog`): each message as an 8-byte big-endian µs UNIX timestamp + its raw bytes.

That is the format of QGroundControl, Mission Planner and MAVProxy logs; `mavutil.mavlink_connection(path)`
reads it back.
"""

import struct
import time
from pathlib import Path
from typing import IO

from sim_worker.units import S_TO_US

_TS = struct.Struct(">Q")


class TlogWriter:
    """Appends raw MAVLink messages to a .tlog (buffered; flushed on close)."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._f: IO[bytes] | None = open(self.path, "wb")  # noqa: SIM115 - closed by close()
        self.messages = 0

    def write(self, raw: bytes, *, wall_time_s: float | None = None) -> None:
        """One message (its packed bytes)."""
        if self._f is None:
            return
        ts = time.time() if wall_time_s is None else wall_time_s
        self._f.write(_TS.pack(int(ts * S_TO_US)) + raw)
        self.messages += 1

    def close(self) -> None:
        """Flush and close."""
        if self._f is not None:
            self._f.close()
            self._f = None
