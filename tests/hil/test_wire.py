"""The link's own MAVLink framing (sim_worker/hil/wire.py) against pymavlink: the same bytes out, the same
messages in (fields, header, buffers), split anywhere, with garbage, bad CRCs, MAVLink 1 and unknown ids; the
lockstep's packed payloads and raw field tuples the same as pymavlink's messages."""

import random
import socket
import threading

from pymavlink.dialects.v20 import common as mavlink

from sim_worker.fcc.packets import GpsPacket, SensorPacket
from sim_worker.hil import protocol as p
from sim_worker.hil.px4 import RAW as SIM_RAW
from sim_worker.hil.px4 import Px4SimServer
from sim_worker.hil.transport import LOCKSTEP_SPIN_S, MavStream, SocketTransport
from sim_worker.hil.vfc import RAW as FC_RAW
from sim_worker.hil.vfc import VirtualFlightComputer
from sim_worker.hil.wire import Packed, Parser, Values, frame, wire_fields
from sim_worker.sensors.truth import Truth
from sim_worker.specs.mission import BUILTIN_MISSIONS
from sim_worker.specs.run import ExecutionSpec, RunSpec


def _messages(mav: mavlink.MAVLink) -> list[mavlink.MAVLink_message]:
    rng = random.Random(7)
    s, g, tr = SensorPacket(), GpsPacket(), Truth()
    s.time_s, s.xacc_mps2, s.zgyro_radps, s.fields_updated = 12.34, -0.25, 0.125, 0x80001FFF
    g.time_s, g.lat_deg, g.lon_deg, g.fix_type, g.vn_mps = 12.3, 48.1, 11.5, 3, 21.0
    tr.t_s, tr.roll_rad, tr.alt_msl_m, tr.vn_mps = 12.34, 0.3, 812.5, 22.0
    controls = [rng.uniform(-1.0, 1.0) for _ in range(5)] + [0.0] * 11
    out = [
        p.encode_hil_gps(mav, g),
        p.encode_ahrs(mav, s),
        p.encode_hil_state(mav, tr),
        p.encode_heartbeat(mav),
        p.encode_hil_sensor(mav, s),
        p.encode_hil_sensor(mav, SensorPacket()),  # all zeros: truncated to one payload byte
        p.encode_fc_array(mav, t_s=12.34, values=[rng.random() for _ in range(10)]),
        p.encode_actuators(mav, t_s=12.34, controls=controls, armed=True, lockstep=True),
        p.encode_heartbeat(mav, autopilot=True),
    ]
    out += p.encode_text(mav, p.private_text({"type": "event", "name": "x" * 120}), text_id=9)
    out += p.encode_text(mav, "short text", text_id=10)
    return out


def _stream(mav: mavlink.MAVLink) -> bytes:
    data = b""
    for m in _messages(mav):
        data += bytes(m.pack(mav))
        mav.seq = (mav.seq + 1) % 256
    return data


def _same(a: mavlink.MAVLink_message, b: mavlink.MAVLink_message) -> None:
    assert a.get_type() == b.get_type()
    assert a.to_dict() == b.to_dict()
    assert a.get_msgbuf() == b.get_msgbuf()
    assert a.get_payload() == b.get_payload()
    assert a.get_crc() == b.get_crc()
    assert vars(a.get_header()) == vars(b.get_header())
    assert type(a.get_msgbuf()) is type(b.get_msgbuf())


def test_frame_is_pymavlinks_bytes() -> None:
    ours, theirs = p.new_mav(1, 51), p.new_mav(1, 51)
    ours.seq = theirs.seq = 250  # wraps inside the list
    for a, b in zip(_messages(ours), _messages(theirs), strict=True):
        assert frame(ours, a) == bytes(b.pack(theirs)), a.get_type()
        ours.seq = theirs.seq = (ours.seq + 1) % 256


