"""The link's own MAVLink framing (sim_worker/hil/wire.py) against pymavlink: the same bytes out, the same
messages in (fields, header, buffers), split anywhere, with garbage, bad CRCs, MAVLink 1 and unknown ids."""

import random

from pymavlink.dialects.v20 import common as mavlink

from sim_worker.fcc.packets import GpsPacket, SensorPacket
from sim_worker.hil import protocol as p
from sim_worker.hil.wire import Parser, frame
from sim_worker.sensors.truth import Truth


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
