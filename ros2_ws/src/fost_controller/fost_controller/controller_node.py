"""ROS 2 node of the FOSTFPID / FOFPID / IOSTFPID arm controller (step 5 of ``docs/design.md``).

The node adapts messages and parameters to :class:`~fost_controller.core.controllers.
FostController`; no control maths lives here. One control cycle answers one joint state:

* a measurement ``y_k`` (``sensor_msgs/JointState`` on ``joint_states``, relative, so the
  launcher remaps it, e.g. to ``/joint_states/measured``) and a reference ``r_k``
  (``sensor_msgs/JointState`` on ``reference_topic``) with the **identical** stamp ``t_k`` are
  paired (:class:`fost_ros.pairing.StampPairer`);
* ``res = FostController.step(r_k, y_k)``; the command ``u_k = clip(res.u, +-effort_limit)``
  (N·m) goes out on ``~/commands`` (``std_msgs/Float64MultiArray``, ordered as ``joints``,
  tagged ``joints@<sec>.<nanosec>`` with ``t_k`` when ``lockstep`` is true) and the loop
  internals on ``~/state`` (``fost_msgs/ControllerState``, header stamp ``t_k``).

Inputs are validated (:func:`fost_ros.validation.validate_joint_state`: names are mapped to the
``joints`` order; unknown, missing or duplicate names, wrong lengths and non-finite values are
rejected, counted and never acted on). Stamps only move forward: a state whose stamp equals the
last answered one is answered again with the *same* command object (the plant re-publishes
state 0 at start-up until it is answered; the controller is never stepped twice for one
stamp and the ControllerState of that cycle is not repeated); older stamps are rejected
(``stale_stamps``).

Parameters (all with descriptors; ``ros2 param describe`` shows units and ranges):
``controller_type``, ``joints``, ``h``, ``memory``, ``reference_topic`` (read-only, structural);
``<joint>.kp|kd|kupd|kupi|mu|lambda`` (gains, validated through
:class:`~fost_controller.core.controllers.JointGains`), ``effort_limit``, ``state_timeout``,
``lockstep``, ``publish_state``. ``config/controller.yaml`` documents all of them. Gains a
launch does not set default to :data:`fost_controller.core.gains.DEFAULT_GAINS` (joint
``i``; joints beyond its length take its last entry). Updates are
validated in the on-set callback and *staged* in the post-set callback; the control cycle
applies everything staged before it computes, so an atomic multi-parameter set takes effect at
one cycle boundary. Changing gains keeps the error/U history (``FostController.set_gains``).

Services and diagnostics: ``~/reset`` (``std_srvs/Trigger``) clears, between cycles, the
error/U histories, the cycle counter, the last answered stamp (so a plant restarted at t = 0 is
answered, not rejected as stale) and the inputs waiting for a partner; ``~/counters`` (``fost_msgs/NodeCounters``, transient local) once per second of wall
time: ``cycles``, ``commands``, ``repeated_states``, ``repeated_references``, ``stale_stamps``,
``rejected_*`` (``rejected_reference_*`` for the reference stream), ``unpaired_dropped``,
``irregular_intervals``, ``watchdog_trips``, ``param_rejections``.

Watchdog: when no valid joint state has arrived for ``state_timeout`` seconds of **wall** time
the node trips: it logs once, counts ``watchdog_trips``, discards inputs waiting for a partner
and publishes **nothing** (no zero or hold command: what the actuator does without commands is
the plant's / driver's policy, e.g. the realtime plant's zero-order hold). The next valid state
resumes control with the history kept. Wall time, because in lockstep the plant publishes
``/clock``: when the loop stops, simulated time stops with it and a sim-time watchdog could
never expire. Everything else follows the node clock, which is ``/clock`` when ``use_sim_time``
is set (the graph sets it).

Composition (``graph_container``): ``ControllerNode(wired_inputs=('joint_states',
'reference'))`` creates no subscription for the named inputs; the container calls
:meth:`ControllerNode.on_joint_state` / :meth:`ControllerNode.on_reference` directly and
connects to :attr:`ControllerNode.commands_out` / :attr:`ControllerNode.state_out`
(:class:`fost_ros.composition.Outlet`). The handlers take CDR bytes (the subscriptions are raw and
decode with :class:`fost_ros.cdr.JointStateCodec`) or message objects; the command goes out
as CDR bytes (a raw sink gets them, another a fresh message). The ControllerState message is
preallocated and refilled every cycle, so an in-process sink must copy what it keeps before it
returns; it is filled and written only while it has a reader (a subscription or a sink). The
handlers are thread-safe; the node publishes outside its lock, the state message before the
command.
"""

