"""Control-law building blocks and the mixing onto the tandem-wing and V-tail servos."""

from sim_worker.fcc.packets import ActuatorCommand


def clamp(x: float, lo: float, hi: float) -> float:
    """Limit x to [lo, hi]."""
    return lo if x < lo else hi if x > hi else x


class PI:
    """Proportional-integral with clamped, conditionally-integrating (anti-windup) integrator."""

    __slots__ = ("hi", "i_max", "integ", "ki", "kp", "lo")

    def __init__(self, *, kp: float, ki: float, lo: float, hi: float, i_max: float) -> None:
        self.kp, self.ki, self.lo, self.hi, self.i_max = kp, ki, lo, hi, i_max
        self.integ = 0.0

    def step(self, error: float, dt_s: float, *, ff: float = 0.0) -> float:
        """Output for this error, with feed-forward `ff`."""
        out = ff + self.kp * error + self.ki * self.integ
        lo, hi = self.lo, self.hi
        if lo < out < hi or (out >= hi and error < 0) or (out <= lo and error > 0):
            i = self.integ + error * dt_s
            m = self.i_max
            self.integ = m if i > m else -m if i < -m else i
        return hi if out > hi else lo if out < lo else out

    def reset(self, integ: float = 0.0) -> None:
        """Clear (or preset) the integrator."""
        self.integ = integ


def mix(cmd: ActuatorCommand, aileron_rad: float, elevator_rad: float, rudder_rad: float, limit_rad: float) -> None:
    """Virtual controls -> servos. Trailing edge down positive on every surface.

    aileron > 0 rolls right (left aileron down, right up); elevator > 0 pitches nose down (both
    ruddervators down); rudder > 0 yaws nose right (left ruddervator up, right down: the aircraft model's
    rudder_eff = (left - right) / 2 is positive nose left, the JSBSim convention).
    """
    lim = limit_rad
    a = lim if aileron_rad > lim else -lim if aileron_rad < -lim else aileron_rad
    left = elevator_rad - rudder_rad
    right = elevator_rad + rudder_rad
    cmd.front_left_aileron_rad = a
    cmd.front_right_aileron_rad = -a
    cmd.left_ruddervator_rad = lim if left > lim else -lim if left < -lim else left
    cmd.right_ruddervator_rad = lim if right > lim else -lim if right < -lim else right
