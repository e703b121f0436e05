"""The virtual flight computer: the built-in `FlightComputer` as a separate process on the PX4 simulator API.

`uavsim fcc --connect tcp:HOST:4560` connects to a worker (the simulator), and for every run:
- takes the run's mission, rate, pacing, airframe trim and launch state from the simulator's `run_start` text
  (chunked STATUSTEXT `uavsim:{...}`); without one (a third-party simulator) it flies `--mission`;
- waits for the next tick spinning (`LOCKSTEP_SPIN_S`) while the run is unpaced, sleeping otherwise;
- on each HIL_SENSOR (preceded by ATTITUDE and, when fresh, HIL_GPS) runs one tick of the computer;
- answers with its new events (phase, mode, detections as `uavsim:` STATUSTEXT), its estimates
  (DEBUG_FLOAT_ARRAY `uavsim_fc`) and HIL_ACTUATOR_CONTROLS (lockstep flag set, armed), through the
  channel map (the default matches the worker's default);
- sends HEARTBEAT (fixed wing) at 1 Hz; reconnects when the simulator goes away (unless `once`).
"""

import time
from collections.abc import Callable
from typing import Any

from sim_worker.engine.flight_computer_link import BuiltinLink
from sim_worker.fcc.computer import AirframeTrim, FlightComputer
from sim_worker.fcc.packets import ActuatorCommand, GpsPacket, SensorPacket
from sim_worker.hil import protocol as p
from sim_worker.hil.channels import ChannelMap
from sim_worker.hil.transport import LOCKSTEP_SPIN_S, LinkClosed, MavStream, connect
from sim_worker.hil.wire import Packed
from sim_worker.specs.mission import MissionSpec

_SENSOR_ID = p.MAV.MAVLINK_MSG_ID_HIL_SENSOR
_ATTITUDE_ID = p.MAV.MAVLINK_MSG_ID_ATTITUDE
_GPS_ID = p.MAV.MAVLINK_MSG_ID_HIL_GPS
RAW = frozenset((_SENSOR_ID, _ATTITUDE_ID, _GPS_ID))  # the tick's messages, read as fields (wire.Values)
# what `handle` reads: the ground truth (HIL_STATE_QUATERNION) and heartbeats go undecoded
READS = RAW | {p.MAV.MAVLINK_MSG_ID_STATUSTEXT}


