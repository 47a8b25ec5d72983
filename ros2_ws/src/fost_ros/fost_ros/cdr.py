"""CDR encoding and decoding of the data path's messages (JointState, Clock, commands).

rclpy's message conversion costs several times the DDS write, so the graph's nodes subscribe
with ``raw=True`` and publish bytes encoded here with ``struct`` (``docs/design.md``,
"Transport"). The bytes are the standard CDR of the same types.
"""

from __future__ import annotations

import functools
import struct as _struct
from collections.abc import Iterator, Sequence
from typing import Any

from fost_ros.stamps import NS_PER_S, command_stamp_ns, ns_to_stamp, parse_tag, stamp_to_ns
from fost_ros.validation import Rejected

# rclpy spends ~40 us turning a JointState into CDR and ~70-90 us turning CDR into a message
# object (two cores shared with other work, scripts/bench_graph); publishing bytes costs ~10 us.
# The graph's nodes therefore subscribe with ``raw=True`` and publish bytes, encoded and decoded
# here with ``struct`` for the three types of the data path. Format: XCDR1 little endian as
# Fast DDS writes it (4-byte encapsulation header 00 01 00 00, then fields aligned to their
# size relative to the end of that header; strings are uint32 length incl. NUL + bytes + NUL;
# sequences are uint32 count + elements). Padding is written as zeros and ignored when read.

_ENCAP_LE = b'\x00\x01\x00\x00'
_U32 = _struct.Struct('<I')
_STAMP = _struct.Struct('<iI')
_CLOCK = _struct.Struct('<4siI')


class _Layout:
    """A fixed CDR layout as one ``struct.Struct``; ``const`` are the non-data field values."""

    def __init__(self) -> None:
        self.fmt = ['<']
        self.offset = 0  # relative to the stream origin (after the encapsulation header)
        self.const: list[Any] = []
        self.const_index: list[int] = []
        self.n_fields = 0
        self.pads: list[tuple[int, int]] = []  # (offset, length) of the alignment padding

    def align(self, n: int) -> None:
        pad = (-self.offset) % n
        if pad:
            self.fmt.append(f'{pad}x')
            self.pads.append((self.offset, pad))
            self.offset += pad

    def field(self, code: str, size: int, const: Any = None, n: int = 1) -> None:
        self.align(size)
        self.fmt.append(f'{n}{code}' if n != 1 else code)
        if const is not None:
            self.const.append(const)
            self.const_index.append(self.n_fields)
        self.n_fields += n if code != 's' else 1
        self.offset += size * n

    def string(self, text: str) -> None:
        raw = text.encode('utf8') + b'\x00'
        self.field('I', 4, len(raw))
        self.fmt.append(f'{len(raw)}s')
        self.const.append(raw)
        self.const_index.append(self.n_fields)
        self.n_fields += 1
        self.offset += len(raw)

    def build(self) -> _struct.Struct:
        return _struct.Struct(''.join(self.fmt))