from __future__ import annotations

import math
import re
import sys
import threading
import time
from collections.abc import Collection
from typing import Any

import numpy as np
from fost_msgs.msg import ControllerState, JointControllerState, NodeCounters
from fost_ros.cdr import JointStateData, encode_command_cdr, joint_state_codec
from fost_ros.composition import Outlet
from fost_ros.counters import Counters
from fost_ros.input_guard import InputGuard
from fost_ros.pairing import StampPairer
from fost_ros.runtime import ExitRequest, node_main
from fost_ros.stamps import encode_command, ns_to_stamp
from fost_ros.validation import Rejected, validate_joint_state
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.qos_overriding_options import QoSOverridingOptions
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from fost_controller.core.controllers import (
    GAIN_MAX,
    ControllerConfig,
    ControllerType,
    FostController,
    JointGains,
)
from fost_controller.core.gains import DEFAULT_GAINS, check_effort_limit

__all__ = ['GAIN_PARAMETERS', 'WIRABLE_INPUTS', 'ControllerNode', 'main']

#: Inputs a composing container may wire in-process instead of subscribing.
WIRABLE_INPUTS = ('joint_states', 'reference')

#: Per-joint parameter suffix -> :class:`JointGains` field (the ROS name spells ``lambda``).
GAIN_PARAMETERS: dict[str, str] = {
    'kp': 'kp', 'kd': 'kd', 'kupd': 'kupd', 'kupi': 'kupi', 'mu': 'mu', 'lambda': 'lam',
}

_GAIN_DESCRIPTIONS = {
    'kp': 'error gain kp (1/rad): E = sat(kp * e), e = reference - measured',
    'kd': 'derivative gain kd (s^mu/rad): DE = sat(kd * D^mu e)',
    'kupd': 'output gain kupd on the layer-I output U (N*m): u = alpha (kupd U + kupi I)',
    'kupi': 'output gain kupi on I^lambda U (N*m/s^lambda): u = alpha (kupd U + kupi I)',
    'mu': 'order mu of the Grunwald-Letnikov derivative D^mu e (dimensionless; '
          'iostfpid forces 1)',
    'lambda': 'order lambda of the Grunwald-Letnikov integral I^lambda U (dimensionless; '
              'iostfpid forces 1)',
}

_JOINT_NAME = re.compile(r'^[A-Za-z][A-Za-z0-9_]*$')
_COUNTER_NAMES = (
    'cycles', 'commands', 'repeated_states', 'repeated_references', 'stale_stamps',
    'rejected_names', 'rejected_length', 'rejected_nonfinite', 'rejected_encoding',
    'rejected_reference_names', 'rejected_reference_length', 'rejected_reference_nonfinite',
    'rejected_reference_encoding',
    'unpaired_dropped', 'irregular_intervals', 'watchdog_trips', 'param_rejections',
)
_INT64_MAX = 2**63 - 1
#: A command as sent: CDR bytes, the values (N*m) and the lockstep tag (ns) or None.
_Command = tuple[bytes, list[float], int | None]
_IO_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
_COUNTERS_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                           durability=DurabilityPolicy.TRANSIENT_LOCAL)


def _descriptor(description: str, *, read_only: bool = False,
                fp: tuple[float, float] | None = None, ir: tuple[int, int] | None = None,
                constraints: str = '') -> ParameterDescriptor:
    d = ParameterDescriptor(description=description, read_only=read_only,
                            additional_constraints=constraints)
    if fp is not None:
        d.floating_point_range = [FloatingPointRange(from_value=fp[0], to_value=fp[1], step=0.0)]
    if ir is not None:
        d.integer_range = [IntegerRange(from_value=ir[0], to_value=ir[1], step=1)]
    return d


