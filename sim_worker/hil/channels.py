"""Channel maps: which HIL_ACTUATOR_CONTROLS control (or ArduPilot PWM output) drives which servo.

A bench's flight computer numbers its outputs its own way; the map says, per servo channel of the model,
which output index it reads, its full-scale deflection and whether it is reversed. Surfaces: control
value -1..1 <-> -full_scale_rad..+full_scale_rad (trailing edge down positive). Throttle: 0..1, or -1..1
when `bipolar` (PX4 sends fixed-wing throttle 0..1; a bipolar mixer output maps -1 to idle).
PWM (ArduPilot JSON): surfaces (pwm - trim_us) / half_range_us, throttle (pwm - min_us) / (max_us - min_us).
"""

from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field, model_validator

from sim_worker.fcc.packets import ActuatorCommand

Index = Annotated[int, Field(ge=0, le=31)]


class SurfaceChannel(BaseModel):
    """One control surface's output."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    index: Index
    full_scale_rad: Annotated[float, Field(gt=0.0, le=1.5)] = 0.436
    reversed: bool = False


class ThrottleChannel(BaseModel):
    """The motor's output."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    index: Index = 4
    bipolar: bool = False
    reversed: bool = False


class PwmRange(BaseModel):
    """PWM end points of the ArduPilot servo packet."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    min_us: Annotated[int, Field(ge=500, le=2500)] = 1000
    trim_us: Annotated[int, Field(ge=500, le=2500)] = 1500
    max_us: Annotated[int, Field(ge=500, le=2500)] = 2000


class ChannelMap(BaseModel):
    """Servo channel -> flight-computer output. The default matches `uavsim fcc` (controls 0..4)."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    front_left_aileron: SurfaceChannel = Field(default_factory=lambda: SurfaceChannel(index=0))
    front_right_aileron: SurfaceChannel = Field(default_factory=lambda: SurfaceChannel(index=1))
    left_ruddervator: SurfaceChannel = Field(default_factory=lambda: SurfaceChannel(index=2))
    right_ruddervator: SurfaceChannel = Field(default_factory=lambda: SurfaceChannel(index=3))
    throttle: ThrottleChannel = Field(default_factory=ThrottleChannel)
    pwm: PwmRange = Field(default_factory=PwmRange)

    @model_validator(mode="after")
    def _distinct(self) -> "ChannelMap":
        idx = [c.index for c in self.surfaces()] + [self.throttle.index]
        if len(set(idx)) != len(idx):
            raise ValueError(f"channel indices must be distinct, got {idx}")
        return self

    def surfaces(self) -> tuple[SurfaceChannel, SurfaceChannel, SurfaceChannel, SurfaceChannel]:
        """The four surfaces in SERVO_CHANNELS order."""
        return (self.front_left_aileron, self.front_right_aileron, self.left_ruddervator, self.right_ruddervator)

    # ------------------------------------------------------------------ normalised controls
    def apply_controls(self, controls: "list[float] | tuple[float, ...]", cmd: ActuatorCommand) -> None:
        """Normalised outputs (HIL_ACTUATOR_CONTROLS.controls) -> the command in SI."""
        n = len(controls)
        vals = []
        for ch in self.surfaces():
            c = _clamp(controls[ch.index], -1.0, 1.0) if ch.index < n else 0.0
            vals.append((-c if ch.reversed else c) * ch.full_scale_rad)
        cmd.front_left_aileron_rad, cmd.front_right_aileron_rad = vals[0], vals[1]
        cmd.left_ruddervator_rad, cmd.right_ruddervator_rad = vals[2], vals[3]
        th = self.throttle
        c = controls[th.index] if th.index < n else 0.0
        if th.reversed:
            c = -c
        cmd.throttle_norm = _clamp((c + 1.0) * 0.5 if th.bipolar else c, 0.0, 1.0)
        used = {ch.index for ch in self.surfaces()} | {th.index}
        cmd.extra = [float(controls[i]) for i in range(n) if i not in used]

    def controls_from(self, cmd: ActuatorCommand, n: int = 16) -> list[float]:
        """The command in SI -> normalised outputs (what a flight computer sends)."""
        out = [0.0] * n
        rads = (
            cmd.front_left_aileron_rad,
            cmd.front_right_aileron_rad,
            cmd.left_ruddervator_rad,
            cmd.right_ruddervator_rad,
        )
        for ch, r in zip(self.surfaces(), rads, strict=True):
            c = _clamp(r / ch.full_scale_rad, -1.0, 1.0)
            out[ch.index] = -c if ch.reversed else c
        th = self.throttle
        c = cmd.throttle_norm * 2.0 - 1.0 if th.bipolar else cmd.throttle_norm
        out[th.index] = -c if th.reversed else c
        return out

    # ------------------------------------------------------------------ PWM
    def apply_pwm(self, pwm: "list[int] | tuple[int, ...]", cmd: ActuatorCommand) -> None:
        """ArduPilot servo PWM (µs) -> the command in SI. A zero PWM (output off) counts as neutral."""
        r = self.pwm
        half = (r.max_us - r.min_us) * 0.5
        controls = [0.0] * len(pwm)
        for ch in self.surfaces():
            if ch.index < len(pwm) and pwm[ch.index]:
                controls[ch.index] = (pwm[ch.index] - r.trim_us) / half
        th = self.throttle
        if th.index < len(pwm) and pwm[th.index]:
            u = (pwm[th.index] - r.min_us) / (r.max_us - r.min_us)
            controls[th.index] = u * 2.0 - 1.0 if th.bipolar else u
        self.apply_controls(controls, cmd)

    def pwm_from(self, cmd: ActuatorCommand, n: int = 16) -> list[int]:
        """The command in SI -> PWM (µs), the inverse of `apply_pwm` (test peers use it)."""
        r = self.pwm
        half = (r.max_us - r.min_us) * 0.5
        c = self.controls_from(cmd, n)
        out = [r.trim_us] * n
        for ch in self.surfaces():
            out[ch.index] = round(r.trim_us + c[ch.index] * half)
        th = self.throttle
        u = (c[th.index] + 1.0) * 0.5 if th.bipolar else c[th.index]
        out[th.index] = round(r.min_us + u * (r.max_us - r.min_us))
        return out


def _clamp(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else hi if x > hi else x