def test_parser_matches_pymavlink_split_anywhere() -> None:
    data = _stream(p.new_mav(1, 1))
    want = p.new_mav(1, 51).parse_buffer(bytearray(data))
    assert want is not None
    rng = random.Random(3)
    for _ in range(20):
        parser, got, i = Parser(p.new_mav(1, 51)), [], 0
        while i < len(data):
            n = rng.randint(1, 90)
            got += parser.feed(data[i : i + n])
            i += n
        assert len(got) == len(want)
        for a, b in zip(got, want, strict=True):
            _same(a, b)
    assert parser.buf == b""


def test_parser_matches_pymavlink_on_bad_input() -> None:
    sender = p.new_mav(1, 1)
    good = _stream(sender)
    hb = bytearray(p.encode_heartbeat(sender).pack(sender))
    hb[-1] ^= 0xFF  # bad CRC
    v1 = mavlink.MAVLink(None, srcSystem=3, srcComponent=4)
    v1.WIRE_PROTOCOL_VERSION = "1.0"
    v1_frame = bytes(p.encode_heartbeat(v1).pack(v1, force_mavlink1=True))
    unknown = bytes([0xFD, 1, 0, 0, 0, 1, 1, 0x39, 0x30, 0x00, 7, 0, 0])  # msg id 12345: not in the dialect
    data = b"\x00garbage" + good[:40] + b"\x13\x37" + bytes(hb) + v1_frame + unknown + good
    want = p.new_mav(1, 51).parse_buffer(bytearray(data))
    assert want is not None
    got = Parser(p.new_mav(1, 51)).feed(data)
    kinds = [m.get_type() for m in got]
    assert kinds == [m.get_type() for m in want]
    assert "BAD_DATA" in kinds and "HEARTBEAT" in kinds
    for a, b in zip(got, want, strict=True):
        if a.get_type() == "BAD_DATA":
            assert bytes(a.data) == bytes(b.data) and a.reason == b.reason
        else:
            _same(a, b)


def test_parser_keeps_a_partial_frame() -> None:
    data = _stream(p.new_mav(1, 1))
    parser = Parser(p.new_mav(1, 51))
    assert parser.feed(data[:5]) == []
    assert parser.buf == data[:5]
    assert parser.feed(data[5:])[0].get_type() == "HIL_GPS"


def test_parser_only_decodes_what_the_reader_uses() -> None:
    data = _stream(p.new_mav(1, 1))
    only = frozenset((mavlink.MAVLINK_MSG_ID_HIL_SENSOR, mavlink.MAVLINK_MSG_ID_STATUSTEXT))
    got = Parser(p.new_mav(1, 51), only=only).feed(data)
    want = [m for m in Parser(p.new_mav(1, 51)).feed(data) if m.get_msgId() in only]
    assert [m.get_type() for m in got] == ["HIL_SENSOR"] * 2 + ["STATUSTEXT"] * 5
    for a, b in zip(got, want, strict=True):
        _same(a, b)


