"""ControllerNode with real rclpy, in-process: a private Context, one executor, a helper node.

The helper publishes JointState measurements (``/joint_states``) and references
(``/reference``) with stamps ``t_k = k h`` to a controller set up as the lockstep graphs set it
(``lockstep`` true, ``reference_mode`` paired, unless a test says otherwise) and listens on
``/fost_controller/commands`` and ``/fost_controller/state``. Every expected command is
computed independently in the test with the core's second implementation
(``FostController(..., backend='numpy')``, stepped with the same inputs) and clipped to
``effort_limit``; the node runs the numba-kernel backend.
Parameters are changed from the helper through ``rclpy.parameter_client.AsyncParameterClient``,
as ``ros2 param set`` would. The in-process (composition) path is driven through the node's
handlers and ``Outlet`` sinks, without DDS.

Input loss: with ``state_timeout`` 0.3 s and ``timeout_rate`` 20 Hz the tests starve the node
(no state, frozen stamps with and without lockstep) and check the untagged commands of
``timeout_policy`` (zero, hold, none) by their reception times, the ``~/state`` report, the
resumption on fresh input; a paired reference that stops is replaced by its last point, held
(the states keep being answered, no zero torque). A controller process (``python -m
fost_controller.controller_node``, deployment defaults, no reference: it holds the first
measured position) is sent SIGTERM and must publish a final zero command.
"""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')
import yaml  # noqa: E402
from fost_controller.controller_node import (  # noqa: E402
    GAIN_PARAMETERS,
    WIRABLE_INPUTS,
    ControllerNode,
)
from fost_controller.core.arm_model import ArmModel  # noqa: E402
from fost_controller.core.computed_torque import (  # noqa: E402
    ComputedTorqueConfig,
    ComputedTorqueController,
)
from fost_controller.core.controllers import (  # noqa: E402
    GAIN_MAX,
    ControllerConfig,
    FostController,
    JointGains,
)
from fost_controller.core.gains import DEFAULT_GAINS  # noqa: E402
from fost_controller.core.pid import PidConfig, PidController  # noqa: E402
from fost_controller.input_loss import CHECK_PERIOD_MAX, check_period  # noqa: E402
from fost_controller.input_watchdog import InputWatchdog, policy_command  # noqa: E402
from fost_msgs.msg import ControllerState, NodeCounters  # noqa: E402
from fost_ros.stamps import command_stamp_ns  # noqa: E402
from fost_ros.testing import NodeHarness  # noqa: E402
from rclpy.exceptions import InvalidParameterValueException  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.parameter_client import AsyncParameterClient  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

pytestmark = pytest.mark.graph

JOINTS = ('joint1', 'joint2', 'joint3')
H_NS = 1_000_000  # h = 1 ms
CONFIG_YAML = Path(__file__).resolve().parents[1] / 'config' / 'controller.yaml'
RCLPY_OWN = ('use_sim_time', 'start_type_description_service')
STATE_FIELDS = ('error', 'error_derivative', 'fuzzy_e', 'fuzzy_de', 'layer1_output', 'alpha',
                'integral', 'effort_unsaturated')
RELIABLE = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)


def oracle(gains: Sequence[JointGains] = DEFAULT_GAINS, ctype: str = 'fostfpid') -> FostController:
    """Return an independent controller (numpy reference backend) predicting the node."""
    return FostController(ControllerConfig(controller_type=ctype), gains, backend='numpy')


def own_parameters(node: ControllerNode) -> list[str]:
    """Return the node's own parameters (not rclpy's, not the QoS overrides)."""
    names = node.list_parameters([], 0).names
    return [n for n in names if n not in RCLPY_OWN and not n.startswith('qos_overrides.')]


def inputs(k: int, n: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """Return reference and measurement of step k: smooth r, a varying tracking error."""
    t = k * 1e-3
    r = np.sin(0.2 * np.pi * t - np.pi / 4 * np.arange(n))
    y = r - np.array([0.02, -0.015, 0.01])[:n] * (1.0 + 0.3 * np.cos(7.0 * k))
    return r, y


def joint_state(ns: int, values: Sequence[float], names: Sequence[str] = JOINTS) -> JointState:
    """Return a JointState stamped ``ns`` with the given positions (no velocity)."""
    msg = JointState(name=list(names), position=[float(v) for v in values])
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(ns, 1_000_000_000)
    return msg


class Harness(NodeHarness):
    """A controller node and a helper node on one executor in a private Context."""

    def __init__(self, overrides: dict[str, Any] | None = None) -> None:
        super().__init__('controller_test_helper', executor='single')
        self.node = self.add(ControllerNode, {'lockstep': True, 'reference_mode': 'paired',
                                              **(overrides or {})})
        self.state_pub = self.helper.create_publisher(JointState, '/joint_states', RELIABLE)
        self.ref_pub = self.helper.create_publisher(JointState, '/reference', RELIABLE)
        self.commands: list[tuple[int | None, list[float]]] = []
        self.command_times: list[float] = []  # time.monotonic() at reception
        self.states: list[ControllerState] = []
        self.counters: list[NodeCounters] = []
        self.helper.create_subscription(Float64MultiArray, '/fost_controller/commands',
                                        self._on_command, RELIABLE)
        self.helper.create_subscription(ControllerState, '/fost_controller/state',
                                        self.states.append, RELIABLE)
        self.helper.create_subscription(
            NodeCounters, '/fost_controller/counters', self.counters.append,
            QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL))
        self.params = AsyncParameterClient(self.helper, 'fost_controller')
        ok = self.spin_until(lambda: (
            self.state_pub.get_subscription_count() >= 1
            and self.ref_pub.get_subscription_count() >= 1
            and self.node.commands_out.publisher.get_subscription_count() >= 1
            and self.node.state_out.publisher.get_subscription_count() >= 1), 10.0)
        assert ok, 'discovery between the helper and the controller did not complete'

    def _on_command(self, msg: Float64MultiArray) -> None:
        self.command_times.append(time.monotonic())
        self.commands.append((command_stamp_ns(msg), list(msg.data)))

    def send(self, k: int, y: Sequence[float], r: Sequence[float],
             names: Sequence[str] = JOINTS, ref_names: Sequence[str] = JOINTS) -> None:
        """Publish the measurement and the reference of step k."""
        self.state_pub.publish(joint_state(k * H_NS, y, names))
        self.ref_pub.publish(joint_state(k * H_NS, r, ref_names))

    def cycle(self, k: int, y: Sequence[float], r: Sequence[float],
              **names: Sequence[str]) -> tuple[int | None, list[float]]:
        """Send step k and return the command that answers it."""
        n = len(self.commands)
        self.send(k, y, r, **names)
        assert self.spin_until(lambda: len(self.commands) > n), f'no command for step {k}'
        assert len(self.commands) == n + 1
        return self.commands[-1]

    def set(self, *params: Parameter, atomic: bool = False) -> list[Any]:
        """Set parameters through the parameter services; return the SetParametersResults."""
        assert self.params.wait_for_services(timeout_sec=5.0)
        if atomic:
            future = self.params.set_parameters_atomically(list(params))
        else:
            future = self.params.set_parameters(list(params))
        self.executor.spin_until_future_complete(future, timeout_sec=5.0)
        response = future.result()
        return [response.result] if atomic else list(response.results)

    def get(self, *names: str) -> list[Any]:
        """Return the current values of the node's parameters (read directly)."""
        return [self.node.get_parameter(n).value for n in names]

    def latest_counters(self) -> dict[str, int]:
        """Ask the node to publish ~/counters now and return the received values."""
        n = len(self.counters)
        self.node.publish_counters()
        assert self.spin_until(lambda: len(self.counters) > n)
        msg = self.counters[-1]
        return dict(zip(msg.names, msg.values, strict=True))