class JointStateCodec:
    """Encode/decode ``sensor_msgs/JointState`` CDR for fixed names and array lengths.

    The layout (encapsulation, frame id, names, array counts) is serialized once; the bytes
    between the stamp and the arrays become constant fields of one ``struct`` each way.
    :meth:`encode` is a single ``pack`` (about 2.5 us); :meth:`decode` a single ``unpack`` that
    skips the alignment padding and compares the constant fields (about 4 us), falling back to
    parsing any JointState (names, frame id and lengths of its own) when they differ.
    :meth:`read` takes CDR bytes or a message object. All return / take
    :class:`JointStateData`; :func:`joint_state_codec` shares one codec per layout.
    """

    def __init__(self, names: Sequence[str], n_velocity: int | None = None,
                 n_effort: int | None = None, frame_id: str = '') -> None:
        self.names = tuple(str(n) for n in names)
        n = len(self.names)
        self.n = (n, n if n_velocity is None else n_velocity, n if n_effort is None else n_effort)
        lay = _Layout()
        lay.field('i', 4)  # stamp.sec
        lay.field('I', 4)  # stamp.nanosec
        lay.string(frame_id)
        lay.field('I', 4, n)
        for name in self.names:
            lay.string(name)
        arrays: list[tuple[int, int]] = []  # (byte offset in the message, count)
        n_fields_at: list[int] = []
        for count in self.n:
            lay.field('I', 4, count)
            n_fields_at.append(lay.n_fields)
            if count:
                lay.align(8)
                arrays.append((4 + lay.offset, count))
                lay.field('d', 8, None, count)
            else:
                arrays.append((4 + lay.offset, 0))
        self.frame_id = frame_id
        st = lay.build()
        self.size = 4 + st.size
        values: list[Any] = [0] * lay.n_fields
        for i, v in zip(lay.const_index, lay.const, strict=True):
            values[i] = v
        for at, count in zip(n_fields_at, self.n, strict=True):
            values[at:at + count] = [0.0] * count
        template = _ENCAP_LE + st.pack(*values)
        # Classify every byte after the stamp: array j, alignment padding, or constant (frame
        # id, names, counts); then one struct each way over the runs. Decoding skips the padding
        # (other serializers leave whatever was in memory there) and compares the constants.
        kind: list[Any] = ['c'] * self.size
        for o, n_pad in lay.pads:
            kind[4 + o:4 + o + n_pad] = ['p'] * n_pad
        for j, (off, count) in enumerate(arrays):
            kind[off:off + 8 * count] = [j] * (8 * count)
        enc, dec = ['<4siI'], ['<4xiI']
        # constants of the four gaps around the three arrays (encode: padding included as
        # zeros; decode: padding skipped)
        enc_groups: list[list[bytes]] = [[], [], [], []]
        dec_groups: list[list[bytes]] = [[], [], [], []]
        gap = 0
        for k, begin, stop in _runs(kind, 12, self.size):
            if isinstance(k, int):
                enc.append(f'{self.n[k]}d')
                dec.append(f'{self.n[k]}d')
                gap = k + 1
                continue
            enc.append(f'{stop - begin}s')
            enc_groups[gap].append(template[begin:stop])
            if k == 'p':
                dec.append(f'{stop - begin}x')
            else:
                dec.append(f'{stop - begin}s')
                dec_groups[gap].append(template[begin:stop])
        self._enc = _struct.Struct(''.join(enc))
        self._dec = _struct.Struct(''.join(dec))
        self._enc_groups = tuple(tuple(g) for g in enc_groups)
        self._dec_groups = tuple(tuple(g) for g in dec_groups)
        # where each constant group and array sits in the decoded tuple
        idx, at = [], 2
        for j in range(4):
            idx.append((at, at + len(dec_groups[j])))
            at += len(dec_groups[j])
            if j < 3:
                idx.append((at, at + self.n[j]))
                at += self.n[j]
        self._dec_index = tuple(idx)
        if self._enc.size != self.size or self._dec.size != self.size:
            raise AssertionError('JointStateCodec layout mismatch')

    def encode(self, stamp_ns: int, position: Sequence[float], velocity: Sequence[float] = (),
               effort: Sequence[float] = ()) -> bytes:
        """CDR bytes of a JointState stamped ``stamp_ns`` with this codec's names."""
        n_p, n_v, n_e = self.n
        if len(position) != n_p or len(velocity) != n_v or len(effort) != n_e:
            raise ValueError(f'{len(position)}/{len(velocity)}/{len(effort)} values for a '
                             f'JointState layout of {n_p}/{n_v}/{n_e}')
        sec, nsec = divmod(int(stamp_ns), NS_PER_S)
        g0, g1, g2, g3 = self._enc_groups
        try:
            return self._enc.pack(_ENCAP_LE, sec, nsec, *g0, *position, *g1, *velocity, *g2,
                                  *effort, *g3)
        except _struct.error as exc:
            raise ValueError(f'JointState values must be numbers: {exc}') from None

    def decode(self, data: bytes) -> JointStateData:
        """Parse CDR bytes (any JointState); raise :class:`Rejected` if they are malformed."""
        if len(data) >= self.size and data[:4] == _ENCAP_LE:
            v = self._dec.unpack_from(data)
            (a0, b0), (p0, p1), (a1, b1), (v0, v1), (a2, b2), (e0, e1), (a3, b3) = \
                self._dec_index
            g0, g1, g2, g3 = self._dec_groups
            if v[a0:b0] == g0 and v[a1:b1] == g1 and v[a2:b2] == g2 and v[a3:b3] == g3:
                return JointStateData(v[0] * NS_PER_S + v[1], self.names, v[p0:p1], v[v0:v1],
                                      v[e0:e1])
        return decode_joint_state(data)

    def read(self, msg: Any) -> JointStateData:
        """Decode CDR bytes (this layout's fast path) or take a message / JointStateData."""
        if isinstance(msg, (bytes, bytearray, memoryview)):
            return self.decode(bytes(msg))
        return JointStateData.of(msg)