def _packed() -> list[tuple[Packed, mavlink.MAVLink_message]]:
    """Each lockstep message packed by us, with the same message made by pymavlink's own encoder."""
    theirs = p.new_mav(1, 51)
    s, g, tr = SensorPacket(), GpsPacket(), Truth()
    s.time_s, s.xacc_mps2, s.zgyro_radps, s.temperature_c, s.fields_updated = 12.34, -0.25, 0.125, 15.5, 0x80001FFF
    s.roll_rad, s.pitch_rad, s.yaw_rad = 0.1, -0.2, 3.0
    g.time_s, g.lat_deg, g.lon_deg, g.alt_m, g.fix_type, g.vn_mps, g.satellites_visible = (
        12.3,
        48.1,
        11.5,
        812.0,
        3,
        21.0,
        9,
    )
    tr.t_s, tr.roll_rad, tr.yaw_rad, tr.alt_msl_m, tr.vn_mps, tr.az_mps2 = 12.34, 0.3, 1.0, 812.5, 22.0, -9.8
    controls = [0.5, -0.25, 1.0, -1.0, 0.75] + [0.0] * 11
    record = tuple(float(i) * 0.5 for i in range(10))
    q = p.quaternion_from_euler(tr.roll_rad, tr.pitch_rad, tr.yaw_rad)
    return [
        (
            p.pack_hil_sensor(s),
            theirs.hil_sensor_encode(
                12340000, -0.25, 0.0, 0.0, 0.0, 0.0, 0.125, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 15.5, 0x80001FFF
            ),
        ),
        (p.pack_ahrs(s), theirs.attitude_encode(12340, 0.1, -0.2, 3.0, 0.0, 0.0, 0.125)),
        (
            p.pack_hil_gps(g),
            theirs.hil_gps_encode(12300000, 3, 481000000, 115000000, 812000, 9999, 9999, 0, 2100, 0, 0, 0, 9),
        ),
        (
            p.pack_hil_state(tr),
            theirs.hil_state_quaternion_encode(12340000, q, 0.0, 0.0, 0.0, 0, 0, 812500, 2200, 0, 0, 0, 0, 0, 0, -999),
        ),
        (
            p.pack_actuators(t_s=12.34, controls=controls, armed=True, lockstep=True),
            theirs.hil_actuator_controls_encode(12340000, controls, p.HIL_FLAG | p.ARMED_FLAG, p.LOCKSTEP_FLAG),
        ),
        (
            p.pack_fc_array(t_s=12.34, values=record),
            theirs.debug_float_array_encode(12340000, b"uavsim_fc", 0, list(record) + [0.0] * 48),
        ),
    ]


def test_packed_payloads_are_pymavlinks_messages() -> None:
    """Packed straight from the packets: the same bytes as pymavlink's encoder given the fields in SI's wire units."""
    for ours, theirs in _packed():
        a, b = p.new_mav(1, 51), p.new_mav(1, 51)
        a.seq = b.seq = 77
        wire = bytes(theirs.pack(b))
        assert frame(a, ours) == wire, theirs.get_type()
        received = mavlink.MAVLink(None).parse_buffer(bytearray(wire))
        assert received is not None and ours.message().to_dict() == received[0].to_dict()  # as a peer reads it


def test_raw_values_are_pymavlinks_fields_and_decode_alike() -> None:
    """A frame read raw gives pymavlink's fields in wire order; every decoder reads both kinds the same."""
    sender = p.new_mav(1, 1)
    data = b"".join(bytes(theirs.pack(sender)) for _, theirs in _packed())
    want = Parser(p.new_mav(1, 51)).feed(data)
    got = Parser(p.new_mav(1, 51), raw=SIM_RAW | FC_RAW).feed(data)
    for a, b in zip(got, want, strict=True):
        assert a.get_type() == b.get_type() and a.get_msgId() == b.get_msgId()
        assert bytes(a.get_msgbuf()) == bytes(b.get_msgbuf())
        if b.get_msgId() in SIM_RAW | FC_RAW:
            assert isinstance(a, Values)
            plain = tuple(v.rstrip(b"\0").decode() if isinstance(v, bytes) else v for v in a.fields)
            assert plain == wire_fields(b)  # char arrays: the raw bytes, NUL-padded, where pymavlink gives text
    s_raw, s_obj, g_raw, g_obj = SensorPacket(), SensorPacket(), GpsPacket(), GpsPacket()
    p.decode_hil_sensor(got[0], s_raw), p.decode_hil_sensor(want[0], s_obj)
    p.decode_ahrs(got[1], s_raw), p.decode_ahrs(want[1], s_obj)
    p.decode_hil_gps(got[2], g_raw), p.decode_hil_gps(want[2], g_obj)
    assert s_raw == s_obj and s_raw.fields_updated == 0x80001FFF and s_raw.temperature_c == 15.5
    assert g_raw == g_obj and g_raw.satellites_visible == 9 and g_raw.updated
    assert p.decode_actuators(got[4]) == p.decode_actuators(want[4])
    assert p.decode_actuators(got[4])[0][:5] == [0.5, -0.25, 1.0, -1.0, 0.75]
    assert p.decode_fc_array(got[5], 10) == p.decode_fc_array(want[5], 10) == tuple(i * 0.5 for i in range(10))
    other = p.new_mav(1, 1).debug_float_array_encode(1, b"other", 0, [1.0] * 58)
    assert p.decode_fc_array(Parser(p.new_mav(1, 51), raw=SIM_RAW).feed(frame(p.new_mav(1, 1), other))[0], 10) is None


