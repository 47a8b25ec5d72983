"""``reference_time: stamp``: a trajectory sampled at each joint state's stamp, not the node clock.

The node runs on a ``/clock`` that never moves (a driver whose clock lags or is absent), so the
node clock says nothing about the states' times; the references reported on ``~/state`` must
still equal ``scipy.interpolate.CubicHermiteSpline`` at ``stamp - start``: a trajectory stamped
0 starts at the newest state's stamp, one with a header stamp starts there on the states'
clock, and one sent before any state is refused and counted.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')
from fost_controller.controller_node import ControllerNode  # noqa: E402
from fost_msgs.msg import ControllerState  # noqa: E402
from fost_ros.testing import NodeHarness  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from scipy.interpolate import CubicHermiteSpline  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint  # noqa: E402

pytestmark = pytest.mark.graph

JOINTS = ['joint1', 'joint2', 'joint3']
S = 1_000_000_000
RELIABLE = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
Q0 = np.array([0.1, -0.3, 0.2])


class StampHarness(NodeHarness):
    """A controller with ``reference_time: stamp`` on a frozen ``/clock``, and its inputs."""

    def __init__(self) -> None:
        super().__init__('reference_time_test_helper', executor='single')
        self.node = self.add(ControllerNode, {'use_sim_time': True, 'state_timeout': 0.0,
                                              'reference_time': 'stamp'})
        self.clock = self.helper.create_publisher(Clock, '/clock', RELIABLE)
        self.states = self.helper.create_publisher(JointState, '/joint_states', RELIABLE)
        self.traj = self.helper.create_publisher(JointTrajectory,
                                                 '/fost_controller/joint_trajectory', RELIABLE)
        self.reports: list[ControllerState] = []
        self.helper.create_subscription(ControllerState, '/fost_controller/state',
                                        self.reports.append, RELIABLE)
        assert self.spin_until(lambda: all(p.get_subscription_count() >= 1 for p in (
            self.clock, self.states, self.traj))
            and self.node.state_out.publisher.get_subscription_count() >= 1, 10.0)
        msg = Clock()
        msg.clock.sec = 1  # the node clock stays at 1 s for the whole test
        self.clock.publish(msg)
        assert self.spin_until(lambda: self.node.get_clock().now().nanoseconds == S)

    def state(self, ns: int, q: Sequence[float]) -> ControllerState:
        """Send a joint state stamped ``ns`` at ``q``; return the node's report of it."""
        msg = JointState(name=JOINTS, position=[float(v) for v in q])
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(ns, S)
        n = len(self.reports)
        self.states.publish(msg)
        assert self.spin_until(lambda: len(self.reports) > n)
        return self.reports[-1]

    def send(self, times: Sequence[float], pos: np.ndarray, stamp_ns: int) -> None:
        """Publish a trajectory through ``pos`` at ``times`` (s), header stamp ``stamp_ns``."""
        msg = JointTrajectory(joint_names=list(JOINTS))
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, S)
        for t, p in zip(times, pos, strict=True):
            pt = JointTrajectoryPoint(positions=[float(v) for v in p])
            pt.time_from_start.sec, pt.time_from_start.nanosec = divmod(round(t * S), S)
            msg.points.append(pt)
        self.traj.publish(msg)


@pytest.fixture
def h() -> Iterator[StampHarness]:
    """Yield a harness, closed at teardown."""
    harness = StampHarness()
    yield harness
    harness.close()


def _refs(rep: ControllerState) -> list[float]:
    return [j.reference for j in rep.joints]


def test_trajectory_sampled_at_state_stamps(h: StampHarness) -> None:
    """References equal the spline at stamp - start while the node clock stands still."""
    h.send([0.5], np.array([Q0 + 0.1]), 0)  # before any state: refused
    assert h.spin_until(lambda: h.node.counters['rejected_trajectory_no_state'] == 1)
    assert h.state(50 * S, Q0).reference_source == 'first_state'
    pos = np.array([[0.3, -0.1, 0.2], [0.4, 0.0, -0.2]])
    h.send([0.0, 0.4], pos, 0)  # stamp 0: starts at the newest state's stamp, 50 s
    assert h.spin_until(lambda: h.node.counters['trajectories'] == 1)
    # velocities absent: finite differences inside, 0 at the last point (the node's rule)
    spline = CubicHermiteSpline([0.0, 0.4], pos, np.zeros((2, 3)), axis=0)
    for t in (0.001, 0.1, 0.25, 0.399):
        rep = h.state(50 * S + round(t * S), Q0)
        assert rep.reference_source == 'trajectory', t
        np.testing.assert_allclose(_refs(rep), spline(t), rtol=0, atol=1e-9)
    # a header stamp on the states' clock: held until then, started there
    later = np.array([[0.0, 0.0, 0.0], [0.2, 0.2, 0.2]])
    h.send([0.0, 1.0], later, 60 * S)
    assert h.spin_until(lambda: h.node.counters['trajectories'] == 2)
    assert h.state(55 * S, Q0).reference_source == 'trajectory_end'
    second = CubicHermiteSpline([0.0, 1.0], later, np.zeros((2, 3)), axis=0)
    rep = h.state(60 * S + round(0.3 * S), Q0)
    assert rep.reference_source == 'trajectory'
    np.testing.assert_allclose(_refs(rep), second(0.3), rtol=0, atol=1e-9)
    assert h.node.get_clock().now().nanoseconds == S  # the node clock never moved
