"""The worker as a PX4-style simulator: a `FlightComputerLink` to an external flight computer over MAVLink.

Per flight-computer tick (`ExecutionSpec.fc_rate_hz`; use 250 Hz or more for a PX4-class board, the
engine's default 50 Hz works for `uavsim fcc`), in this order and in one write:
`HIL_GPS` (when the receiver produced a fix this tick), `ATTITUDE` (the AHRS attitude of the faulted
SensorPacket), `HIL_STATE_QUATERNION` (ground truth), `HEARTBEAT` (1 Hz), `HIL_SENSOR` last.
The flight computer answers `HIL_ACTUATOR_CONTROLS`; the channel map turns it into the servo command.

Lockstep: the first answer's `flags` says whether the peer runs lockstep. In lockstep every tick waits for
the answer to its HIL_SENSOR (the simulation runs as fast as the flight computer can go, or paced by the
run's `pacing: realtime`); otherwise the link paces itself to wall time and uses the latest answer.

Supervision: no traffic from the peer for `link_timeout_s` (default 0.5 s), or the connection closing,
ends the run (`step` returns False -> end reason `link_lost`), with a `link` event at the simulated time of
the loss. The listener stays up; the next run accepts a new connection.
"""

import contextlib
import math
import time
from pathlib import Path
from typing import Any

from sim_worker.fcc.packets import ActuatorCommand, GpsPacket, SensorPacket
from sim_worker.hil import protocol as p
from sim_worker.hil.channels import ChannelMap
from sim_worker.hil.tlog import TlogWriter
from sim_worker.hil.transport import LOCKSTEP_SPIN_S, Endpoint, LinkClosed, Listener, MavStream
from sim_worker.hil.wire import Packed
from sim_worker.sensors.truth import Truth
from sim_worker.specs.common import FlightMode, Phase
from sim_worker.specs.mission import MissionSpec
from sim_worker.specs.results import Event, EventKind
from sim_worker.specs.run import RunSpec
from sim_worker.units import DEG_TO_RAD

N_RECORDED = 10  # len(FC_COLUMNS)
_NAN_RECORD = (math.nan,) * N_RECORDED
_ACTUATORS_ID = p.MAV.MAVLINK_MSG_ID_HIL_ACTUATOR_CONTROLS
_FLOAT_ARRAY_ID = p.MAV.MAVLINK_MSG_ID_DEBUG_FLOAT_ARRAY
RAW = frozenset((_ACTUATORS_ID, _FLOAT_ARRAY_ID))  # what `_handle` reads every tick, as fields (wire.Values)


def infer_phase(m: MissionSpec, ph: Phase, tr: Truth) -> Phase:
    """A flight computer that reports no phase: the built-in computer's phase rules applied to the truth."""
    dist = math.hypot(m.target_north_m - tr.north_m, m.target_east_m - tr.east_m)
    if ph is Phase.launch and tr.t_s >= m.launch_duration_s:
        return Phase.climb
    if ph is Phase.climb and tr.alt_agl_m >= m.cruise_alt_agl_m - 15.0:
        return Phase.level
    if ph is Phase.level and dist <= tr.alt_agl_m / math.tan(m.glide_slope_deg * DEG_TO_RAD):
        return Phase.glide
    if ph is Phase.glide and tr.alt_agl_m <= m.terminal_alt_agl_m:
        return Phase.terminal
    return ph


class Px4SimServer:
    """A bench's simulator endpoint: listens for the flight computer and makes one link per run."""

    def __init__(
        self,
        endpoint: Endpoint | str = "tcp:0.0.0.0:4560",
        *,
        channel_map: ChannelMap | None = None,
        link_timeout_s: float = 0.5,
        connect_timeout_s: float = 30.0,
    ) -> None:
        self.listener = Listener(endpoint)
        self.channel_map = channel_map or ChannelMap()
        self.link_timeout_s = link_timeout_s
        self.connect_timeout_s = connect_timeout_s

    @property
    def port(self) -> int:
        """The bound port."""
        return self.listener.port

    @property
    def connected(self) -> bool:
        """A flight computer is connected (TCP) or the link is open (UDP/serial)."""
        return self.listener.transport is not None

    def link(self, spec: RunSpec, *, tlog_path: str | Path | None = None) -> "Px4SimLink":
        """The link for one run (waits in `initialize` for the flight computer)."""
        return Px4SimLink(server=self, spec=spec, tlog_path=tlog_path)

    def close(self) -> None:
        """Stop listening."""
        self.listener.close()


