"""The state publisher node: latched URDF, /tf CDR per joint state, configuration errors.

In a private rclpy Context (:class:`fost_ros.testing.NodeHarness`). ``/tf`` itself is only
published where ``tf2_msgs`` is installed; the bytes the node would publish
(:meth:`StatePublisherNode.tf_cdr`) are checked everywhere against the link tips of
:func:`arm_sim.dynamics.link_tip_positions`.
"""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')

from arm_sim.dynamics import ArmParams, link_tip_positions  # noqa: E402
from arm_sim.state_publisher_node import StatePublisherNode  # noqa: E402
from fost_ros.qos import QOS_LATCHED  # noqa: E402
from fost_ros.testing import NodeHarness  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import String  # noqa: E402

URDF = Path(__file__).resolve().parents[1] / 'urdf' / 'three_link_arm.urdf'


@pytest.fixture
def harness():
    """Yield a NodeHarness, closed at teardown."""
    h = NodeHarness()
    yield h
    h.close()


def test_description_is_latched_for_a_late_subscriber(harness: NodeHarness) -> None:
    """A subscriber created after the node gets the URDF text once (transient local)."""
    harness.add(StatePublisherNode)
    harness.spin_for(0.2)
    got: list[str] = []
    harness.helper.create_subscription(String, '/robot_description',
                                       lambda m: got.append(m.data), QOS_LATCHED)
    assert harness.spin_until(lambda: bool(got), 5.0)
    assert got == [URDF.read_text()]


def test_tf_bytes_place_frames_at_link_tips(harness: NodeHarness) -> None:
    """The /tf CDR of a joint state has link2/link3/tool0 at the link tips (1e-12 m)."""
    node = harness.add(StatePublisherNode)
    q = [0.7, -1.9, 2.6]
    m = JointState(name=['joint1', 'joint2', 'joint3'], position=q)
    m.header.stamp.sec, m.header.stamp.nanosec = 3, 250_000_000
    data = node.tf_cdr(m)
    # parse: count, then per transform: stamp, frame, child, 7 doubles (8-aligned from byte 4)
    (n,) = struct.unpack_from('<I', data, 4)
    off, frames = 8, []
    for _ in range(n):
        off += -(off - 4) % 4
        sec, nsec = struct.unpack_from('<iI', data, off)
        off += 8
        names = []
        for _ in range(2):
            off += -(off - 4) % 4
            (ln,) = struct.unpack_from('<I', data, off)
            names.append(data[off + 4:off + 3 + ln].decode())
            off += 4 + ln
        off += -(off - 4) % 8
        frames.append((sec, nsec, *names, struct.unpack_from('<7d', data, off)))
        off += 56
    assert off == len(data) and [(f[0], f[1]) for f in frames] == [(3, 250_000_000)] * 4
    pos, ang, last = np.zeros(2), 0.0, 'base_link'
    origins = {}
    for _s, _ns, parent, child, (x, y, z, qx, qy, qz, qw) in frames:  # a chain, in order
        assert parent == last and (qx, qy, z) == (0.0, 0.0, 0.0)
        c, s = np.cos(ang), np.sin(ang)
        pos = pos + np.array([c * x - s * y, s * x + c * y])
        last = child
        ang += 2 * np.arctan2(qz, qw)
        origins[child] = pos
    tips = link_tip_positions(np.array(q), ArmParams())
    np.testing.assert_allclose([origins['link2'], origins['link3'], origins['tool0']], tips,
                               rtol=0, atol=1e-12)


@pytest.mark.parametrize('overrides,needle', [
    ({'robot_description_file': '/nonexistent.urdf'}, 'robot_description_file'),
    ({'decimation': 0}, 'decimation')])
def test_bad_parameters_refused(harness: NodeHarness, overrides: dict, needle: str) -> None:
    """A missing URDF or decimation < 1 is a configuration error naming the parameter."""
    with pytest.raises(Exception, match=needle):
        harness.add(StatePublisherNode, overrides)