@functools.lru_cache(maxsize=64)
def joint_state_codec(names: tuple[str, ...], n_velocity: int, n_effort: int) -> JointStateCodec:
    """Return the shared :class:`JointStateCodec` of a layout (names, velocity, effort lengths)."""
    return JointStateCodec(names, n_velocity, n_effort)


def _runs(kind: list[Any], start: int, stop: int) -> Iterator[tuple[Any, int, int]]:
    """``(kind, begin, end)`` of each run of equal entries of ``kind[start:stop]``."""
    pos = start
    while pos < stop:
        k, begin = kind[pos], pos
        while pos < stop and kind[pos] == k:
            pos += 1
        yield k, begin, pos


class JointStateData:
    """A decoded JointState: ``stamp_ns`` and the tuples of its fields.

    ``name``, ``position``, ``velocity``, ``effort`` are named as in the message, so
    :func:`validate_joint_state` takes it.
    """

    __slots__ = ('effort', 'name', 'position', 'stamp_ns', 'velocity')

    def __init__(self, stamp_ns: int, name: Sequence[str], position: Sequence[float],
                 velocity: Sequence[float], effort: Sequence[float]) -> None:
        self.stamp_ns = int(stamp_ns)
        self.name = tuple(name)
        self.position = tuple(position)
        self.velocity = tuple(velocity)
        self.effort = tuple(effort)

    @classmethod
    def from_msg(cls, msg: Any) -> JointStateData:
        """From a ``sensor_msgs/JointState`` object."""
        return cls(stamp_to_ns(msg.header.stamp), msg.name, msg.position, msg.velocity,
                   msg.effort)

    @classmethod
    def of(cls, msg: Any) -> JointStateData:
        """From CDR bytes or a message object (the input handlers take both)."""
        if isinstance(msg, (bytes, bytearray, memoryview)):
            return decode_joint_state(bytes(msg))
        if isinstance(msg, JointStateData):
            return msg
        return cls.from_msg(msg)

    def to_msg(self) -> Any:
        """Return a new ``sensor_msgs/JointState`` object."""
        from sensor_msgs.msg import JointState

        m = JointState()
        ns_to_stamp(self.stamp_ns, m.header.stamp)
        m.name = list(self.name)
        m.position = list(self.position)
        m.velocity = list(self.velocity)
        m.effort = list(self.effort)
        return m


class _Reader:
    __slots__ = ('data', 'o')

    def __init__(self, data: bytes) -> None:
        if len(data) < 4 or data[:4] != _ENCAP_LE:
            raise Rejected('rejected_encoding',
                           f'not little-endian CDR (header {bytes(data[:4]).hex()})')
        self.data = data
        self.o = 4

    def align(self, n: int) -> None:
        self.o += (-(self.o - 4)) % n

    def u32(self) -> int:
        self.align(4)
        v = _U32.unpack_from(self.data, self.o)[0]
        self.o += 4
        return v

    def string(self) -> str:
        n = self.u32()
        if n < 1 or self.o + n > len(self.data):
            raise Rejected('rejected_encoding', f'bad CDR string length {n}')
        s = self.data[self.o:self.o + n - 1].decode('utf8', 'replace')
        self.o += n
        return s

    def doubles(self) -> tuple[float, ...]:
        n = self.u32()
        if n:
            self.align(8)
        end = self.o + 8 * n
        if end > len(self.data):
            raise Rejected('rejected_encoding', f'CDR sequence of {n} doubles overruns the data')
        v = _struct.unpack_from(f'<{n}d', self.data, self.o)
        self.o = end
        return v


def decode_joint_state(data: bytes) -> JointStateData:
    """Parse the CDR bytes of any ``sensor_msgs/JointState`` (raise :class:`Rejected`)."""
    try:
        r = _Reader(data)
        sec, nsec = _STAMP.unpack_from(data, 4)
        r.o = 12
        r.string()  # frame_id
        names = [r.string() for _ in range(r.u32())]
        return JointStateData(sec * NS_PER_S + nsec, names, r.doubles(), r.doubles(),
                              r.doubles())
    except _struct.error as exc:
        raise Rejected('rejected_encoding', f'truncated JointState CDR: {exc}') from None