def test_raw_ids_in_a_bad_frame_go_to_pymavlink() -> None:
    """A raw id with a bad CRC is no Values: pymavlink's decode says why, as for any other message."""
    packed, _ = _packed()[4]
    bad = bytearray(frame(p.new_mav(1, 1), packed))
    bad[12] ^= 0x01
    got = Parser(p.new_mav(1, 51), raw=SIM_RAW).feed(bytes(bad))
    assert [m.get_type() for m in got] == ["BAD_DATA"]


def test_a_signing_link_signs_packed_messages() -> None:
    """With signing on, a packed message goes out through pymavlink's own signed framing."""
    key = bytes(range(32))
    signer = p.new_mav(1, 1)
    signer.signing.secret_key, signer.signing.sign_outgoing, signer.signing.link_id = key, True, 1
    packed, theirs = _packed()[0]
    data = frame(signer, packed)
    assert data[2] & mavlink.MAVLINK_IFLAG_SIGNED
    reader = mavlink.MAVLink(None)
    reader.signing.secret_key = key
    got = reader.parse_buffer(bytearray(data))
    assert got is not None and got[0].to_dict() == theirs.to_dict()


def test_poll_spins_then_sleeps_and_returns_what_arrived() -> None:
    """A spinning poll gets an answer that arrives while it spins, one that arrives after the spin, and nothing
    (an empty list, not an error) when nothing comes."""
    server = socket.create_server(("127.0.0.1", 0))
    b = socket.create_connection(server.getsockname())
    a, _ = server.accept()
    server.close()
    rx = MavStream(SocketTransport(a), p.new_mav(1, 51), raw=SIM_RAW)
    tx = MavStream(SocketTransport(b), p.new_mav(1, 1))
    assert rx.poll(0.01, spin_s=0.005) == []
    for delay_s in (0.0005, 0.02):
        timer = threading.Timer(
            delay_s, tx.send, args=(p.pack_actuators(t_s=1.0, controls=[0.5] * 16, armed=True, lockstep=True),)
        )
        timer.start()
        got = rx.poll(2.0, spin_s=0.001)
        timer.join()
        assert [m.get_msgId() for m in got] == [mavlink.MAVLINK_MSG_ID_HIL_ACTUATOR_CONTROLS]
        assert p.decode_actuators(got[0])[0] == [0.5] * 16
    a.close()
    b.close()


def test_only_an_unpaced_run_spins() -> None:
    """Both sides spin on the socket while an unpaced run flies; a paced run, a run of a simulator that does not
    say, and the time between runs sleep."""
    fc = VirtualFlightComputer(mission=BUILTIN_MISSIONS["short"])
    assert fc.spin_s == 0.0
    for start, spin in (({"pacing": "fast"}, LOCKSTEP_SPIN_S), ({"pacing": "realtime"}, 0.0), ({}, 0.0)):
        fc.start_run(start)
        assert fc.spin_s == spin
    fc.start_run({"pacing": "fast"})
    fc.handle(None, p.encode_text(fc.mav, p.private_text({"type": "run_end", "run_id": "x"}), text_id=1))  # type: ignore[arg-type]
    assert fc.spin_s == 0.0 and fc.link is None
    server = Px4SimServer("tcp:127.0.0.1:0")
    try:
        for pacing, spin in (("fast", LOCKSTEP_SPIN_S), ("realtime", 0.0)):
            spec = RunSpec(
                id=f"spin-{pacing}", mission=BUILTIN_MISSIONS["short"], execution=ExecutionSpec(pacing=pacing)
            )
            assert server.link(spec)._spin_s == spin
    finally:
        server.close()
