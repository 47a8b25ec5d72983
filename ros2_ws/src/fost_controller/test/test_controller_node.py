"""ControllerNode with real rclpy, in-process: a private Context, one executor, a helper node.

The helper publishes JointState measurements (``/joint_states``) and references
(``/reference``) with stamps ``t_k = k h`` and listens on ``/fost_controller/commands`` and
``/fost_controller/state``. Every expected command is computed independently in the test with
the core's second implementation (``FostController(..., backend='numpy')``, stepped with the
same inputs) and clipped to ``effort_limit``; the node runs the numba-kernel backend.
Parameters are changed from the helper through ``rclpy.parameter_client.AsyncParameterClient``,
as ``ros2 param set`` would. The in-process (composition) path is driven through the node's
handlers and ``Outlet`` sinks, without DDS.
"""

from __future__ import annotations

import math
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
from fost_controller.core.controllers import (  # noqa: E402
    GAIN_MAX,
    ControllerConfig,
    FostController,
    JointGains,
)
from fost_msgs.msg import ControllerState, NodeCounters  # noqa: E402
from fost_ros.stamps import command_stamp_ns  # noqa: E402
from fost_ros.testing import NodeHarness  # noqa: E402
from fost_controller.core.gains import DEFAULT_GAINS  # noqa: E402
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
    """An independent controller (the numpy reference backend) to predict the node's output."""
    return FostController(ControllerConfig(controller_type=ctype), gains, backend='numpy')


def own_parameters(node: ControllerNode) -> list[str]:
    """The node's own parameters (not rclpy's, not the QoS overrides)."""
    names = node.list_parameters([], 0).names
    return [n for n in names if n not in RCLPY_OWN and not n.startswith('qos_overrides.')]


def inputs(k: int, n: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """Reference and measurement of step k: a smooth reference and a varying tracking error."""
    t = k * 1e-3
    r = np.sin(0.2 * np.pi * t - np.pi / 4 * np.arange(n))
    y = r - np.array([0.02, -0.015, 0.01])[:n] * (1.0 + 0.3 * np.cos(7.0 * k))
    return r, y


def joint_state(ns: int, values: Sequence[float], names: Sequence[str] = JOINTS) -> JointState:
    """A JointState stamped ``ns`` with the given positions (no velocity)."""
    msg = JointState(name=list(names), position=[float(v) for v in values])
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(ns, 1_000_000_000)
    return msg


class Harness(NodeHarness):
    """A controller node and a helper node on one executor in a private Context."""

    def __init__(self, overrides: dict[str, Any] | None = None) -> None:
        super().__init__('controller_test_helper', executor='single')
        self.node = self.add(ControllerNode, overrides)
        self.state_pub = self.helper.create_publisher(JointState, '/joint_states', RELIABLE)
        self.ref_pub = self.helper.create_publisher(JointState, '/reference', RELIABLE)
        self.commands: list[tuple[int | None, list[float]]] = []
        self.states: list[ControllerState] = []
        self.counters: list[NodeCounters] = []
        self.helper.create_subscription(
            Float64MultiArray, '/fost_controller/commands',
            lambda m: self.commands.append((command_stamp_ns(m), list(m.data))), RELIABLE)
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
        """Current values of the node's parameters (read directly)."""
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
        Parameter('joint1.kp', value=300),  # integer for a double
        Parameter('joint1.lambda', value=1.0000005),  # inside rclpy's tolerance: the core says no
        Parameter('effort_limit', value=0.0),
    ]
    results = h.set(*cases)
    for p, res in zip(cases, results, strict=True):
        assert not res.successful, p.name
        assert res.reason, p.name
    assert 'joint1.kp' in results[0].reason and 'joint1.mu' in results[1].reason
    assert results[6].reason.startswith('joint1.lambda=1.0000005: lam must be')
    assert results[7].reason.startswith('effort_limit=0.0: ')
    # atomic: one bad value rejects the whole set
    res = h.set(Parameter('joint1.kp', value=10.0), Parameter('joint1.mu', value=-0.1),
                atomic=True)[0]
    assert not res.successful
    assert h.get(*(f'joint1.{s}' for s in GAIN_PARAMETERS), 'effort_limit') == before
    r, y = inputs(0)
    _, data = h.cycle(0, y, r)
    np.testing.assert_allclose(data, expected_step(oracle(), 0)[1], rtol=0, atol=1e-12)
    assert h.latest_counters()['param_rejections'] == len(cases) + 1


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
                                        'reference_topic', 'allowed_writers', 'auth_key_file',
                                        'writer_policy')), name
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


def test_watchdog_trips_and_recovers(make_harness: Callable[..., Harness]) -> None:
    """No state for > state_timeout trips once, nothing is sent; control resumes with history."""
    h = make_harness(state_timeout=0.3)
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
                Parameter('controller_type', value='pid')])
        with pytest.raises(ValueError, match='h must be'):
            ControllerNode(context=context, parameter_overrides=[Parameter('h', value=0.0)])
    finally:
        rclpy.shutdown(context=context)
