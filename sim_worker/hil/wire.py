"""MAVLink 2 framing at link speed: the same bytes and the same message objects as pymavlink, without its
per-message Python overhead.

pymavlink frames every message through generic code (header objects, a CRC object per message, a float()
of the wire version per pack; a byte-buffer state machine with bounds checks per parse step) that costs more
than a lockstep tick's physics. Here:
- `frame` keeps pymavlink's own per-message payload packing (field order, char arrays, extensions) and
  frames it (MAVLink 2, unsigned) with one struct and one C CRC;
- `Parser` splits a byte stream into frames itself and decodes the unsigned MAVLink 2 frames of known
  messages with precomputed field layouts; everything else (MAVLink 1, signed, unknown ids, bad CRC,
  garbage) goes to pymavlink's own `decode`, so the results are pymavlink's.
The tests compare both against pymavlink byte for byte and field for field.
"""

import struct
from collections.abc import Callable
from typing import Any

from fastcrc.crc16 import mcrf4xx
from pymavlink.dialects.v20 import common as mavlink

_V1, _V2 = mavlink.PROTOCOL_MARKER_V1, mavlink.PROTOCOL_MARKER_V2
_SIGNED = mavlink.MAVLINK_IFLAG_SIGNED
_SIG_LEN = mavlink.MAVLINK_SIGNATURE_BLOCK_LEN
_HEADER_V2 = struct.Struct("<BBBBBBBHB")
_CRC = struct.Struct("<H")
_MAGICS = bytes((_V1, _V2))


def _payload_only(mav: Any, crc_extra: int, payload: bytes, force_mavlink1: bool = False) -> bytes:
    return payload


def frame(mav: Any, msg: Any) -> bytes:
    """One message as MAVLink 2 bytes with `mav`'s ids and sequence (pymavlink's framing when signing)."""
    if mav.signing.sign_outgoing:
        return bytes(msg.pack(mav))
    msg._pack = _payload_only  # the instance attribute shadows the method: the class's pack gives its payload
    try:
        payload = msg.pack(mav)
    finally:
        del msg._pack
    payload = payload.rstrip(b"\0") or payload[:1]  # MAVLink 2 truncates trailing zeros (one byte stays)
    msg_id = msg.get_msgId()  # not msg.id: HIL_SENSOR and STATUSTEXT have a field of that name
    head = _HEADER_V2.pack(
        _V2, len(payload), 0, 0, mav.seq, mav.srcSystem, mav.srcComponent, msg_id & 0xFFFF, msg_id >> 16
    )
    body = head + payload
    crc = mcrf4xx(body[1:] + bytes((msg.crc_extra,)), 0xFFFF)
    return body + _CRC.pack(crc)


def _builder(cls: Any) -> Callable[[tuple[Any, ...]], list[Any]]:
    """The unpacked struct tuple -> the constructor's arguments, as pymavlink's decode orders them and strips
    strings (which positions are strings or arrays is fixed per message: found once on a zero payload)."""
    lengths, orders = cls.lengths, cls.orders
    sample = cls.unpacker.unpack(bytes(cls.unpacker.size))
    spans = [(sum(lengths[:o]), lengths[o]) for o in orders]
    scalar = [n == 1 or isinstance(sample[tip], bytes) for tip, n in spans]
    strings = tuple(k for k, (tip, _) in enumerate(spans) if isinstance(sample[tip], bytes))
    if all(scalar):
        picks = tuple(tip for tip, _ in spans)

        def build(t: tuple[Any, ...]) -> list[Any]:
            out = [t[i] for i in picks]
            for k in strings:
                out[k] = out[k].rstrip(b"\x00")
            return out

        return build
    plan = tuple((tip, tip + n, one) for (tip, n), one in zip(spans, scalar, strict=True))

    def build_arrays(t: tuple[Any, ...]) -> list[Any]:
        out: list[Any] = [t[a] if one else list(t[a:b]) for a, b, one in plan]
        for k in strings:
            out[k] = out[k].rstrip(b"\x00")
        return out

    return build_arrays


