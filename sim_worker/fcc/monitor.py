"""Sensor monitors: is the GPS valid, is the IMU plausible (SPEC §7). Each confirms over a short time."""

import math

from sim_worker.fcc.packets import GpsPacket, SensorPacket


class ConfirmTimer:
    """A condition that must hold continuously for `confirm_s` before it is believed."""

    __slots__ = ("confirm_s", "since_s")

    def __init__(self, *, confirm_s: float) -> None:
        self.confirm_s = confirm_s
        self.since_s: float | None = None

    def update(self, *, condition: bool, t_s: float) -> bool:
        """Feed the condition now; True once it has held long enough."""
        if not condition:
            self.since_s = None
            return False
        if self.since_s is None:
            self.since_s = t_s
        return t_s - self.since_s >= self.confirm_s - 1e-9


def gps_problem(
    gps: GpsPacket,
    *,
    innovation_m: float,
    min_satellites: int,
    min_fix_type: int,
    gate_m: float,
    gate_eph: float,
) -> str:
    """Why this fix is not usable, or '' when it is."""
    if gps.fix_type < min_fix_type:
        return f"lost fix (fix_type {gps.fix_type})"
    if gps.satellites_visible < min_satellites:
        return f"too few satellites ({gps.satellites_visible} < {min_satellites})"
    gate = max(gate_m, gate_eph * gps.eph_m)
    if innovation_m > gate:
        return f"implausible jump ({innovation_m:.0f} m > {gate:.0f} m gate)"
    return ""


class ImuMonitor:
    """Plausibility of the IMU: accel magnitude, rate magnitude, attitude steps the gyros don't explain."""

    __slots__ = ("dt_s", "jump_rad", "last_pitch", "last_roll", "last_yaw", "max_acc", "max_rate", "min_acc")

    def __init__(
        self, *, dt_s: float, min_accel_mps2: float, max_accel_mps2: float, max_rate_radps: float, jump_rad: float
    ) -> None:
        self.dt_s = dt_s
        self.min_acc = min_accel_mps2
        self.max_acc = max_accel_mps2
        self.max_rate = max_rate_radps
        self.jump_rad = jump_rad
        self.last_roll: float | None = None
        self.last_pitch = 0.0
        self.last_yaw = 0.0

    def problem(self, s: SensorPacket) -> str:
        """Why this IMU sample is implausible, or '' when it is fine."""
        acc = math.sqrt(s.xacc_mps2 * s.xacc_mps2 + s.yacc_mps2 * s.yacc_mps2 + s.zacc_mps2 * s.zacc_mps2)
        reason = ""
        if acc < self.min_acc or acc > self.max_acc:
            reason = f"specific force {acc:.1f} m/s^2 out of range"
        elif (
            s.xgyro_radps > self.max_rate
            or s.xgyro_radps < -self.max_rate
            or s.ygyro_radps > self.max_rate
            or s.ygyro_radps < -self.max_rate
            or s.zgyro_radps > self.max_rate
            or s.zgyro_radps < -self.max_rate
        ):
            reason = "angular rate out of range"
        elif self.last_roll is not None:
            dt = self.dt_s
            d_roll = _wrap(s.roll_rad - self.last_roll) - s.xgyro_radps * dt
            d_pitch = (s.pitch_rad - self.last_pitch) - s.ygyro_radps * dt
            d_yaw = _wrap(s.yaw_rad - self.last_yaw) - s.zgyro_radps * dt
            worst = max(abs(d_roll), abs(d_pitch), abs(d_yaw))
            if worst > self.jump_rad:
                reason = f"attitude jump {math.degrees(worst):.1f} deg not seen by the gyros"
        self.last_roll, self.last_pitch, self.last_yaw = s.roll_rad, s.pitch_rad, s.yaw_rad
        return reason


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi
