"""The hand-written CDR codecs of the data path equal rclpy's own serializer, both ways."""

from __future__ import annotations

import math

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')

from fost_ros import cdr  # noqa: E402
from fost_ros.cdr import (  # noqa: E402
    JointStateCodec,
    clock_ns,
    decode_command,
    encode_clock,
    encode_command_cdr,
    header_stamp_ns,
)
from fost_ros.stamps import encode_command  # noqa: E402
from fost_ros.validation import Rejected  # noqa: E402
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402

LAYOUTS = [
    (['joint1', 'joint2', 'joint3'], 3, 3, ''),  # the plant's
    (['joint1', 'joint2', 'joint3'], 3, 0, ''),  # the reference node's
    (['a', 'bb', 'ccc', 'dddd'], 0, 4, 'base_link'),
    (['x'], 1, 1, 'abcdefg'),
    (['j1', 'j2'], 0, 0, ''),
]
STAMP = 1_234_567_890_123


def _message(names: list[str], pos: list[float], vel: list[float], eff: list[float],
             frame_id: str) -> JointState:
    m = JointState(name=names, position=pos, velocity=vel, effort=eff)
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(STAMP, 1_000_000_000)
    m.header.frame_id = frame_id
    return m


@pytest.mark.parametrize('names, nv, ne, frame_id', LAYOUTS)
def test_joint_state_codec_matches_rclpy(names: list[str], nv: int, ne: int, frame_id: str,
                                         monkeypatch: pytest.MonkeyPatch) -> None:
    """Our bytes deserialize in rclpy; rclpy's decode on the fast path; other layouts fall back.

    rclpy leaves alignment padding as garbage; another layout takes the generic parser and
    gives the same values.
    """
    rng = np.random.default_rng(len(names) + nv)
    pos, vel, eff = (rng.normal(size=n).tolist() for n in (len(names), nv, ne))
    codec = JointStateCodec(names, nv, ne, frame_id)
    ours = codec.encode(STAMP, pos, vel, eff)
    back = deserialize_message(ours, JointState)
    assert (list(back.name), list(back.position), list(back.velocity), list(back.effort)) == (
        names, pos, vel, eff)
    assert back.header.frame_id == frame_id and back.header.stamp.nanosec == STAMP % 10**9
    theirs = serialize_message(_message(names, pos, vel, eff, frame_id))
    slow: list[bytes] = []
    generic = cdr.decode_joint_state
    monkeypatch.setattr(cdr, 'decode_joint_state', lambda d: slow.append(d) or generic(d))
    for data in (ours, theirs):
        d = codec.decode(data)
        assert (d.stamp_ns, d.name, d.position, d.velocity, d.effort) == (
            STAMP, tuple(names), tuple(pos), tuple(vel), tuple(eff))
    assert not slow, 'a matching layout left the fast path'
    d = JointStateCodec([*names, 'other'], nv, ne).decode(theirs)
    assert len(slow) == 1 and d.name == tuple(names) and d.position == tuple(pos)
    assert header_stamp_ns(theirs) == STAMP


def test_joint_state_codec_refuses_bad_values() -> None:
    """Wrong lengths and non-numbers are a ValueError naming the problem, never bytes."""
    codec = JointStateCodec(['a'])
    with pytest.raises(ValueError, match='layout'):
        codec.encode(0, [1.0, 2.0], [0.0], [0.0])
    with pytest.raises(ValueError, match='numbers'):
        codec.encode(0, ['x'], [0.0], [0.0])
    with pytest.raises(Rejected):
        codec.decode(b'\x00\x01\x00\x00\x01')


@pytest.mark.parametrize('tag', [None, 0, 5_000_000, 3_000_000_001])
def test_command_and_clock_cdr_match_rclpy(tag: int | None) -> None:
    """Commands and /clock: our bytes deserialize to rclpy's message and back to the values."""
    values = [1.5, -0.0, math.pi]
    data = encode_command_cdr(values, tag)
    msg = deserialize_message(data, Float64MultiArray)
    ref = encode_command(values, tag)
    assert list(msg.data) == values and msg.layout.data_offset == 0
    assert [(d.label, d.size, d.stride) for d in msg.layout.dim] == [
        (d.label, d.size, d.stride) for d in ref.layout.dim]
    assert decode_command(serialize_message(ref)) == (tuple(values), tag)
    if tag is not None:
        clk = deserialize_message(encode_clock(tag), Clock)
        assert clk.clock.sec * 10**9 + clk.clock.nanosec == tag
        assert clock_ns(serialize_message(clk)) == tag