_LAYOUTS: dict[int, tuple[Any, int, Callable[[tuple[Any, ...]], list[Any]]]] = {}


def _layout(msg_id: int) -> tuple[Any, int, Callable[[tuple[Any, ...]], list[Any]]] | None:
    got = _LAYOUTS.get(msg_id)
    if got is None:
        cls = mavlink.mavlink_map.get(msg_id)
        if cls is None:
            return None
        got = _LAYOUTS[msg_id] = (cls, cls.unpacker.size, _builder(cls))
    return got


class Parser:
    """A MAVLink byte stream -> messages (pymavlink's objects; BAD_DATA for garbage, as its robust parsing).

    `only`: the MAVLink 2 message ids the reader uses; other frames are skipped undecoded (a flight computer
    has no use for the ground truth the simulator sends with every tick)."""

    def __init__(self, mav: Any, *, only: frozenset[int] | None = None) -> None:
        self.mav = mav
        self.only = only
        self.buf = b""

    def feed(self, data: bytes) -> list[Any]:
        """The complete messages in what has arrived so far (a partial frame waits for more bytes)."""
        buf = self.buf + data if self.buf else data
        out: list[Any] = []
        i, n = 0, len(buf)
        while i < n:
            magic = buf[i]
            if magic != _V2 and magic != _V1:
                j = min((k for k in (buf.find(b"\xfd", i), buf.find(b"\xfe", i)) if k >= 0), default=n)
                out.append(mavlink.MAVLink_bad_data(bytearray(buf[i:j]), "Bad prefix"))
                i = j
                continue
            if n - i < 3:
                break
            size = buf[i + 1] + (12 if magic == _V2 else 8)
            flags = buf[i + 2] if magic == _V2 else 0
            if flags & _SIGNED:
                size += _SIG_LEN
            if n - i < size:
                break
            if (
                self.only is not None
                and magic == _V2
                and buf[i + 7] | buf[i + 8] << 8 | buf[i + 9] << 16 not in self.only
            ):
                i += size
                continue
            out.append(self._decode(buf[i : i + size], flags))
            i += size
        self.buf = buf[i:]
        return out

    def _decode(self, msgbuf: bytes, flags: int) -> Any:
        if msgbuf[0] == _V2 and flags == 0:
            fast = self._decode_v2(msgbuf)
            if fast is not None:
                return fast
        try:
            if msgbuf[0] == _V2 and flags & ~_SIGNED:
                raise mavlink.MAVError(f"invalid incompat_flags 0x{flags:x} 0x{msgbuf[0]:x} {len(msgbuf)}")
            return self.mav.decode(bytearray(msgbuf))
        except mavlink.MAVError as reason:
            return mavlink.MAVLink_bad_data(bytearray(msgbuf), reason.message)

    @staticmethod
    def _decode_v2(msgbuf: bytes) -> Any:
        """An unsigned MAVLink 2 frame of a known message with a good CRC (None: let pymavlink say why not)."""
        _, mlen, _, _, seq, sysid, compid, id_lo, id_hi = _HEADER_V2.unpack_from(msgbuf)
        msg_id = id_lo | id_hi << 16
        layout = _layout(msg_id)
        if layout is None:
            return None
        cls, size, build = layout
        crc = _CRC.unpack_from(msgbuf, len(msgbuf) - 2)[0]
        if crc != mcrf4xx(msgbuf[1:-2] + bytes((cls.crc_extra,)), 0xFFFF):
            return None
        payload = msgbuf[10:-2]
        if len(payload) < size:
            payload += bytes(size - len(payload))  # MAVLink 2 truncated the trailing zeros
        m = cls(*build(cls.unpacker.unpack(payload[:size])))
        m._msgbuf = buf = bytearray(msgbuf)
        m._payload = buf[6:-2]  # pymavlink's own slice (it keeps 4 header bytes in a v2 payload)
        m._crc = crc
        m._header = mavlink.MAVLink_header(msg_id, 0, msgbuf[3], mlen, seq, sysid, compid)
        return m
