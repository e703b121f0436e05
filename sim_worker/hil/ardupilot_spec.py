"""How a bench runs ArduPilot SITL (the `link.ardupilot` section of a bench spec); docs/hil.md §2."""

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator

from sim_worker.hil.transport import parse_endpoint

BenchStep = Literal["wait_ready", "mission", "mode", "arm"]
ALL_STEPS: tuple[BenchStep, ...] = ("wait_ready", "mission", "mode", "arm")
PLACEHOLDERS = {
    "home": "47.0,8.0,3.0,0.0",
    "defaults": "a.parm,b.parm",
    "json_host": "127.0.0.1",
    "json_port": "9002",
    "mavlink_port": "5760",
}


class ArduPilotSpec(BaseModel):
    """ArduPilot SITL on a bench: its MAVLink port, how it restarts per run, what the bench does before launch."""

    model_config = ConfigDict(extra="forbid")
    mavlink: str | None = Field(
        default="tcp:127.0.0.1:5760",
        description="SITL's SERIAL0 (it sends no physics frame before a client connects here); None: no MAVLink",
    )
    restart: Literal["reboot", "supervisor", "none"] = Field(
        default="reboot",
        description="a fresh ArduPilot per run: MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, or `command` started per run",
    )
    command: list[str] = Field(
        default_factory=list,
        max_length=64,
        description="supervisor: SITL's argv; placeholders {home} {defaults} {json_host} {json_port} {mavlink_port}",
    )
    defaults: list[str] = Field(
        default_factory=list, max_length=16, description="parameter files for {defaults} (relative to the bench file)"
    )
    sitl_log: str | None = Field(default=None, description="supervisor: file for SITL's output (None: discarded)")
    workdir: str | None = Field(default=None, description="supervisor: SITL's working directory (eeprom, logs)")
    bench_does: list[BenchStep] = Field(
        default_factory=lambda: list(ALL_STEPS),
        description="what the bench does before launch; the operator does the rest by hand (e.g. in MAVProxy)",
    )
    ready_timeout_s: Annotated[float, Field(gt=0.0, le=3600.0)] = 180.0
    arm_timeout_s: Annotated[float, Field(gt=0.0, le=3600.0)] = 120.0
    param_timeout_s: Annotated[float, Field(gt=0.0, le=60.0)] = 3.0
    stroke_accel_mps2: Annotated[float, Field(ge=20.0, le=500.0)] = Field(
        default=100.0, description="the tube's push: above TKOFF_THR_MINACC, so ArduPlane detects the launch"
    )
    gps_prefix: Annotated[str, Field(pattern=r"^SIM_GPS[0-9]?_$")] = Field(
        default="SIM_GPS1_", description="ArduPilot's simulated-GPS parameter group (4.4 and older: SIM_GPS_)"
    )

    @field_validator("mavlink")
    @classmethod
    def _endpoint(cls, v: str | None) -> str | None:
        if v is not None:
            parse_endpoint(v)
        return v

    @field_validator("command")
    @classmethod
    def _placeholders(cls, v: list[str]) -> list[str]:
        for arg in v:
            try:
                arg.format(**PLACEHOLDERS)
            except (KeyError, IndexError, ValueError) as exc:
                raise ValueError(
                    f"command argument {arg!r}: unknown placeholder {exc}; known: {', '.join(PLACEHOLDERS)}"
                ) from None
        return v

    def check(self) -> "ArduPilotSpec":
        """Cross-field rules (called by the bench spec)."""
        if self.restart == "supervisor" and not self.command:
            raise ValueError("restart: supervisor needs command (SITL's argv)")
        if self.restart == "reboot" and self.mavlink is None:
            raise ValueError("restart: reboot needs mavlink (the reboot is a MAVLink command)")
        if self.bench_does and self.mavlink is None:
            raise ValueError("bench_does needs mavlink (set bench_does: [] when the operator arms by hand)")
        return self