@pytest.fixture
def make_harness() -> Iterator[Callable[..., Harness]]:
    """Build harnesses (with parameter overrides); all are closed at teardown."""
    made: list[Harness] = []

    def make(**overrides: Any) -> Harness:
        made.append(Harness(overrides))
        return made[-1]

    yield make
    for h in made:
        h.close()


def expected_step(ctrl: FostController, k: int, limit: float = 200.0) -> tuple[Any, np.ndarray]:
    """Step the oracle with the inputs of step k; return (result, clipped command)."""
    r, y = inputs(k)
    res = ctrl.step(r, y)
    return res, np.clip(res.u, -limit, limit)


# ------------------------------------------------------------------------------ data path
def test_paired_cycle_matches_core(make_harness: Callable[..., Harness]) -> None:
    """Paired state+reference give tagged commands and ControllerStates equal to the core's."""
    h = make_harness(effort_limit=3.0)
    ref = oracle()
    clipped_any = False
    for k in range(6):
        r, y = inputs(k)
        tag, data = h.cycle(k, y, r)
        res, u = expected_step(ref, k, limit=3.0)
        assert tag == k * H_NS
        np.testing.assert_allclose(data, u, rtol=0, atol=1e-12)
        clipped_any |= bool(np.any(np.abs(res.u) > 3.0))
    assert clipped_any, 'choose inputs that exercise the effort limit'
    assert h.spin_until(lambda: len(h.states) == 6)
    ref2 = oracle()
    for k, st in enumerate(h.states):
        r, y = inputs(k)
        res = ref2.step(r, y)
        assert (st.header.stamp.sec, st.header.stamp.nanosec) == (0, k * H_NS)
        assert st.controller_type == 'fostfpid' and st.cycle == k
        assert [j.name for j in st.joints] == list(JOINTS)
        for i, j in enumerate(st.joints):
            assert j.reference == r[i] and j.measured == y[i]
            got = [getattr(j, f) for f in STATE_FIELDS]
            np.testing.assert_allclose(got, res.array[:, i], rtol=0, atol=1e-12)
            assert j.effort == pytest.approx(np.clip(res.u[i], -3.0, 3.0), abs=1e-12)
    assert h.node.counters['cycles'] == 6


def test_shuffled_names_keep_joint_order(make_harness: Callable[..., Harness]) -> None:
    """JointState names in any order are mapped: the command keeps the ``joints`` order."""
    h = make_harness()
    ref = oracle()
    perm_y, perm_r = [2, 0, 1], [1, 2, 0]
    for k in range(3):
        r, y = inputs(k)
        _, data = h.cycle(k, y[perm_y], r[perm_r], names=[JOINTS[i] for i in perm_y],
                          ref_names=[JOINTS[i] for i in perm_r])
        _, u = expected_step(ref, k)
        np.testing.assert_allclose(data, u, rtol=0, atol=1e-12)
    assert h.spin_until(lambda: len(h.states) == 3)
    assert [j.name for j in h.states[-1].joints] == list(JOINTS)
    np.testing.assert_array_equal([j.measured for j in h.states[-1].joints], inputs(2)[1])


def test_invalid_states_rejected_and_counted(make_harness: Callable[..., Harness]) -> None:
    """NaN, wrong-length, unknown/duplicate/missing names are counted, never acted on."""
    h = make_harness()
    r, y = inputs(0)
    bad = [
        joint_state(0, [y[0], math.nan, y[2]]),
        joint_state(0, [y[0], math.inf, y[2]]),
        joint_state(0, y[:2]),
        joint_state(0, y, ['joint1', 'joint2', 'joint4']),
        joint_state(0, y, ['joint1', 'joint1', 'joint3']),
        joint_state(0, y[:2], ['joint1', 'joint2']),
    ]
    h.ref_pub.publish(joint_state(0, r))
    for msg in bad:
        h.state_pub.publish(msg)
    h.ref_pub.publish(joint_state(1, [math.nan, 0.0, 0.0]))  # a bad reference too
    assert h.spin_until(lambda: h.node.counters['rejected_nonfinite'] == 2
                        and h.node.counters['rejected_reference_nonfinite'] == 1)
    h.spin_for(0.2)
    assert h.commands == [] and h.states == []
    c = h.latest_counters()
    assert (c['rejected_nonfinite'], c['rejected_length'], c['rejected_names']) == (2, 1, 3)
    assert c['rejected_reference_nonfinite'] == 1 and c['cycles'] == 0
    assert 'rejected_' in h.counters[-1].last_rejection
    # the controller was not stepped: the first valid pair gives a fresh controller's command
    h.state_pub.publish(joint_state(0, y))
    assert h.spin_until(lambda: len(h.commands) == 1)
    np.testing.assert_allclose(h.commands[0][1], expected_step(oracle(), 0)[1], atol=1e-12)


