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
- `Packed` and `Values` are the lockstep's own path for the messages of every tick: a payload packed straight
  from the packets in wire order (no message object), and a frame decoded to its fields in wire order (the
  class's `ordered_fieldnames`, arrays flattened). Building and reading pymavlink's objects cost more than the
  tick's flight computer on each side (docs/hil.md "Lockstep speed").
The tests compare all of these against pymavlink byte for byte and field for field.
"""

import struct
from collections.abc import Callable
from typing import Any, NamedTuple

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


class Packed(NamedTuple):
    """A message's payload packed by us: its pymavlink class and the bytes of its fields in wire order."""

    cls: Any
    payload: bytes

    def message(self) -> Any:
        """The same message as pymavlink's object."""
        layout = _layout(self.cls.id)
        assert layout is not None  # a dialect class always has one
        return self.cls(*layout[2](self.cls.unpacker.unpack(self.payload)))


class Values(NamedTuple):
    """A frame of a message the reader asked for raw: its id, its fields in wire order (char arrays as their raw
    bytes), the frame's bytes."""

    msg_id: int
    fields: tuple[Any, ...]
    msgbuf: bytes

    def get_msgId(self) -> int:  # pymavlink's name, so that both kinds of message read alike
        """The message id."""
        return self.msg_id

    def get_type(self) -> str:
        """The message name."""
        return str(mavlink.mavlink_map[self.msg_id].msgname)

    def get_msgbuf(self) -> bytes:
        """The frame as received."""
        return self.msgbuf


def wire_fields(msg: Any) -> tuple[Any, ...]:
    """A message's fields in wire order, arrays flattened: a `Values`' own, or read off pymavlink's object."""
    if isinstance(msg, Values):
        return msg.fields
    out: list[Any] = []
    for name, n in zip(msg.ordered_fieldnames, msg.array_lengths, strict=True):
        v = getattr(msg, name)
        if n and not isinstance(v, (bytes, str)):
            out.extend(v)
        else:
            out.append(v)
    return tuple(out)


def frame(mav: Any, msg: Any) -> bytes:
    """One message (pymavlink's or `Packed`) as MAVLink 2 bytes with `mav`'s ids and sequence (pymavlink's
    framing when signing)."""
    if isinstance(msg, Packed):
        if mav.signing.sign_outgoing:
            return bytes(msg.message().pack(mav))
        return _frame(mav, msg.cls, msg.payload)
    if mav.signing.sign_outgoing:
        return bytes(msg.pack(mav))
    msg._pack = _payload_only  # the instance attribute shadows the method: the class's pack gives its payload
    try:
        payload = msg.pack(mav)
    finally:
        del msg._pack
    return _frame(mav, type(msg), payload)


def _frame(mav: Any, cls: Any, payload: bytes) -> bytes:
    """MAVLink 2 framing, unsigned: header, payload without its trailing zeros, CRC with the class's extra."""
    payload = payload.rstrip(b"\0") or payload[:1]  # MAVLink 2 truncates trailing zeros (one byte stays)
    msg_id = cls.id  # the class's: an instance's `id` is a field of HIL_SENSOR and STATUSTEXT
    head = _HEADER_V2.pack(
        _V2, len(payload), 0, 0, mav.seq, mav.srcSystem, mav.srcComponent, msg_id & 0xFFFF, msg_id >> 16
    )
    body = head + payload
    crc = mcrf4xx(body[1:] + bytes((cls.crc_extra,)), 0xFFFF)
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
    has no use for the ground truth the simulator sends with every tick). `raw`: the ids it reads as `Values`
    (the tick's own messages) when they come unsigned in MAVLink 2; everything else as pymavlink's objects."""

    def __init__(self, mav: Any, *, only: frozenset[int] | None = None, raw: frozenset[int] = frozenset()) -> None:
        self.mav = mav
        self.only = only
        self.raw = raw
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
            msg_id = msgbuf[7] | msgbuf[8] << 8 | msgbuf[9] << 16
            fast = self._values(msgbuf, msg_id) if msg_id in self.raw else self._decode_v2(msgbuf, msg_id)
            if fast is not None:
                return fast
        try:
            if msgbuf[0] == _V2 and flags & ~_SIGNED:
                raise mavlink.MAVError(f"invalid incompat_flags 0x{flags:x} 0x{msgbuf[0]:x} {len(msgbuf)}")
            return self.mav.decode(bytearray(msgbuf))
        except mavlink.MAVError as reason:
            return mavlink.MAVLink_bad_data(bytearray(msgbuf), reason.message)

    @staticmethod
    def _values(msgbuf: bytes, msg_id: int) -> Values | None:
        """An unsigned MAVLink 2 frame of a known message with a good CRC as its fields (None: let pymavlink say
        why not)."""
        layout = _layout(msg_id)
        if layout is None:
            return None
        cls, size, _ = layout
        if _CRC.unpack_from(msgbuf, len(msgbuf) - 2)[0] != mcrf4xx(msgbuf[1:-2] + bytes((cls.crc_extra,)), 0xFFFF):
            return None
        payload = msgbuf[10:-2]
        if len(payload) < size:
            payload += bytes(size - len(payload))  # MAVLink 2 truncated the trailing zeros
        return Values(msg_id, cls.unpacker.unpack_from(payload), msgbuf)

    @staticmethod
    def _decode_v2(msgbuf: bytes, msg_id: int) -> Any:
        """An unsigned MAVLink 2 frame of a known message with a good CRC as pymavlink's object (None: let
        pymavlink say why not)."""
        values = Parser._values(msgbuf, msg_id)
        if values is None:
            return None
        cls, _, build = _LAYOUTS[msg_id]  # `_values` found it
        _, mlen, _, _, seq, sysid, compid, _, _ = _HEADER_V2.unpack_from(msgbuf)
        m = cls(*build(values.fields))
        m._msgbuf = buf = bytearray(msgbuf)
        m._payload = buf[6:-2]  # pymavlink's own slice (it keeps 4 header bytes in a v2 payload)
        m._crc = _CRC.unpack_from(msgbuf, len(msgbuf) - 2)[0]
        m._header = mavlink.MAVLink_header(msg_id, 0, msgbuf[3], mlen, seq, sysid, compid)
        return m