def encode_clock(stamp_ns: int) -> bytes:
    """CDR bytes of a ``rosgraph_msgs/Clock`` at ``stamp_ns``."""
    sec, nsec = divmod(int(stamp_ns), NS_PER_S)
    return _CLOCK.pack(_ENCAP_LE, sec, nsec)


def _leading_stamp_ns(data: Any, what: str) -> int:
    """Return the ``builtin_interfaces/Time`` a CDR message starts with (Clock, header), in ns."""
    data = bytes(data)
    if len(data) < 12 or data[:4] != _ENCAP_LE:
        raise Rejected('rejected_encoding', f'not a little-endian CDR {what}')
    sec, nsec = _STAMP.unpack_from(data, 4)
    return sec * NS_PER_S + nsec


def clock_ns(msg: Any) -> int:
    """Stamp (ns) of a ``rosgraph_msgs/Clock`` given as CDR bytes or as a message object."""
    if isinstance(msg, (bytes, bytearray, memoryview)):
        return _leading_stamp_ns(msg, 'Clock')
    return stamp_to_ns(msg.clock)


def header_stamp_ns(msg: Any) -> int:
    """Header stamp (ns) of a message with a leading ``std_msgs/Header`` (e.g. JointState).

    Takes CDR bytes (only the stamp is read: it is the first field), a message object or a
    :class:`JointStateData`; raises :class:`Rejected` for bytes that are not little-endian CDR.
    """
    if isinstance(msg, (bytes, bytearray, memoryview)):
        return _leading_stamp_ns(msg, 'message with a header')
    if isinstance(msg, JointStateData):
        return msg.stamp_ns
    return stamp_to_ns(msg.header.stamp)


_COMMAND_STRUCTS: dict[tuple[int, int], tuple[_struct.Struct, list[Any]]] = {}


def encode_command_cdr(values: Sequence[float], stamp_ns: int | None) -> bytes:
    """CDR bytes of the effort command :func:`encode_command` builds (same tag convention)."""
    n = len(values)
    if stamp_ns is None:
        key, label = (n, -1), b''
    else:
        sec, nsec = divmod(int(stamp_ns), NS_PER_S)
        label = f'joints@{sec}.{nsec:09d}'.encode() + b'\x00'
        key = (n, len(label))
    entry = _COMMAND_STRUCTS.get(key)
    if entry is None:
        lay = _Layout()
        if stamp_ns is None:
            lay.field('I', 4, 0)  # no dims
        else:
            lay.field('I', 4, 1)
            lay.field('I', 4, len(label))
            lay.fmt.append(f'{len(label)}s')
            lay.n_fields += 1
            lay.offset += len(label)
            lay.field('I', 4, n)  # size
            lay.field('I', 4, n)  # stride
        lay.field('I', 4, 0)  # data_offset
        lay.field('I', 4, n)
        if n:
            lay.field('d', 8, None, n)
        entry = (lay.build(), [])
        _COMMAND_STRUCTS[key] = entry
    st = entry[0]
    if stamp_ns is None:
        return _ENCAP_LE + st.pack(0, 0, n, *[float(v) for v in values])
    return _ENCAP_LE + st.pack(1, len(label), label, n, n, 0, n, *[float(v) for v in values])


def decode_command(msg: Any) -> tuple[tuple[float, ...], int | None]:
    """Return ``(values, tag_ns or None)`` of a command given as CDR bytes or a message.

    Raises :class:`Rejected`: ``rejected_encoding`` (truncated CDR) or ``rejected_tag`` (a
    malformed lockstep tag, :func:`fost_ros.stamps.parse_tag`).
    """
    if not isinstance(msg, (bytes, bytearray, memoryview)):
        return tuple(msg.data), command_stamp_ns(msg)
    data = bytes(msg)
    try:
        r = _Reader(data)
        tag: int | None = None
        ndim = r.u32()
        for i in range(ndim):
            label = r.string()
            r.u32()
            r.u32()
            if i == 0:
                tag = parse_tag(label)  # raises Rejected('rejected_tag') when malformed
        r.u32()  # data_offset
        return r.doubles(), tag
    except _struct.error as exc:
        raise Rejected('rejected_encoding', f'truncated Float64MultiArray CDR: {exc}') from None


def is_cdr(msg: Any) -> bool:
    """Return True for serialized message bytes (a raw subscription's or outlet's)."""
    return isinstance(msg, (bytes, bytearray, memoryview))