def test_undecodable_bytes_rejected_and_counted(make_harness: Callable[..., Harness]) -> None:
    """Bytes that are not JointState CDR, on either input, are counted and never acted on."""
    h = make_harness()
    for junk in (b'', b'\x00\x01\x00\x00\x01', b'\x01\x00\x00\x00' + bytes(40)):
        h.node.on_joint_state(junk)
        h.node.on_reference(junk)
    h.spin_for(0.1)
    c = h.node.counters
    assert c['rejected_encoding'] == 3 and c['rejected_reference_encoding'] == 3
    assert c['cycles'] == 0 and h.commands == []


def test_repeated_stamp_resends_same_command(make_harness: Callable[..., Harness]) -> None:
    """A repeated stamp is answered with the same command, without a step; older is stale."""
    h = make_harness()
    ref = oracle()
    r0, y0 = inputs(0)
    first = h.cycle(0, y0, r0)
    for _ in range(2):  # the plant re-publishes state 0 until it is answered
        n = len(h.commands)
        h.state_pub.publish(joint_state(0, y0 + 0.05))  # even with other values
        assert h.spin_until(lambda n=n: len(h.commands) == n + 1)
        assert h.commands[-1] == first
    expected_step(ref, 0)
    r1, y1 = inputs(1)
    tag, data = h.cycle(1, y1, r1)
    assert tag == H_NS
    np.testing.assert_allclose(data, expected_step(ref, 1)[1], rtol=0, atol=1e-12)
    n = len(h.commands)
    h.send(0, y0, r0)  # older than the last answered stamp
    assert h.spin_until(lambda: h.node.counters['stale_stamps'] == 2)
    h.spin_for(0.1)
    assert len(h.commands) == n
    c = h.node.counters
    assert c['cycles'] == 2 and c['repeated_states'] == 2 and c['commands'] == 4


# ------------------------------------------------------------------------------ parameters
def test_gain_change_takes_effect_next_cycle(make_harness: Callable[..., Harness]) -> None:
    """An atomic multi-gain set applies at one cycle boundary and keeps the error history."""
    h = make_harness()
    ref, unchanged = oracle(), oracle()
    for k in range(3):
        r, y = inputs(k)
        h.cycle(k, y, r)
        expected_step(ref, k)
        expected_step(unchanged, k)
    results = h.set(Parameter('joint2.kp', value=120.0), Parameter('joint2.mu', value=0.3),
                    Parameter('joint3.kupi', value=400.0), atomic=True)
    assert results[0].successful, results[0].reason
    assert h.get('joint2.kp', 'joint2.mu', 'joint3.kupi') == [120.0, 0.3, 400.0]
    g = DEFAULT_GAINS
    ref.set_gains(1, JointGains(120.0, g[1].kd, g[1].kupd, g[1].kupi, 0.3, g[1].lam))
    ref.set_gains(2, JointGains(g[2].kp, g[2].kd, g[2].kupd, 400.0, g[2].mu, g[2].lam))
    for k in range(3, 5):
        r, y = inputs(k)
        _, data = h.cycle(k, y, r)
        _, u = expected_step(ref, k)
        _, u_old = expected_step(unchanged, k)
        np.testing.assert_allclose(data, u, rtol=0, atol=1e-12)
        assert data[0] == pytest.approx(u_old[0], abs=1e-12)  # joint1 untouched
        assert np.all(np.abs(np.asarray(data[1:]) - u_old[1:]) > 1e-6)


def test_invalid_gain_values_rejected(make_harness: Callable[..., Harness]) -> None:
    """Negative, out-of-range, NaN and wrong-type values are refused with a reason; no change."""
    h = make_harness()
    before = h.get(*(f'joint1.{s}' for s in GAIN_PARAMETERS), 'effort_limit')
    cases = [
        Parameter('joint1.kp', value=-1.0),
        Parameter('joint1.mu', value=1.5),
        Parameter('joint1.kd', value=math.nan),
        Parameter('joint1.kupd', value=math.inf),
        Parameter('joint1.kp', value='fast'),
        Parameter('joint1.lambda', value=1.0000005),  # inside rclpy's tolerance: the core says no
        Parameter('effort_limit', value=0.0),
    ]
    results = h.set(*cases)
    for p, res in zip(cases, results, strict=True):
        assert not res.successful, p.name
        assert res.reason, p.name
    assert 'joint1.kp' in results[0].reason and 'joint1.mu' in results[1].reason
    assert results[5].reason.startswith('joint1.lambda=1.0000005: lam must be')
    assert results[6].reason.startswith('effort_limit=0.0: ')
    # atomic: one bad value rejects the whole set
    res = h.set(Parameter('joint1.kp', value=10.0), Parameter('joint1.mu', value=-0.1),
                atomic=True)[0]
    assert not res.successful
    assert h.get(*(f'joint1.{s}' for s in GAIN_PARAMETERS), 'effort_limit') == before
    r, y = inputs(0)
    _, data = h.cycle(0, y, r)
    np.testing.assert_allclose(data, expected_step(oracle(), 0)[1], rtol=0, atol=1e-12)
    assert h.latest_counters()['param_rejections'] == len(cases) + 1


def test_integer_for_double_is_converted_and_logged(
        make_harness: Callable[..., Harness]) -> None:
    """An integer set on a double gain (what `ros2 param set ... 250` sends) is taken as 250.0."""
    h = make_harness()
    logged: list[str] = []
    info = h.node.get_logger().info
    h.node.get_logger().info = lambda msg, **kw: (logged.append(msg), info(msg, **kw))[1]
    res = h.set(Parameter('joint1.kp', value=250))
    assert res[0].successful, res[0].reason
    value = h.node.get_parameter('joint1.kp')
    assert value.value == 250.0 and value.type_ == Parameter.Type.DOUBLE
    assert any(f'joint1.kp {DEFAULT_GAINS[0].kp!r} -> 250.0' in m for m in logged), logged
    assert not h.set(Parameter('memory', value=50))[0].successful  # still read-only
    ref = oracle([JointGains(250.0, *[getattr(DEFAULT_GAINS[0], f) for f in
                                      ('kd', 'kupd', 'kupi', 'mu', 'lam')])] + list(
                     DEFAULT_GAINS[1:]))
    r, y = inputs(0)
    _, data = h.cycle(0, y, r)
    np.testing.assert_allclose(data, expected_step(ref, 0)[1], rtol=0, atol=1e-12)


