"""Starts ArduPilot SITL for each run, as a child of the bench's own process.

SITL exits when its parent process dies, so it is started by the long-lived bench process (the worker or
`uavsim hil campaign`), never by a shell that returns. One process at a time: `start` stops the previous
one first; `stop` terminates (then kills) it.
"""

import contextlib
import subprocess
from pathlib import Path
from typing import IO


class SitlSupervisor:
    """A command template (argv with {placeholders}) run once per run."""

    def __init__(
        self, command: list[str], *, log_path: str | Path | None = None, workdir: str | Path | None = None
    ) -> None:
        if not command:
            raise ValueError("the supervisor needs a command")
        self.command = list(command)
        self.log_path = Path(log_path) if log_path is not None else None
        self.workdir = Path(workdir) if workdir is not None else None
        self.proc: subprocess.Popen[bytes] | None = None
        self.starts = 0
        self._log: IO[bytes] | None = None

    @property
    def alive(self) -> bool:
        """The current SITL process is running."""
        return self.proc is not None and self.proc.poll() is None

    def argv(self, values: dict[str, str]) -> list[str]:
        """The command with its placeholders filled in."""
        return [a.format(**values) for a in self.command]

    def start(self, values: dict[str, str]) -> None:
        """Stop the previous SITL and start a new one."""
        self.stop()
        if self.log_path is not None and self._log is None:
            self.log_path.parent.mkdir(parents=True, exist_ok=True)
            self._log = open(self.log_path, "ab")  # noqa: SIM115 - closed by close()
        out = self._log if self._log is not None else subprocess.DEVNULL
        if self.workdir is not None:
            self.workdir.mkdir(parents=True, exist_ok=True)
        argv = self.argv(values)
        try:
            self.proc = subprocess.Popen(
                argv, cwd=self.workdir, stdout=out, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL
            )
        except OSError as exc:
            raise OSError(f"cannot start SITL ({argv[0]}: {exc}); is it on PATH? (link.ardupilot.command)") from exc
        self.starts += 1

    def stop(self, timeout_s: float = 5.0) -> None:
        """Terminate the current SITL (kill it if it does not exit)."""
        proc, self.proc = self.proc, None
        if proc is None:
            return
        if proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(timeout=timeout_s)

    def close(self) -> None:
        """Stop SITL and close its log."""
        self.stop()
        if self._log is not None:
            with contextlib.suppress(OSError):
                self._log.close()
            self._log = None