class VirtualFlightComputer:
    """One connection's worth of flight computing."""

    def __init__(
        self,
        *,
        mission: MissionSpec,
        rate_hz: float = 50.0,
        channel_map: ChannelMap | None = None,
        lockstep: bool = True,
        log: Callable[[str], None] | None = None,
    ) -> None:
        self.default_mission = mission
        self.default_rate_hz = rate_hz
        self.map = channel_map or ChannelMap()
        self.lockstep = lockstep
        self.log = log or (lambda _msg: None)
        self.mav = p.new_mav(p.FC_SYSID, p.FC_COMPID)
        self.sensor, self.gps, self.cmd = SensorPacket(), GpsPacket(), ActuatorCommand()
        self.link: BuiltinLink | None = None
        self.runs_done = 0
        self._sent_events = 0
        self._texts = p.TextAssembler()
        self._text_id = 0
        self.spin_s = 0.0  # until a run says it is unpaced

    def start_run(self, start: dict[str, Any]) -> None:
        """A new run: a fresh flight computer with the simulator's mission, rate, trim, launch state."""
        mission = MissionSpec.model_validate(start["mission"]) if "mission" in start else self.default_mission
        trim = AirframeTrim(**start["trim"]) if "trim" in start else AirframeTrim()
        rate = float(start.get("fc_rate_hz", self.default_rate_hz))
        fc = FlightComputer(mission=mission, rate_hz=rate, trim=trim)
        init = start.get("init", {})
        fc.initialize(
            vn_mps=float(init.get("vn_mps", 0.0)),
            ve_mps=float(init.get("ve_mps", 0.0)),
            vd_mps=float(init.get("vd_mps", 0.0)),
            alt_agl_m=float(init.get("alt_agl_m", 0.0)),
            t_s=float(init.get("t_s", 0.0)),
        )
        self.link = BuiltinLink(computer=fc)
        self.spin_s = LOCKSTEP_SPIN_S if start.get("pacing") == "fast" else 0.0
        self.sensor, self.gps, self.cmd = SensorPacket(), GpsPacket(), ActuatorCommand()
        self._sent_events = 0
        self.log(f"run {start.get('run_id', '?')}: mission {mission.name} at {rate:g} Hz")

    def handle(self, stream: MavStream, msgs: list[Any]) -> None:
        """Process what the simulator sent; answer each HIL_SENSOR."""
        for m in msgs:
            msg_id = m.get_msgId()
            if msg_id == _SENSOR_ID:
                p.decode_hil_sensor(m, self.sensor)
                self._tick(stream)
            elif msg_id == _ATTITUDE_ID:
                p.decode_ahrs(m, self.sensor)
            elif msg_id == _GPS_ID:
                p.decode_hil_gps(m, self.gps)
            elif m.get_type() == "STATUSTEXT":
                text = self._texts.feed(m)
                obj = p.parse_private(text) if text is not None else None
                if obj is None:
                    continue
                if obj.get("type") == "run_start":
                    self.start_run(obj)
                elif obj.get("type") == "run_end":
                    self.link = None
                    self.spin_s = 0.0
                    self.runs_done += 1
                    self.log(f"run {obj.get('run_id', '?')}: ended")

    def _tick(self, stream: MavStream) -> None:
        if self.link is None:
            self.start_run({"fc_rate_hz": self.default_rate_hz})
        link = self.link
        assert link is not None
        s, g, cmd = self.sensor, self.gps, self.cmd
        link.step(s, g, cmd)
        g.updated = False
        out: list[p.MAVLinkMessage | Packed] = []
        events = link.events
        while self._sent_events < len(events):
            e = events[self._sent_events]
            self._sent_events += 1
            text = p.private_text({"type": "event", "t_s": e.t_s, "kind": e.kind, "name": e.name, "reason": e.reason})
            self._text_id = self._text_id % 65535 + 1
            out.extend(p.encode_text(self.mav, text, text_id=self._text_id))
        out.append(p.pack_fc_array(t_s=s.time_s, values=link.recorded()))
        controls = self.map.controls_from(cmd)
        out.append(p.pack_actuators(t_s=s.time_s, controls=controls, armed=True, lockstep=self.lockstep))
        stream.send(*out)


def serve(
    endpoint: str,
    *,
    mission: MissionSpec,
    rate_hz: float = 50.0,
    channel_map: ChannelMap | None = None,
    once: bool = False,
    max_runs: int | None = None,
    connect_timeout_s: float = 30.0,
    log: Callable[[str], None] | None = None,
) -> int:
    """Fly runs for simulators at `endpoint` until `max_runs` or (with `once`) the first disconnect."""
    vfc = VirtualFlightComputer(mission=mission, rate_hz=rate_hz, channel_map=channel_map, log=log)
    say = log or (lambda _msg: None)
    while True:
        transport = connect(endpoint, timeout_s=connect_timeout_s)
        say(f"connected to {endpoint}")
        stream = MavStream(transport, vfc.mav, only=READS, raw=RAW)
        next_hb = 0.0
        try:
            while max_runs is None or vfc.runs_done < max_runs:
                now = time.monotonic()
                if now >= next_hb:
                    stream.send(p.encode_heartbeat(vfc.mav, autopilot=True))
                    next_hb = now + 1.0
                vfc.handle(stream, stream.poll(0.2, spin_s=vfc.spin_s))
        except LinkClosed as exc:
            say(f"simulator link closed: {exc}")
        finally:
            transport.close()
        vfc.link = None
        if once or (max_runs is not None and vfc.runs_done >= max_runs):
            return vfc.runs_done