def test_read_only_and_unknown_parameters_rejected(make_harness: Callable[..., Harness]) -> None:
    """Structural parameters are read-only at run time; undeclared names are refused."""
    h = make_harness()
    cases = [Parameter('h', value=0.002), Parameter('memory', value=50),
             Parameter('controller_type', value='fofpid'),
             Parameter('joints', value=['a', 'b', 'c']),
             Parameter('reference_topic', value='/other')]
    for p, res in zip(cases, h.set(*cases), strict=True):
        assert not res.successful and 'read-only' in res.reason, p.name
    res = h.set(Parameter('joint9.kp', value=1.0))[0]
    assert not res.successful and 'undeclared' in res.reason
    assert h.get('h', 'memory', 'controller_type') == [1e-3, 100, 'fostfpid']
    assert h.node.counters['param_rejections'] == len(cases) + 1


def test_descriptors_state_ranges_and_units(make_harness: Callable[..., Harness]) -> None:
    """Every parameter is described; gain ranges mirror JointGains; structure is read-only."""
    h = make_harness()
    own = own_parameters(h.node)
    for name in own:
        d = h.node.describe_parameter(name)
        assert d.description, name
        assert d.read_only == (name in ('controller_type', 'joints', 'h', 'memory',
                                        'alpha_integral', 'gl_scheme', 'reference_topic',
                                        'reference_mode', 'reference_time', 'busy_poll',
                                        'robot_description', 'robot_description_file',
                                        'allowed_writers',
                                        'auth_key_file', 'writer_policy')), name
    for j in JOINTS:
        for s in ('kp', 'kd', 'kupd', 'kupi'):
            fr = h.node.describe_parameter(f'{j}.{s}').floating_point_range[0]
            assert (fr.from_value, fr.to_value) == (0.0, GAIN_MAX)
            assert '(' in h.node.describe_parameter(f'{j}.{s}').description  # units
        for s in ('mu', 'lambda'):
            fr = h.node.describe_parameter(f'{j}.{s}').floating_point_range[0]
            assert (fr.from_value, fr.to_value) == (0.0, 1.0)
    assert 'N*m' in h.node.describe_parameter('effort_limit').description
    assert h.node.describe_parameter('memory').integer_range[0].from_value == 1


# ------------------------------------------------------------------------------ services, watchdog
def test_reset_service_clears_history(make_harness: Callable[..., Harness]) -> None:
    """~/reset clears the history: the next command equals a fresh controller's first one."""
    h = make_harness()
    for k in range(4):
        r, y = inputs(k)
        h.cycle(k, y, r)
    client = h.helper.create_client(Trigger, '/fost_controller/reset')
    assert client.wait_for_service(timeout_sec=5.0)
    future = client.call_async(Trigger.Request())
    h.executor.spin_until_future_complete(future, timeout_sec=5.0)
    resp = future.result()
    assert resp.success and 'histories' in resp.message and 'was 4' in resp.message
    r, y = inputs(4)
    fresh = oracle()
    res = fresh.step(r, y)
    tag, data = h.cycle(4, y, r)
    assert tag == 4 * H_NS
    np.testing.assert_allclose(data, np.clip(res.u, -200, 200), rtol=0, atol=1e-12)
    assert h.spin_until(lambda: len(h.states) == 5)
    assert h.states[-1].cycle == 0


def test_policy_none_trips_silently_and_recovers(make_harness: Callable[..., Harness]) -> None:
    """timeout_policy none: a trip counts, sends nothing; control resumes with the history."""
    h = make_harness(state_timeout=0.3, timeout_policy='none')
    ref = oracle()
    for k in range(2):
        r, y = inputs(k)
        h.cycle(k, y, r)
        expected_step(ref, k)
    r2, _ = inputs(2)
    h.ref_pub.publish(joint_state(2 * H_NS, r2))  # a reference alone: waits for its state
    n = len(h.commands)
    assert h.spin_until(lambda: h.node.counters['watchdog_trips'] == 1, 2.0)
    h.spin_for(0.5)  # well past the timeout: still one trip, no commands
    assert len(h.commands) == n
    assert h.latest_counters()['watchdog_trips'] == 1
    # the waiting reference was discarded at the trip: state 2 alone is not answered
    r2, y2 = inputs(2)
    h.state_pub.publish(joint_state(2 * H_NS, y2))
    h.spin_for(0.1)
    assert len(h.commands) == n
    h.ref_pub.publish(joint_state(2 * H_NS, r2))
    assert h.spin_until(lambda: len(h.commands) == n + 1)
    np.testing.assert_allclose(h.commands[-1][1], expected_step(ref, 2)[1], rtol=0, atol=1e-12)
    assert h.node.counters['watchdog_trips'] == 1


# ------------------------------------------------------------------------------ input loss
TIMEOUT = 0.3  # state_timeout of the loss tests (s)
RATE = 20.0  # timeout_rate of the loss tests (Hz): one period = 50 ms
#: Delivery of a message through DDS to the helper plus the harness's 10 ms spin slices.
DELIVERY = 0.05
ZERO = [0.0, 0.0, 0.0]


def loss_harness(make_harness: Callable[..., Harness], **kw: Any) -> Harness:
    """Return a harness whose controller trips after TIMEOUT and publishes at RATE."""
    return make_harness(state_timeout=TIMEOUT, timeout_rate=RATE, **kw)


def run_cycles(h: Harness, ref: FostController, ks: range) -> list[float]:
    """Run cycles ``ks`` (checked against the oracle); return the send time of the last state."""
    t_send = 0.0
    for k in ks:
        r, y = inputs(k)
        t_send = time.monotonic()
        _, data = h.cycle(k, y, r)
        np.testing.assert_allclose(data, expected_step(ref, k)[1], rtol=0, atol=1e-12)
    return t_send


def loss_commands(h: Harness, start: int) -> list[tuple[int | None, list[float]]]:
    """Return the commands received from index ``start`` on."""
    return h.commands[start:]


