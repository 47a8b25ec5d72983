"""fost_msgs: the generated messages cross a real rclpy/DDS connection between two processes."""

from __future__ import annotations

import subprocess
import sys
import textwrap
import time

import pytest

rclpy = pytest.importorskip('rclpy')
from fost_msgs.msg import ControllerState, JointControllerState, NodeCounters  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402

PUBLISHER = textwrap.dedent('''
    import sys, time
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from fost_msgs.msg import ControllerState, JointControllerState
    rclpy.init()
    node = rclpy.create_node('fost_msgs_test_publisher')
    pub = node.create_publisher(ControllerState, 'fost_msgs_test/state',
                                QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE))
    deadline = time.monotonic() + float(sys.argv[1])
    cycle = 0
    while time.monotonic() < deadline:
        msg = ControllerState(controller_type='fostfpid', cycle=cycle)
        msg.header.stamp.sec = cycle
        msg.header.stamp.nanosec = 1000 * cycle
        msg.joints = [JointControllerState(name=f'joint{i + 1}', reference=0.5 * i, alpha=0.25,
                                           effort=-200.0 + i, fuzzy_e=1.0, fuzzy_de=-1.0)
                      for i in range(3)]
        pub.publish(msg)
        cycle += 1
        time.sleep(0.01)
    node.destroy_node()
    rclpy.shutdown()
''')


def test_controller_state_crosses_processes() -> None:
    """A ControllerState published by another process arrives intact (every field, in order)."""
    context = rclpy.Context()
    rclpy.init(context=context)
    received: list[ControllerState] = []
    proc = subprocess.Popen([sys.executable, '-c', PUBLISHER, '8.0'])
    try:
        node = rclpy.create_node('fost_msgs_test_subscriber', context=context)
        node.create_subscription(ControllerState, 'fost_msgs_test/state', received.append,
                                 QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE))
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        deadline = time.monotonic() + 8.0
        while len(received) < 20 and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        executor.shutdown()
        node.destroy_node()
    finally:
        proc.terminate()
        proc.wait(timeout=10)
        rclpy.shutdown(context=context)
    assert len(received) >= 20, f'only {len(received)} messages arrived'
    cycles = [m.cycle for m in received]
    assert cycles == sorted(cycles), 'messages arrived out of order'
    for msg in received:
        assert msg.controller_type == 'fostfpid'
        assert msg.header.stamp.sec == msg.cycle
        assert msg.header.stamp.nanosec == 1000 * msg.cycle
        assert [j.name for j in msg.joints] == ['joint1', 'joint2', 'joint3']
        assert [j.reference for j in msg.joints] == [0.0, 0.5, 1.0]
        assert [j.effort for j in msg.joints] == [-200.0, -199.0, -198.0]
        assert all(j.alpha == 0.25 and j.fuzzy_e == 1.0 and j.fuzzy_de == -1.0
                   for j in msg.joints)


def test_message_definitions_are_introspectable() -> None:
    """The generated classes expose the documented fields with the documented types."""
    fields = JointControllerState.get_fields_and_field_types()
    for name in ('name', 'reference', 'measured', 'error', 'error_derivative', 'fuzzy_e',
                 'fuzzy_de', 'layer1_output', 'alpha', 'integral', 'effort_unsaturated',
                 'effort'):
        assert name in fields
    assert fields['name'] == 'string'
    assert fields['alpha'] == 'double'
    assert ControllerState.get_fields_and_field_types()['joints'] == (
        'sequence<fost_msgs/JointControllerState>')
    counters = NodeCounters(names=['accepted'], values=[3])
    assert list(counters.values) == [3]