class ControllerNode(Node):
    """The arm controller node: pairs state and reference, steps the core, publishes the command.

    Parameters
    ----------
    wired_inputs : collection of str
        Inputs (``'joint_states'``, ``'reference'``) delivered in-process by a container through
        :meth:`on_joint_state` / :meth:`on_reference`; no subscription is created for them.
    **node_kwargs
        Passed to :class:`rclpy.node.Node` (``node_name`` defaults to ``'fost_controller'``,
        the ``controller_name`` of the topics; ``context``, ``parameter_overrides``, ...).

    Raises
    ------
    ValueError
        Unknown ``wired_inputs``, bad ``joints``, or a structural parameter the core rejects
        (``controller_type``, ``h``, ``memory``); the message names the parameter.

    """

    #: The input handlers take CDR bytes as well as message objects (JointState or
    #: :class:`fost_ros.cdr.JointStateData`).
    cdr_inputs = True

    def __init__(self, *, wired_inputs: Collection[str] = (), **node_kwargs: Any) -> None:
        wired = set(wired_inputs)
        unknown = wired.difference(WIRABLE_INPUTS)
        if unknown:
            raise ValueError(f'wired_inputs {sorted(unknown)} not in {WIRABLE_INPUTS}')
        node_name = node_kwargs.pop('node_name', 'fost_controller')
        super().__init__(node_name, **node_kwargs)
        self._lock = threading.RLock()
        self._ready = False
        self._param_attempts = 0
        self._param_accepts = 0
        self._counters = Counters(self.get_logger(), _COUNTER_NAMES)
        self._gain_specs: dict[str, tuple[int, str]] = {}  # '<joint>.<suffix>' -> (i, field)
        self._gain_values: list[dict[str, float]] = []  # committed gains, per joint
        # registered first, so the on-set callback also validates the declared values
        self.add_pre_set_parameters_callback(self._pre_set_parameters)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._post_set_parameters)

        # ---- structural parameters (read-only) and the core configuration
        ctype = self.declare_parameter('controller_type', ControllerType.FOSTFPID.value,
                                       _descriptor(
            'Controller law: fostfpid (self-tuned, eq. 41), fofpid (alpha = 1, eq. 36) or '
            'iostfpid (mu = lambda = 1, eq. 42).', read_only=True,
            constraints='one of ' + ', '.join(c.value for c in ControllerType))).value
        joints = list(self.declare_parameter('joints', ['joint1', 'joint2', 'joint3'],
                                             _descriptor(
            'Joint names: the order of the command vector and of ControllerState.joints, one '
            'SISO loop each (incoming JointState names may come in any order).',
            read_only=True, constraints='non-empty, unique, [A-Za-z][A-Za-z0-9_]*')).value)
        h = self.declare_parameter('h', 1e-3, _descriptor(
            'Controller sample time h (s) of the Grunwald-Letnikov operators; must equal the '
            'period of the joint-state stamps (1 ms in the graph).', read_only=True,
            fp=(0.0, math.inf), constraints='finite > 0')).value
        memory = self.declare_parameter('memory', 100, _descriptor(
            'Grunwald-Letnikov memory L (samples) of D^mu e and I^lambda U.', read_only=True,
            ir=(1, _INT64_MAX), constraints='integer >= 1')).value
        reference_topic = self.declare_parameter('reference_topic', '/reference', _descriptor(
            'Topic of the reference (sensor_msgs/JointState, position = theta_r in rad), '
            'paired with joint_states by identical stamp.', read_only=True)).value
        try:
            if not joints or len(set(joints)) != len(joints) or not all(
                    _JOINT_NAME.match(j) for j in joints):
                raise ValueError(f'parameter joints = {joints!r}: must be non-empty, unique '
                                 'names matching [A-Za-z][A-Za-z0-9_]*')
            try:
                self._config = ControllerConfig(controller_type=ctype, h=h, memory=memory)
            except ValueError as exc:
                raise ValueError(f'controller parameters: {exc}') from None
        except ValueError:
            self.destroy_node()
            raise
        self._joints: tuple[str, ...] = tuple(joints)
        n = len(joints)

        # ---- run-time parameters
        self._effort_limit = float(self.declare_parameter('effort_limit', 200.0, _descriptor(
            'Saturation of the command: u = clip(u_unsaturated, -effort_limit, effort_limit) '
            '(N*m); paper 200.', fp=(0.0, math.inf), constraints='finite > 0')).value)
        self._state_timeout = float(self.declare_parameter('state_timeout', 0.5, _descriptor(
            'Watchdog (s, wall time): with no valid joint state for this long the node stops '
            'commanding (publishes nothing), counts a trip and resumes on the next state; '
            '0 disables.', fp=(0.0, 3600.0))).value)
        self._lockstep = bool(self.declare_parameter('lockstep', True, _descriptor(
            'Tag each command with the stamp of the joint state it answers '
            "(layout.dim[0].label = 'joints@<sec>.<nanosec>'); false sends plain ros2_control "
            'commands.')).value)
        self._publish_state = bool(self.declare_parameter('publish_state', True, _descriptor(
            'Publish fost_msgs/ControllerState on ~/state every cycle.')).value)

        # ---- per-joint gains: <joint>.kp ... <joint>.lambda
        for i, joint in enumerate(joints):
            default = DEFAULT_GAINS[min(i, len(DEFAULT_GAINS) - 1)]
            self._gain_values.append({f: getattr(default, f) for f in GAIN_PARAMETERS.values()})
            for suffix, cfield in GAIN_PARAMETERS.items():
                self._gain_specs[f'{joint}.{suffix}'] = (i, cfield)
        for i, joint in enumerate(joints):
            for suffix, cfield in GAIN_PARAMETERS.items():
                hi = GAIN_MAX if cfield in ('kp', 'kd', 'kupd', 'kupi') else 1.0
                p = self.declare_parameter(f'{joint}.{suffix}', self._gain_values[i][cfield],
                                           _descriptor(f'{joint}: {_GAIN_DESCRIPTIONS[suffix]}.',
                                                       fp=(0.0, hi),
                                                       constraints=f'finite, in [0, {hi:g}]'))
                self._gain_values[i][cfield] = float(p.value)
        gains = [JointGains(**v) for v in self._gain_values]

        # ---- the core, warmed up (the first kernel call loads/compiles numba code)
        self._controller = FostController(self._config, gains)
        self._controller.step(np.zeros(n), np.zeros(n), copy=False)
        self._controller.reset()

        # ---- cycle state
        self._pending_gains: dict[int, JointGains] = {}
        self._pending_options: dict[str, Any] = {}
        self._dirty = False
        self._last_ns: int | None = None
        self._prev_cycle_ns: int | None = None
        self._h_ns = round(self._config.h * 1e9)
        self._cycle_index = 0
        self._u = np.zeros(n)
        self._last_state_wall: float | None = None
        self._tripped = False
        self._warned_irregular = False
        self._pairer: StampPairer[np.ndarray, np.ndarray] = StampPairer(
            capacity=64, on_drop=self._on_pairer_drop)
        self._cmd: _Command | None = None  # the last command sent
        self._js_codec = joint_state_codec(tuple(joints), n, n)  # the plant's (others parse too)
        self._ref_codec = joint_state_codec(tuple(joints), n, 0)
        self._state_msg = ControllerState(controller_type=self._config.controller_type.value)
        self._joint_msgs = [JointControllerState(name=j) for j in joints]
        self._state_msg.joints = self._joint_msgs

        # ---- interfaces
        qos_opts = QoSOverridingOptions.with_default_policies
        self.commands_out = Outlet(self.create_publisher(
            Float64MultiArray, '~/commands', _IO_QOS, qos_overriding_options=qos_opts()))
        self.state_out = Outlet(self.create_publisher(
            ControllerState, '~/state', _IO_QOS, qos_overriding_options=qos_opts()))
        self._counters_pub = self.create_publisher(NodeCounters, '~/counters', _COUNTERS_QOS)
        js_sub = ref_sub = None
        if 'joint_states' not in wired:
            js_sub = self.create_subscription(JointState, 'joint_states', self.on_joint_state,
                                              _IO_QOS, qos_overriding_options=qos_opts(), raw=True)
        if 'reference' not in wired:
            ref_sub = self.create_subscription(JointState, reference_topic, self.on_reference,
                                               _IO_QOS, qos_overriding_options=qos_opts(),
                                               raw=True)
        # ---- writer checks and tags (fost_ros.input_guard; README "Reliability and security")
        self.exit_request = getattr(self, 'exit_request', None) or ExitRequest()
        self._guard = InputGuard(self, self._counters, self._stop_for_writer)
        self._guard.watch('joint_states', 'joint_states', js_sub, 'joint_state')
        self._guard.watch('reference', reference_topic, ref_sub, 'joint_state')
        self.create_service(Trigger, '~/reset', self._on_reset)
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(1.0, self.publish_counters, clock=self._steady)
        self._watchdog_timer: Any = None
        self._start_watchdog()
        self._ready = True
        self.publish_counters()
        self.get_logger().info(
            f'{self._config.controller_type.value} controller on joints {list(joints)}, '
            f'h = {self._config.h:g} s, L = {self._config.memory}, effort_limit = '
            f'{self._effort_limit:g} N*m, lockstep = {self._lockstep}, reference on '
            f"'{reference_topic}', wired inputs {sorted(wired)}; {self._guard.describe()}")

    def _stop_for_writer(self, reason: str) -> None:
        """Stop for the input guard (writer_policy stop): one zero command, then silence.

        The zero command answers the next state; the process then exits 1 with ``reason``.
        """
        with self._lock:
            tag = (None if not self._lockstep or self._last_ns is None
                   else self._last_ns + self._h_ns)
            zero = [0.0] * len(self._joints)
            self._cmd = None
        self.commands_out.publish_cdr(self._guard.signer.command(encode_command_cdr(zero, tag)),
                                      lambda: encode_command(zero, tag))
        self.exit_request.request(1, reason)

    # ------------------------------------------------------------------ properties
    @property
    def joints(self) -> tuple[str, ...]:
        """Joint names, in command order."""
        return self._joints

    @property
    def controller(self) -> FostController:
        """The core controller (read it between cycles only)."""
        return self._controller

    @property
    def counters(self) -> dict[str, int]:
        """A snapshot of the node's counters."""
        with self._lock:
            self._sync_param_rejections()
            return self._counters.as_dict()

    # ------------------------------------------------------------------ inputs
    def on_joint_state(self, msg: JointState | JointStateData | bytes) -> None:
        """Handle a measured joint state ``y_k`` (CDR bytes or message; subscription or
        in-process delivery)."""
        out = None
        recovered = None
        msg = self._guard.admit('joint_states', msg)  # an allowed writer's, untagged; or None
        if msg is None:
            return
        with self._lock:
            try:
                data = self._js_codec.read(msg)
                y, _ = validate_joint_state(data, self._joints)
            except Rejected as exc:
                self._counters.reject(exc.key, f'joint_states: {exc}')
                return
            ns = data.stamp_ns
            last = self._last_ns
            if last is not None and ns < last:
                self._counters.reject('stale_stamps', f'joint state stamped {ns} ns is older '
                                      f'than the last answered {last} ns')
                return
            now = time.monotonic()
            if self._tripped:
                recovered = now - (self._last_state_wall or now)
                self._tripped = False
            self._last_state_wall = now
            if ns == last:
                # already answered: send the same command again, never step twice
                self._counters.inc('repeated_states')
                self._counters.inc('commands')
                out = (None, self._cmd)
            else:
                pair = self._pairer.add_a(ns, y)
                if pair is not None:
                    out = self._cycle(ns, pair[0], pair[1])
        if recovered is not None:
            self.get_logger().info(f'joint states are back after {recovered:.3f} s; resuming')
        if out is not None:
            self._emit(out)

    def on_reference(self, msg: JointState | JointStateData | bytes) -> None:
        """Handle a reference ``r_k`` (CDR bytes or message; subscription or in-process)."""
        out = None
        msg = self._guard.admit('reference', msg)
        if msg is None:
            return
        with self._lock:
            try:
                data = self._ref_codec.read(msg)
                r, _ = validate_joint_state(data, self._joints)
            except Rejected as exc:
                key = 'rejected_reference_' + exc.key.removeprefix('rejected_')
                self._counters.reject(key, f'reference: {exc}')
                return
            ns = data.stamp_ns
            last = self._last_ns
            if last is not None and ns <= last:
                if ns == last:
                    self._counters.inc('repeated_references')
                else:
                    self._counters.reject('stale_stamps', f'reference stamped {ns} ns is older '
                                          f'than the last answered {last} ns')
                return
            pair = self._pairer.add_b(ns, r)
            if pair is not None:
                out = self._cycle(ns, pair[0], pair[1])
        if out is not None:
            self._emit(out)

    def _on_pairer_drop(self, ns: int, which: str) -> None:
        stream = 'joint state' if which == 'a' else 'reference'
        self._counters.reject('unpaired_dropped', f'{stream} stamped {ns} ns found no partner')

    # ------------------------------------------------------------------ the cycle
    def _cycle(self, ns: int, y: np.ndarray, r: np.ndarray) -> tuple[ControllerState | None,
                                                                      _Command]:
        """Compute cycle ``ns`` under the lock; return the messages to publish."""
        if self._dirty:
            self._apply_staged()
        res = self._controller.step(r, y, copy=False)
        lim = self._effort_limit
        u = np.clip(res.u, -lim, lim, out=self._u)
        values = u.tolist()
        tag = ns if self._lockstep else None
        cmd = self._cmd = (self._guard.signer.command(encode_command_cdr(values, tag)), values,
                           tag)
        prev = self._prev_cycle_ns
        if prev is not None and abs(ns - prev - self._h_ns) > max(1, self._h_ns // 100):
            self._counters.inc('irregular_intervals')
            if not self._warned_irregular:
                self._warned_irregular = True
                self.get_logger().warning(
                    f'cycle interval {(ns - prev) * 1e-9:.6g} s differs from h = '
                    f'{self._config.h:g} s (counted in irregular_intervals; the GL operators '
                    'assume samples h apart; reported once)')
        self._prev_cycle_ns = ns
        self._last_ns = ns
        state = None
        # the state is filled and written only when someone reads it (~40 us a cycle)
        if self._publish_state and self.state_out.observed:
            state = self._state_msg
            ns_to_stamp(ns, state.header.stamp)
            state.cycle = self._cycle_index
            for jm, ri, yi, ui, col in zip(self._joint_msgs, r.tolist(), y.tolist(), u.tolist(),
                                           res.array.T.tolist(), strict=True):
                jm.reference = ri
                jm.measured = yi
                (jm.error, jm.error_derivative, jm.fuzzy_e, jm.fuzzy_de, jm.layer1_output,
                 jm.alpha, jm.integral, jm.effort_unsaturated) = col
                jm.effort = ui
        self._cycle_index += 1
        self._counters.inc('cycles')
        self._counters.inc('commands')
        return state, cmd

    def _emit(self, out: tuple[ControllerState | None, _Command | None]) -> None:
        state, cmd = out
        if state is not None:
            self.state_out.publish(state)
        if cmd is not None:
            data, values, tag = cmd
            self.commands_out.publish_cdr(data, lambda: encode_command(values, tag))

    def _apply_staged(self) -> None:
        for i, g in self._pending_gains.items():
            self._controller.set_gains(i, g)
        self._pending_gains.clear()
        for name, value in self._pending_options.items():
            setattr(self, '_' + name, value)
        self._pending_options.clear()
        self._dirty = False

    # ------------------------------------------------------------------ parameters
    def _pre_set_parameters(self, params: list[Parameter]) -> list[Parameter]:
        # every runtime set request passes here; accepted ones reach the post-set callback
        self._param_attempts += 1
        unknown = [p.name for p in params if not self.has_parameter(p.name)]
        if unknown:  # rclpy refuses them next, with a reason that does not name them
            self.get_logger().warning(f'parameter change rejected: undeclared {unknown}')
        return params

    @staticmethod
    def _check_option(name: str, value: Any) -> None:
        if name == 'effort_limit':
            check_effort_limit(value)

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        proposed: dict[int, dict[str, float]] = {}
        for p in params:
            spec = self._gain_specs.get(p.name)
            try:
                if spec is not None:
                    i, cfield = spec
                    candidate = proposed.setdefault(i, dict(self._gain_values[i]))
                    candidate[cfield] = p.value
                    JointGains(**candidate)
                elif p.name == 'effort_limit':
                    self._check_option(p.name, p.value)
            except ValueError as exc:
                reason = f'{p.name}={p.value!r}: {exc}'
                self._counters.last_rejection = f'param_rejections: {reason}'
                self.get_logger().warning(f'parameter change rejected: {reason}')
                return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def _post_set_parameters(self, params: list[Parameter]) -> None:
        if not self._ready:
            return  # declarations: the constructor reads the values itself
        restart_watchdog = False
        with self._lock:
            self._param_accepts += 1
            changed: set[int] = set()
            for p in params:
                spec = self._gain_specs.get(p.name)
                if spec is not None:
                    i, cfield = spec
                    self._gain_values[i][cfield] = float(p.value)
                    changed.add(i)
                elif p.name in ('effort_limit', 'lockstep', 'publish_state'):
                    cast = float if p.name == 'effort_limit' else bool
                    self._pending_options[p.name] = cast(p.value)
                elif p.name == 'state_timeout':
                    self._state_timeout = float(p.value)
                    restart_watchdog = True
            for i in changed:
                self._pending_gains[i] = JointGains(**self._gain_values[i])
            self._dirty = bool(self._pending_gains or self._pending_options)
        if restart_watchdog:
            self._start_watchdog()

    def _sync_param_rejections(self) -> None:
        rejected = self._param_attempts - self._param_accepts
        self._counters.inc('param_rejections', rejected - self._counters.get('param_rejections'))

    # ------------------------------------------------------------------ reset, watchdog, counters
    def _on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Any:
        with self._lock:
            self._controller.reset()
            cycles = self._cycle_index
            self._cycle_index = 0
            self._last_ns = None
            self._prev_cycle_ns = None
            self._pairer.clear()
        response.success = True
        response.message = (
            f'reset {self._config.controller_type.value} controller: cleared the error and U '
            f'histories (L = {self._config.memory} samples) of joints {list(self._joints)}, the '
            f'cycle counter (was {cycles}), the last answered stamp and the inputs waiting for '
            'a partner; gains and parameters kept')
        self.get_logger().info(response.message)
        return response

    def _start_watchdog(self) -> None:
        if self._watchdog_timer is not None:
            self.destroy_timer(self._watchdog_timer)
            self._watchdog_timer = None
        if self._state_timeout > 0.0:
            period = min(max(self._state_timeout / 4.0, 0.01), 0.25)
            self._watchdog_timer = self.create_timer(period, self._check_watchdog,
                                                     clock=self._steady)

    def _check_watchdog(self) -> None:
        with self._lock:
            last = self._last_state_wall
            timeout = self._state_timeout
            if self._tripped or last is None or timeout <= 0.0:
                return
            age = time.monotonic() - last
            if age <= timeout:
                return
            self._tripped = True
            self._counters.inc('watchdog_trips')
            self._pairer.clear()
        self.get_logger().warning(
            f'no valid joint state for {age:.3f} s > state_timeout = {timeout:g} s (wall time): '
            'not commanding until states return')

    def publish_counters(self) -> None:
        """Publish ``~/counters`` now (also called once per second of wall time)."""
        with self._lock:
            self._sync_param_rejections()
            msg = self._counters.to_msg(self.get_fully_qualified_name(),
                                        self.get_clock().now().to_msg())
        self._counters_pub.publish(msg)


def main(args=None) -> int:  # the spelling test_install_layout looks for
    """Run the controller node until SIGINT/SIGTERM (exit 2 on a configuration error).

    ``args`` (``list[str] | None``) are the command-line arguments for ``rclpy.init``
    (``--ros-args ...``); None reads ``sys.argv``."""
    return node_main(ControllerNode, 'controller_node', args)


if __name__ == '__main__':
    sys.exit(main())