def test_starved_controller_publishes_zero_and_resumes(
        make_harness: Callable[..., Harness]) -> None:
    """No state: untagged zeros within state_timeout + 1 period, at the rate; input resumes."""
    h = loss_harness(make_harness)
    ref = oracle()
    t_last = run_cycles(h, ref, range(3))
    n = len(h.commands)
    assert h.spin_until(lambda: len(h.commands) > n, 2.0), 'no command after the inputs stopped'
    first = h.command_times[n] - t_last
    assert TIMEOUT <= first <= TIMEOUT + 1.0 / RATE + DELIVERY, first
    h.spin_for(0.5)
    got = loss_commands(h, n)
    assert all(c == (None, ZERO) for c in got)
    span = h.command_times[-1] - h.command_times[n]
    assert 0.6 * RATE * span <= len(got) - 1 <= RATE * span + 2, (len(got), span)
    c = h.latest_counters()
    assert c['watchdog_trips'] == 1 and c['timeout_commands'] >= len(got)
    assert h.spin_until(lambda: any(s.header.frame_id for s in h.states))
    loss = [s for s in h.states if s.header.frame_id][-1]
    assert 'zero' in loss.header.frame_id and 'no valid joint state' in loss.header.frame_id
    assert [j.effort for j in loss.joints] == ZERO and loss.cycle == 3
    # fresh input: normal control with the history kept (the oracle saw no gap either)
    m = len(h.commands)
    r, y = inputs(3)
    h.send(3, y, r)
    assert h.spin_until(lambda: any(c[0] == 3 * H_NS for c in h.commands[m:]))
    k = next(i for i in range(m, len(h.commands)) if h.commands[i][0] == 3 * H_NS)
    np.testing.assert_allclose(h.commands[k][1], expected_step(ref, 3)[1], rtol=0, atol=1e-12)
    h.spin_for(TIMEOUT / 2)  # well inside the timeout: no loss command after the answer
    assert h.commands[k + 1:] == []
    assert h.node.counters['cycles'] == 4


@pytest.mark.parametrize('timeout, rate, period', [
    (1.0, 1000.0, CHECK_PERIOD_MAX),  # the defaults: checks at 100 Hz, loss commands at 1 kHz
    (0.05, 1000.0, 0.005),  # a short timeout: a tenth of it
    (TIMEOUT, RATE, 1.0 / RATE),  # a slow loss rate: never checked faster than it sends
    (1e-3, 1000.0, 1e-3),
])
def test_check_period_closed_form(timeout: float, rate: float, period: float) -> None:
    """The input check runs every max(1/rate, min(state_timeout/10, 10 ms))."""
    assert check_period(timeout, rate) == pytest.approx(period, rel=1e-12)


def test_check_slower_than_loss_rate_uses_a_second_timer(
        make_harness: Callable[..., Harness]) -> None:
    """Checks at 10 ms, loss commands at 200 Hz from the trip, none once input resumes."""
    rate = 200.0
    h = make_harness(state_timeout=TIMEOUT, timeout_rate=rate)
    assert check_period(TIMEOUT, rate) == CHECK_PERIOD_MAX > 1.0 / rate
    ref = oracle()
    t_last = run_cycles(h, ref, range(3))
    n = len(h.commands)
    assert h.spin_until(lambda: len(h.commands) > n, 2.0), 'no command after the inputs stopped'
    first = h.command_times[n] - t_last
    assert TIMEOUT <= first <= TIMEOUT + CHECK_PERIOD_MAX + DELIVERY, first
    h.spin_for(0.5)
    got = loss_commands(h, n)
    assert all(c == (None, ZERO) for c in got)
    span = h.command_times[-1] - h.command_times[n]
    assert 0.6 * rate * span <= len(got) - 1 <= rate * span + 2, (len(got), span)
    assert h.latest_counters()['watchdog_trips'] == 1
    m = len(h.commands)
    r, y = inputs(3)
    h.send(3, y, r)
    assert h.spin_until(lambda: any(c[0] == 3 * H_NS for c in h.commands[m:]))
    k = next(i for i in range(m, len(h.commands)) if h.commands[i][0] == 3 * H_NS)
    h.spin_for(TIMEOUT / 2)  # the loss timer stopped with the answer
    assert h.commands[k + 1:] == []


def test_hold_policy_resends_last_command(make_harness: Callable[..., Harness]) -> None:
    """timeout_policy hold: on loss the last command's values are re-sent, untagged."""
    h = loss_harness(make_harness, timeout_policy='hold')
    run_cycles(h, oracle(), range(2))
    last = h.commands[-1][1]
    assert last != ZERO
    n = len(h.commands)
    assert h.spin_until(lambda: len(h.commands) >= n + 3, 2.0)
    assert all(c == (None, last) for c in loss_commands(h, n))
    assert h.node.counters['timeout_commands'] >= 3