class Px4SimLink:
    """One run's flight computer over the PX4 simulator MAVLink API."""

    def __init__(self, *, server: Px4SimServer, spec: RunSpec, tlog_path: str | Path | None = None) -> None:
        self.server = server
        self.spec = spec
        self.map = server.channel_map
        self.events: list[Event] = []
        self.tlog = TlogWriter(tlog_path) if tlog_path is not None else None
        self.mav = p.new_mav(p.SIM_SYSID, p.SIM_COMPID)
        self.stream: MavStream | None = None
        self.lockstep: bool | None = None  # unknown until the first answer
        self.lost_at_s: float | None = None
        self.peer_heartbeat_s: float | None = None
        self._phase = Phase.launch
        self._mode = FlightMode.nominal
        self._phase_reported = False
        self._record: tuple[float, ...] = _NAN_RECORD
        self._controls: list[float] | None = None
        self._armed = True
        self._fresh = False
        self._texts = p.TextAssembler()
        self._truth: Truth | None = None
        self._last_rx = 0.0
        self._next_hb = 0.0
        self._wall0 = 0.0
        self._text_id = 0
        self._spin_s = LOCKSTEP_SPIN_S if spec.execution.pacing == "fast" else 0.0

    # ------------------------------------------------------------------ FlightComputerLink
    @property
    def phase(self) -> Phase:
        """As the flight computer reports it (phase events), else inferred from the true state."""
        if not self._phase_reported and self._truth is not None:
            self._phase = infer_phase(self.spec.mission, self._phase, self._truth)
        return self._phase

    @property
    def mode(self) -> FlightMode:
        """As the flight computer reports it (mode events); nominal otherwise."""
        return self._mode

    def initialize(self, *, truth: Truth) -> None:
        """Wait for the flight computer, then announce the run (mission, rate, trim, launch state)."""
        self._truth = truth
        transport = self.server.listener.wait_peer(self.server.connect_timeout_s)
        if transport is None:
            raise TimeoutError(
                f"no flight computer connected to {self.server.listener.endpoint} "
                f"within {self.server.connect_timeout_s:g} s"
            )
        self.stream = MavStream(transport, self.mav, tlog=self.tlog, raw=RAW)
        from sim_worker.engine.flight_computer_link import airframe_trim

        m = self.spec.mission
        trim = airframe_trim(
            aircraft=self.spec.aircraft,
            alt_msl_m=round(m.ground_elev_m + m.cruise_alt_agl_m, 1),
            airspeed_mps=round(m.cruise_speed_mps, 2),
        )
        start = {
            "type": "run_start",
            "run_id": self.spec.id,
            "aircraft": self.spec.aircraft,
            "fc_rate_hz": self.spec.execution.fc_rate_hz,
            "pacing": self.spec.execution.pacing,
            "mission": m.model_dump(mode="json"),
            "trim": {
                "pitch_rad": trim.pitch_rad,
                "elevator_rad": trim.elevator_rad,
                "throttle_norm": trim.throttle_norm,
            },
            "init": {
                "vn_mps": truth.vn_mps,
                "ve_mps": truth.ve_mps,
                "vd_mps": truth.vd_mps,
                "alt_agl_m": truth.alt_agl_m,
                "t_s": truth.t_s,
            },
        }
        try:
            self._drain()  # whatever a previous run left in the pipe
            self._send_text(p.private_text(start))
        except LinkClosed as exc:
            self.server.listener.drop_peer()
            raise ConnectionError(f"flight computer link closed before the run: {exc}") from exc
        self._last_rx = self._wall0 = time.perf_counter()

    def step(self, sensor: SensorPacket, gps: GpsPacket, cmd: ActuatorCommand) -> bool:
        """Send this tick's sensors, get the actuator answer; False when the link is lost."""
        st = self.stream
        if st is None or self.lost_at_s is not None:
            return False
        t = sensor.time_s
        msgs: list[p.MAVLinkMessage | Packed] = []
        if gps.updated:
            msgs.append(p.pack_hil_gps(gps))
        msgs.append(p.pack_ahrs(sensor))
        if self._truth is not None:
            msgs.append(p.pack_hil_state(self._truth))
        now = time.perf_counter()
        if now >= self._next_hb:
            msgs.append(p.encode_heartbeat(self.mav))
            self._next_hb = now + 1.0
        msgs.append(p.pack_hil_sensor(sensor))
        timeout = self.server.link_timeout_s
        try:
            st.send(*msgs)
            self._fresh = False
            if self.lockstep is None or self.lockstep:
                first = self.lockstep is None
                limit = self.server.connect_timeout_s if first else timeout
                deadline = time.perf_counter() + limit
                while not self._fresh:
                    left = deadline - time.perf_counter()
                    if left <= 0.0:
                        return self._lose(t, f"no HIL_ACTUATOR_CONTROLS for {limit:g} s")
                    self._handle(st.poll(min(left, 0.05), spin_s=self._spin_s))
            else:
                self._handle(st.poll(0.0))
                if time.perf_counter() - self._last_rx > timeout:
                    return self._lose(t, f"no traffic from the flight computer for {timeout:g} s")
                # not lockstep: the peer runs on wall time, so do we
                wait = self._wall0 + t - time.perf_counter()
                if wait > 0.0:
                    time.sleep(wait)
        except LinkClosed as exc:
            return self._lose(t, str(exc))
        if self._controls is not None:
            self.map.apply_controls(self._controls, cmd)
            cmd.armed = self._armed
        cmd.time_s = t
        return True

    def recorded(self) -> tuple[float, ...]:
        """The flight computer's estimates/targets (DEBUG_FLOAT_ARRAY `uavsim_fc`), NaN if it sends none."""
        return self._record

    def close(self) -> None:
        """End the run for the peer (the connection stays up for the next run)."""
        if self.stream is not None and self.lost_at_s is None:
            try:
                self._send_text(p.private_text({"type": "run_end", "run_id": self.spec.id}))
            except LinkClosed:
                self.server.listener.drop_peer()
        if self.tlog is not None:
            self.tlog.close()

    # ------------------------------------------------------------------ inside
    def _send_text(self, text: str) -> None:
        assert self.stream is not None
        self._text_id = self._text_id % 65535 + 1
        self.stream.send(*p.encode_text(self.mav, text, text_id=self._text_id))

    def _drain(self) -> None:
        assert self.stream is not None
        for _ in range(1000):
            if not self.stream.poll(0.0):
                break

    def _lose(self, t_s: float, reason: str) -> bool:
        self.lost_at_s = t_s
        data = {"wall_time": time.time()}
        self.events.append(Event(t_s=round(t_s, 6), kind=EventKind.link, name="link_lost", reason=reason, data=data))
        self.server.listener.drop_peer()
        return False

    def _handle(self, msgs: list[Any]) -> None:
        if not msgs:
            return
        self._last_rx = time.perf_counter()
        for m in msgs:
            msg_id = m.get_msgId()
            if msg_id == _ACTUATORS_ID:
                self._controls, self._armed, lockstep = p.decode_actuators(m)
                if self.lockstep is None:
                    self.lockstep = lockstep
                self._fresh = True
                continue
            if msg_id == _FLOAT_ARRAY_ID:
                record = p.decode_fc_array(m, N_RECORDED)
                if record is not None:
                    self._record = record
                continue
            kind = m.get_type()
            if kind == "STATUSTEXT":
                text = self._texts.feed(m)
                if text is not None:
                    self._on_text(text)
            elif kind == "HEARTBEAT":
                self.peer_heartbeat_s = time.time()

    def _on_text(self, text: str) -> None:
        obj = p.parse_private(text)
        if obj is None:
            t = self._truth.t_s if self._truth is not None else 0.0
            self.events.append(Event(t_s=round(t, 6), kind=EventKind.fc_text, name="statustext", reason=text))
            return
        if obj.get("type") != "event":
            return
        kinds = {k.value: k for k in EventKind}
        ev = Event(
            t_s=float(obj.get("t_s", 0.0)),
            kind=kinds.get(str(obj.get("kind", "")), EventKind.fc_text),
            name=str(obj.get("name", "")),
            reason=str(obj.get("reason", "")),
        )
        self.events.append(ev)
        if ev.kind == "phase":
            with contextlib.suppress(ValueError):
                self._phase = Phase(ev.name)
                self._phase_reported = True
        elif ev.kind == "mode":
            with contextlib.suppress(ValueError):
                self._mode = FlightMode(ev.name)