def test_lost_paired_reference_is_held(make_harness: Callable[..., Harness]) -> None:
    """States go on, references stop: after state_timeout the last point is held, no zeros."""
    h = loss_harness(make_harness)
    ref = oracle()
    t_last = run_cycles(h, ref, range(3))  # the last reference goes out with state 2
    r_held = inputs(2)[0]
    n = len(h.commands)
    k = 3
    t_stop = time.monotonic()
    while time.monotonic() - t_stop < TIMEOUT + 0.3:  # states only, every 20 ms
        h.state_pub.publish(joint_state(k * H_NS, inputs(k)[1]))
        k += 1
        h.spin_for(0.02)
    h.spin_for(0.05)
    got = loss_commands(h, n)
    assert got and all(c[0] is not None and c[1] != ZERO for c in got), got
    assert h.command_times[n] - t_last >= TIMEOUT  # the first state waited for its partner
    # every answer is the law stepped with the held reference and that state's measurement
    stamps = [c[0] // H_NS for c in got]
    assert stamps == sorted(stamps) and len(set(stamps)) == len(stamps)
    for (stamp, data) in got:
        u = np.clip(ref.step(r_held, inputs(stamp // H_NS)[1]).u, -200, 200)
        np.testing.assert_allclose(data, u, rtol=0, atol=1e-12)
    c = h.latest_counters()
    assert c['watchdog_trips'] == 0 and c['timeout_commands'] == 0
    assert c['reference_losses'] == 1
    assert h.spin_until(lambda: any(s.reference_source == 'held' for s in h.states))
    held = [s for s in h.states if s.reference_source == 'held'][-1]
    assert [j.reference for j in held.joints] == r_held.tolist() and not held.header.frame_id
    # the paired reference returns: pairing again (a state waits for its partner)
    r, y = inputs(k)
    m = len(h.commands)
    h.state_pub.publish(joint_state(k * H_NS, y))
    h.spin_for(0.05)
    assert [c[0] for c in h.commands[m:]] == [k * H_NS]  # answered at once, still held
    np.testing.assert_allclose(h.commands[-1][1], np.clip(ref.step(r_held, y).u, -200, 200),
                               rtol=0, atol=1e-12)
    k += 1
    r, y = inputs(k)
    h.ref_pub.publish(joint_state(k * H_NS, r))
    h.spin_for(0.05)
    h.state_pub.publish(joint_state(k * H_NS, y))
    assert h.spin_until(lambda: any(c[0] == k * H_NS for c in h.commands[m:]))
    data = next(c[1] for c in h.commands[m:] if c[0] == k * H_NS)
    np.testing.assert_allclose(data, expected_step(ref, k)[1], rtol=0, atol=1e-12)
    assert h.spin_until(lambda: h.states[-1].reference_source == 'paired')


def test_invalid_states_only_trip_to_zero(make_harness: Callable[..., Harness]) -> None:
    """States that keep coming but are all NaN are no input: zeros after state_timeout."""
    h = loss_harness(make_harness)
    t_last = run_cycles(h, oracle(), range(3))
    n = len(h.commands)
    k = 3
    while time.monotonic() - t_last < TIMEOUT + 0.3:  # NaN states every 20 ms
        r, y = inputs(k)
        h.ref_pub.publish(joint_state(k * H_NS, r))
        h.state_pub.publish(joint_state(k * H_NS, [y[0], math.nan, y[2]]))
        k += 1
        h.spin_for(0.02)
    got = loss_commands(h, n)
    assert got and all(c == (None, ZERO) for c in got)
    assert TIMEOUT <= h.command_times[n] - t_last <= TIMEOUT + 1.0 / RATE + DELIVERY
    c = h.latest_counters()
    assert c['watchdog_trips'] == 1 and c['rejected_nonfinite'] >= 10 and c['cycles'] == 3


def test_frozen_stamps_trip_without_lockstep(make_harness: Callable[..., Harness]) -> None:
    """Without lockstep, states repeating one stamp for state_timeout are a loss (zeros)."""
    h = loss_harness(make_harness, lockstep=False)
    ref = oracle()
    run_cycles(h, ref, range(3))
    held = h.commands[-1]
    r, y = inputs(2)
    n = len(h.commands)
    t_frozen = time.monotonic()
    while time.monotonic() - t_frozen < TIMEOUT + 0.3:  # the driver repeats state 2
        h.send(2, y, r)
        h.spin_for(0.02)
    got = loss_commands(h, n)
    assert ZERO in [c[1] for c in got], 'frozen stamps did not trip'
    i = [c[1] for c in got].index(ZERO)
    assert all(c == held for c in got[:i]) and all(c == (None, ZERO) for c in got[i:])
    assert h.command_times[n + i] - t_frozen >= TIMEOUT
    assert h.node.counters['repeated_states'] >= 10 and h.node.counters['cycles'] == 3
    assert h.spin_until(lambda: any(s.header.frame_id for s in h.states))
    assert 'frozen' in [s for s in h.states if s.header.frame_id][-1].header.frame_id
    r3, y3 = inputs(3)
    m = len(h.commands)
    h.send(3, y3, r3)
    want = expected_step(ref, 3)[1]
    assert h.spin_until(lambda: any(np.allclose(c[1], want, rtol=0, atol=1e-12)
                                    for c in h.commands[m:]))


def test_frozen_stamps_trip_in_lockstep(make_harness: Callable[..., Harness]) -> None:
    """With lockstep a re-published state is answered again, but only until state_timeout."""
    h = loss_harness(make_harness)
    first = h.cycle(0, inputs(0)[1], inputs(0)[0])
    n = len(h.commands)
    t0 = time.monotonic()
    while time.monotonic() - t0 < TIMEOUT + 0.3:  # state 0 again and again (and its reference)
        h.send(0, inputs(0)[1], inputs(0)[0])
        h.spin_for(0.05)
    h.spin_for(0.05)
    got = loss_commands(h, n)
    i = [c[1] for c in got].index(ZERO)
    assert i >= 3 and all(c == first for c in got[:i])
    assert all(c == (None, ZERO) for c in got[i:])
    assert TIMEOUT <= h.command_times[n + i] - t0 <= TIMEOUT + 1.0 / RATE + DELIVERY
    assert h.node.counters['watchdog_trips'] == 1


def test_input_watchdog_verdicts() -> None:
    """InputWatchdog (pure Python): armed by a cycle, names the lost stream, frozen rule only."""
    w = InputWatchdog(0.5, frozen_rule=True)
    assert w.verdict(100.0) is None  # not armed before the first cycle
    w.cycle(0.0)
    w.state(0.3, repeated=False)
    assert w.verdict(0.55) is None  # a silent reference is no trip ...
    assert w.reference_lost(0.55) and not w.reference_lost(0.45)  # ... but it is lost
    w.reference(0.5, repeated=False)
    assert w.verdict(0.79) is None and not w.reference_lost(0.79)
    assert 'no valid joint state' in w.verdict(0.81)
    for t in (0.9, 1.0, 1.2):  # only the answered stamp again: not fresh
        assert not w.state(t, repeated=True)
    w.reference(1.2, repeated=False)
    assert 'frozen' in w.verdict(1.21)
    w.cycle(2.0, paired=False)  # a held-reference cycle does not refresh the reference
    assert w.verdict(2.1) is None and w.reference_lost(2.1)
    assert InputWatchdog(0.0, True).verdict(1e9) is None  # 0 disables
    assert policy_command('zero', [1.0, 2.0], 2) == [0.0, 0.0]
    assert policy_command('hold', [1.0, 2.0], 2) == [1.0, 2.0]
    assert policy_command('hold', None, 2) == [0.0, 0.0]
    assert policy_command('none', [1.0, 2.0], 2) is None
    with pytest.raises(ValueError, match='timeout_policy'):
        policy_command('brake', None, 2)


def test_timeout_parameters_validated(make_harness: Callable[..., Harness]) -> None:
    """timeout_policy takes zero/hold/none only; timeout_rate is range-checked."""
    h = make_harness()
    bad = h.set(Parameter('timeout_policy', value='brake'), Parameter('timeout_rate', value=-1.0))
    assert not bad[0].successful and 'timeout_policy' in bad[0].reason
    assert not bad[1].successful
    assert h.set(Parameter('timeout_policy', value='hold'))[0].successful
    with pytest.raises(InvalidParameterValueException, match='timeout_policy'):
        ControllerNode(context=h.context, node_name='ctrl_bad_policy', parameter_overrides=[
            Parameter('timeout_policy', value='coast')])


def test_close_publishes_final_zero_in_process(make_harness: Callable[..., Harness]) -> None:
    """Composed: close() (what SIGINT/SIGTERM lead to) sends one untagged zero to the sinks."""
    h = make_harness()
    got: list[tuple[int | None, list[float]]] = []
    h.node.commands_out.connect(lambda m: got.append((command_stamp_ns(m), list(m.data))))
    r, y = inputs(0)
    h.cycle(0, y, r)
    assert got[-1][1] != ZERO
    h.node.close()
    assert got[-1] == (None, ZERO) and len(got) == 2


_SRC = Path(__file__).resolve().parents[2]


def test_sigterm_publishes_final_zero_realtime() -> None:
    """A controller process (defaults) holds the first state, sends zero on SIGTERM, exits 0."""
    env = dict(os.environ)
    env['PYTHONPATH'] = os.pathsep.join([str(_SRC / 'fost_controller'), str(_SRC / 'fost_ros'),
                                         env.get('PYTHONPATH', '')])
    proc = subprocess.Popen([sys.executable, '-m', 'fost_controller.controller_node',
                             '--ros-args', '-p', 'state_timeout:=0.0'],
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True)
    h = NodeHarness('sigterm_helper', executor='single')
    got: list[tuple[int | None, list[float]]] = []
    try:
        h.helper.create_subscription(Float64MultiArray, '/fost_controller/commands',
                                     lambda m: got.append((command_stamp_ns(m), list(m.data))),
                                     RELIABLE)
        states = h.helper.create_publisher(JointState, '/joint_states', RELIABLE)
        refs = h.helper.create_publisher(JointState, '/reference', RELIABLE)
        assert h.spin_until(lambda: states.get_subscription_count() >= 1
                            and refs.get_subscription_count() >= 1
                            and h.helper.count_publishers('/fost_controller/commands') >= 1,
                            60.0), 'the controller process did not come up'
        h.spin_for(0.3)  # the command reader matched on the controller's side too
        r, y = inputs(0)
        states.publish(joint_state(0, y))  # no reference: the first position is held
        assert h.spin_until(lambda: len(got) == 1, 10.0)
        np.testing.assert_allclose(got[0][1], oracle().step(y, y).u, atol=1e-12)
        assert got[0][0] is None
        states.publish(joint_state(H_NS, y + 0.01))  # moved off the held position
        assert h.spin_until(lambda: len(got) == 2, 10.0)
        assert got[1][1] != ZERO and got[1][0] is None
        proc.send_signal(signal.SIGTERM)
        assert h.spin_until(lambda: len(got) == 3, 10.0), 'no final command'
        assert got[2] == (None, ZERO)
        assert proc.wait(timeout=10) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)
        h.close()


# ------------------------------------------------------------------------------ baselines
URDF = Path(__file__).resolve().parents[2] / 'arm_sim' / 'urdf' / 'three_link_arm.urdf'


def moving_state(ns: int, pos: Sequence[float], vel: Sequence[float]) -> JointState:
    """Return a JointState stamped ``ns`` with positions and velocities."""
    msg = joint_state(ns, pos)
    msg.velocity = [float(v) for v in vel]
    return msg


def test_pid_node_matches_core(make_harness: Callable[..., Harness]) -> None:
    """controller_type pid: commands and ~/state equal a PidController's; gains are read-only."""
    h = make_harness(**{'controller_type': 'pid', 'effort_limit': 5.0, 'joint2.kp': 80.0,
                        'joint3.tf': 0.0})
    kp, ki, kd, tf = [50.0, 80.0, 50.0], 5.0, 2.0, [0.002, 0.002, 0.0]
    ref = PidController(PidConfig(kp=kp, ki=ki, kd=kd, h=1e-3, tf=tf, u_min=-5.0, u_max=5.0))
    for k in range(6):
        r, y = inputs(k)
        tag, data = h.cycle(k, y, r)
        assert tag == k * H_NS
        np.testing.assert_allclose(data, ref.step(r, y), rtol=0, atol=1e-12)
    assert h.spin_until(lambda: len(h.states) == 6)
    last = h.states[-1]
    assert last.controller_type == 'pid'
    np.testing.assert_allclose([j.error for j in last.joints], ref.error, rtol=0, atol=1e-15)
    np.testing.assert_allclose([j.error_derivative for j in last.joints], ref.derivative,
                               rtol=0, atol=1e-9)
    np.testing.assert_allclose([j.integral for j in last.joints], ref.integral, atol=1e-15)
    np.testing.assert_allclose([j.effort_unsaturated for j in last.joints], ref.u_unsat,
                               rtol=0, atol=1e-12)
    assert all(math.isnan(j.alpha) and math.isnan(j.fuzzy_e) for j in last.joints)
    names = set(own_parameters(h.node))
    assert {'joint1.kp', 'joint1.ki', 'joint1.kd', 'joint1.tf'} <= names
    assert 'joint1.kupd' not in names
    res = h.set(Parameter('joint1.kp', value=10.0), Parameter('effort_limit', value=9.0))
    assert not any(x.successful for x in res) and all('read-only' in x.reason for x in res)


def test_computed_torque_node_matches_core(make_harness: Callable[..., Harness]) -> None:
    """computed_torque on the URDF: tau from measured and reference velocities, rdd = diff."""
    h = make_harness(controller_type='computed_torque', robot_description_file=str(URDF))
    model = ArmModel.from_urdf(URDF.read_text())
    ref = ComputedTorqueController(ComputedTorqueConfig(model=model))
    rd_prev = None
    for k in range(5):
        r, y = inputs(k)
        rd = np.cos(0.2 * np.pi * k * 1e-3 - np.pi / 4 * np.arange(3)) * 0.2 * np.pi
        yd = rd + np.array([0.01, -0.02, 0.03]) * (k + 1)
        n = len(h.commands)
        h.ref_pub.publish(moving_state(k * H_NS, r, rd))
        h.state_pub.publish(moving_state(k * H_NS, y, yd))
        assert h.spin_until(lambda n=n: len(h.commands) > n)
        want = ref.step(r, rd, None, y, yd)
        rdd = np.zeros(3) if rd_prev is None else (rd - rd_prev) / 1e-3
        np.testing.assert_allclose(ref.rdd_used, rdd, rtol=0, atol=1e-9)
        np.testing.assert_allclose(h.commands[-1][1], want, rtol=0, atol=1e-9)
        rd_prev = rd
    assert h.spin_until(lambda: len(h.states) == 5)
    last = h.states[-1]
    np.testing.assert_allclose([j.error_derivative for j in last.joints], rd - yd, atol=1e-15)
    # a state without velocities cannot be used by computed torque: rejected, not stepped
    h.state_pub.publish(joint_state(5 * H_NS, inputs(5)[1]))
    assert h.spin_until(lambda: h.node.counters['rejected_length'] == 1)
    assert h.node.counters['cycles'] == 5


# ------------------------------------------------------------------------------ files, composition
def _flatten(tree: dict[str, Any], prefix: str = '') -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in tree.items():
        name = f'{prefix}{key}'
        if isinstance(value, dict):
            out.update(_flatten(value, name + '.'))
        else:
            out[name] = value
    return out


def _node_from_file(path: Path, **kwargs: Any) -> tuple[rclpy.Context, ControllerNode]:
    context = rclpy.Context()
    rclpy.init(context=context, args=['--ros-args', '--params-file', str(path)])
    return context, ControllerNode(context=context, **kwargs)


def test_params_yaml_nested_keys_and_wired_inputs(tmp_path: Path) -> None:
    """A --params-file with nested per-joint keys configures the node; wired inputs work."""
    gains = [JointGains(150.0, 3.0, 30.0, 250.0, 0.4, 0.6),
             JointGains(90.0, 1.5, 15.0, 600.0, 0.8, 0.2)]
    params = {'controller_type': 'fofpid', 'joints': ['shoulder', 'elbow'],
              'effort_limit': 5.0, 'lockstep': False}
    for name, g in zip(('shoulder', 'elbow'), gains, strict=True):
        params[name] = {s: getattr(g, f) for s, f in GAIN_PARAMETERS.items()}
    path = tmp_path / 'gains.yaml'
    path.write_text(yaml.safe_dump({'fost_controller': {'ros__parameters': params}}))
    context, node = _node_from_file(path, wired_inputs=WIRABLE_INPUTS)
    try:
        assert node.joints == ('shoulder', 'elbow')
        assert node.controller.gains == tuple(gains)
        assert node.get_parameter('elbow.lambda').value == 0.2
        assert not any(s.msg_type is JointState for s in node.subscriptions)
        commands: list[tuple[int | None, list[float]]] = []
        states: list[list[float]] = []
        node.commands_out.connect(lambda m: commands.append((command_stamp_ns(m),
                                                             list(m.data))))
        node.state_out.connect(lambda m: states.append([j.alpha for j in m.joints]))
        ref = oracle(gains, 'fofpid')
        for k in range(3):
            r, y = inputs(k, 2)
            node.on_reference(joint_state(k * H_NS, r[::-1], ['elbow', 'shoulder']))
            assert len(commands) == k
            node.on_joint_state(joint_state(k * H_NS, y, ['shoulder', 'elbow']))
            res = ref.step(r, y)
            assert commands[-1][0] is None  # lockstep false: untagged
            np.testing.assert_allclose(commands[-1][1], np.clip(res.u, -5, 5), rtol=0,
                                       atol=1e-12)
        assert states == [[1.0, 1.0]] * 3  # FOFPID: alpha = 1
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)


def test_example_config_lists_every_parameter() -> None:
    """config/controller.yaml loads and sets exactly the parameters the node declares."""
    tree = yaml.safe_load(CONFIG_YAML.read_text())
    in_file = _flatten(tree['fost_controller']['ros__parameters'])
    context, node = _node_from_file(CONFIG_YAML)
    try:
        assert set(own_parameters(node)) == set(in_file)
        for name, value in in_file.items():
            assert node.get_parameter(name).value == value, name
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)


def test_constructor_rejects_bad_structure() -> None:
    """Unknown wired inputs, bad joint names and core-invalid h/type fail at construction."""
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        with pytest.raises(ValueError, match='wired_inputs'):
            ControllerNode(context=context, wired_inputs=('commands',))
        with pytest.raises(ValueError, match='joints'):
            ControllerNode(context=context, parameter_overrides=[
                Parameter('joints', value=['a', 'a'])])
        with pytest.raises(ValueError, match='controller_type'):
            ControllerNode(context=context, parameter_overrides=[
                Parameter('controller_type', value='bogus')])
        for name in ('alpha_integral', 'gl_scheme'):
            with pytest.raises(ValueError, match=name):
                ControllerNode(context=context, parameter_overrides=[
                    Parameter(name, value='sideways')])
        with pytest.raises(ValueError, match='robot_description'):
            ControllerNode(context=context, parameter_overrides=[
                Parameter('controller_type', value='computed_torque')])
        with pytest.raises(ValueError, match='robot_description_file'):
            ControllerNode(context=context, parameter_overrides=[
                Parameter('controller_type', value='computed_torque'),
                Parameter('robot_description_file', value='/nonexistent/arm.urdf')])
        with pytest.raises(ValueError, match='robot_description'):
            ControllerNode(context=context, parameter_overrides=[
                Parameter('controller_type', value='computed_torque'),
                Parameter('robot_description', value='<robot name="x"/>')])
        with pytest.raises(ValueError, match='h must be'):
            ControllerNode(context=context, parameter_overrides=[Parameter('h', value=0.0)])
    finally:
        rclpy.shutdown(context=context)
