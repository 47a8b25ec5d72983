"""ROS 2 node of the arm controller: FOSTFPID / FOFPID / IOSTFPID or a baseline (step 5).

Adapts messages and parameters to the law of ``controller_type`` (:mod:`.control_laws`; no
control maths here): each joint state ``y_k`` (stamp ``t_k``) is answered with ``u_k =
clip(law.step(r_k, y_k), +-effort_limit)`` (N·m) on ``~/commands`` and the loop internals on
``~/state``, ``r_k`` per ``reference_mode``. Validated and counted inputs, stamps that only move
forward, parameter updates applied at a cycle boundary, a wall-clock input watchdog: see
``docs/design.md``, "Nodes in detail"; parameters: ``controller_node --help``.
"""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Collection
from typing import Any

import numpy as np
from fost_msgs.msg import ControllerState
from fost_ros.cdr import JointStateData, encode_command_cdr, joint_state_codec
from fost_ros.composition import Outlet
from fost_ros.graph_node import GraphNode
from fost_ros.input_guard import LOCKSTEP_INPUT_QOS, InputGuard
from fost_ros.pairing import StampPairer
from fost_ros.qos import QOS_DATA, QOS_DATA_PUB
from fost_ros.runtime import ExitRequest, node_main, steady_clock
from fost_ros.stamps import encode_command
from fost_ros.validation import Rejected, validate_joint_state
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.parameter import Parameter
from rclpy.qos_overriding_options import QoSOverridingOptions
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from fost_controller import registry
from fost_controller.control_laws import ControlLaw, make_law
from fost_controller.controller_log import gains_message, reference_description
from fost_controller.controller_params import (
    GAIN_PARAMETERS,
    declare_gains,
    declare_options,
    declare_structure,
    gain_layout,
)
from fost_controller.controller_state import StateMessages
from fost_controller.core.trajectory import ReferenceSchedule, TrajectoryError, validate_points
from fost_controller.input_loss import InputLossMixin
from fost_controller.input_watchdog import InputWatchdog
from fost_controller.param_requests import coerce_request, request_refusal

__all__ = ['GAIN_PARAMETERS', 'WIRABLE_INPUTS', 'ControllerNode', 'main']

#: Inputs a composing container may wire in-process instead of subscribing.
WIRABLE_INPUTS = ('joint_states', 'reference')

_COUNTER_NAMES = (
    'cycles', 'commands', 'repeated_states', 'repeated_references', 'stale_stamps',
    'rejected_names', 'rejected_length', 'rejected_nonfinite', 'rejected_encoding',
    'rejected_reference_names', 'rejected_reference_length', 'rejected_reference_nonfinite',
    'rejected_reference_encoding', 'unpaired_dropped', 'irregular_intervals', 'watchdog_trips',
    'timeout_commands', 'param_rejections', 'references', 'trajectories',
    'rejected_trajectory_names', 'rejected_trajectory_length', 'rejected_trajectory_nonfinite',
    'rejected_trajectory_times', 'rejected_trajectory_empty', 'rejected_trajectory_past',
    'rejected_trajectory_no_state',
    'reference_losses',
)
#: A command as sent: CDR bytes, the values (N*m) and the lockstep tag (ns) or None.
_Command = tuple[bytes, list[float], int | None]
#: A validated sample: positions (rad) and velocities (rad/s, None when absent), joint order.
_Sample = tuple[np.ndarray, np.ndarray | None]


class ControllerNode(InputLossMixin, GraphNode):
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
    wirable = WIRABLE_INPUTS
    default_name = 'fost_controller'
    counter_names = _COUNTER_NAMES

    def __init__(self, *, wired_inputs: Collection[str] = (), **node_kwargs: Any) -> None:
        super().__init__(wired_inputs=wired_inputs, **node_kwargs)
        wired = self.wired
        self._lock = threading.RLock()
        self._ready = False
        self._param_attempts = 0
        self._param_accepts = 0
        self._gain_specs: dict[str, tuple[int, str]] = {}  # '<joint>.<suffix>' -> (i, field)
        self._gain_values: list[dict[str, float]] = []  # committed gains, per joint
        self._live_gains = True  # the family's, once controller_type is read
        # registered first, so the on-set callback also validates the declared values
        self.add_pre_set_parameters_callback(self._pre_set_parameters)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._post_set_parameters)

        # ---- parameters (fost_controller.controller_params) and the core configuration
        try:
            st = declare_structure(self)
            opts = declare_options(self, st.controller_type)
        except ValueError:
            self.destroy_node()
            raise
        self._ctype, self._h, self._memory = st.controller_type, st.h, st.memory
        self._live_gains = registry.get(self._ctype).family == 'fuzzy'
        joints, reference_topic = list(st.joints), st.reference_topic
        self._joints: tuple[str, ...] = tuple(joints)
        n = len(joints)
        self._effort_limit = float(opts['effort_limit'])
        self._state_timeout = float(opts['state_timeout'])
        self._timeout_policy = str(opts['timeout_policy'])
        self._timeout_rate = float(opts['timeout_rate'])
        self._lockstep = bool(opts['lockstep'])
        self._publish_state = bool(opts['publish_state'])
        self._gain_specs, self._gain_values = gain_layout(self._ctype, joints)
        declare_gains(self, self._ctype, joints, self._gain_values)
        self._ref_mode = st.reference_mode
        self._paired = self._ref_mode == 'paired'
        self._stamp_time = st.reference_time == 'stamp'
        #: read by :func:`fost_ros.runtime.node_main`: spin without sleeping
        self.busy_poll = st.busy_poll
        self._newest_state_ns: int | None = None  # reference_time stamp: the present

        # ---- the core, warmed up (the first kernel call loads/compiles numba code)
        try:
            self._law: ControlLaw = make_law(self._ctype, self._h, self._memory, joints,
                                             self._gain_values, self._effort_limit, st.model,
                                             st.alpha_integral, st.gl_scheme)
        except ValueError:
            self.destroy_node()
            raise
        z = np.zeros(n)
        self._law.step(z, z, z, z)
        self._law.reset()

        # ---- cycle state
        self._pending_gains: dict[int, dict[str, float]] = {}
        self._pending_options: dict[str, Any] = {}
        self._dirty = False
        self._last_ns: int | None = None
        self._prev_cycle_ns: int | None = None
        self._h_ns = round(self._h * 1e9)
        self._cycle_index = 0
        self._u = np.zeros(n)
        self._watch = InputWatchdog(self._state_timeout, frozen_rule=True)
        # the reference: a schedule of trajectories and held points (reference_mode auto,
        # latest, trajectory), or the paired stream and its last point (paired)
        self._schedule = ReferenceSchedule(n)
        self._held: _Sample | None = None  # paired: the last reference point answered
        self._waiting: tuple[int, _Sample] | None = None  # paired: a state without partner
        self._ref_held = False  # paired: the reference stream is lost, its last point held
        self._param_note: list[tuple[str, Any, Any]] = []  # accepted changes, to log
        self._tripped = False
        self._trip_reason = ''
        self._trip_wall = 0.0
        self._trip_sent = 0  # commands of timeout_policy sent since the trip
        self._trip_logged = 0.0
        self._note: str | None = None  # a resumption to log outside the lock
        self._closed = False
        self._warned_irregular = False
        self._pairer: StampPairer[_Sample, _Sample] = StampPairer(
            capacity=64, on_drop=self._on_pairer_drop)
        self._cmd: _Command | None = None  # the last command sent
        self._js_codec = joint_state_codec(tuple(joints), n, n)  # the plant's (others parse too)
        self._ref_codec = joint_state_codec(tuple(joints), n, 0)
        self._traj_sub: Any = None
        self._state_msgs = StateMessages(self._ctype, joints)
        self._system_clock = Clock(clock_type=ClockType.SYSTEM_TIME)

        # ---- interfaces
        qos_opts = QoSOverridingOptions.with_default_policies
        self.commands_out = Outlet(self.create_publisher(
            Float64MultiArray, '~/commands', QOS_DATA_PUB, qos_overriding_options=qos_opts()))
        self.state_out = Outlet(self.create_publisher(
            ControllerState, '~/state', QOS_DATA_PUB, qos_overriding_options=qos_opts()))
        js_sub = ref_sub = None
        if 'joint_states' not in wired:
            js_sub = self.create_subscription(JointState, 'joint_states', self.on_joint_state,
                                              LOCKSTEP_INPUT_QOS if self._lockstep else QOS_DATA,
                                              qos_overriding_options=qos_opts(), raw=True)
        if 'reference' not in wired and self._ref_mode != 'trajectory':
            ref_sub = self.create_subscription(JointState, reference_topic, self.on_reference,
                                               LOCKSTEP_INPUT_QOS if self._lockstep else QOS_DATA,
                                               qos_overriding_options=qos_opts(), raw=True)
        if self._ref_mode in ('auto', 'trajectory'):
            self._traj_sub = self.create_subscription(
                JointTrajectory, '~/joint_trajectory', self.on_trajectory, QOS_DATA,
                qos_overriding_options=qos_opts())
        # ---- writer checks and tags (fost_ros.input_guard; README "Reliability and security")
        self.exit_request = getattr(self, 'exit_request', None) or ExitRequest()
        self._guard = InputGuard(self, self._counters, self._stop_for_writer)
        self._guard.watch('joint_states', 'joint_states', js_sub, 'joint_state')
        self._guard.watch('reference', reference_topic, ref_sub, 'joint_state')
        self.create_service(Trigger, '~/reset', self._on_reset)
        self._steady = steady_clock()
        self._watchdog_timer: Any = None
        self._loss_timer: Any = None
        self._start_watchdog()
        self._ready = True
        self.start_counters(before=self._sync_param_rejections)
        source = reference_description(self._ref_mode, reference_topic, self._traj_topic())
        self.get_logger().info(
            f'{self._ctype} controller on joints {list(joints)}, '
            f'h = {self._h:g} s, L = {self._memory} ({st.gl_scheme}, alpha '
            f'{st.alpha_integral} the integral), effort_limit = '
            f'{self._effort_limit:g} N*m, lockstep = {self._lockstep}, reference_mode '
            f'{self._ref_mode}: {source}, wired inputs {sorted(wired)}, '
            f'on joint-state loss {self._timeout_policy} after {self._state_timeout:g} s; '
            f'{self._guard.describe()}')
        self.get_logger().info(gains_message(sys.argv, self._joints, self._gain_values))

    def _traj_topic(self) -> str:
        """Return the resolved name of ``~/joint_trajectory``."""
        if self._traj_sub is not None:
            return self._traj_sub.topic_name
        return self.resolve_topic_name('~/joint_trajectory')

    def _stop_for_writer(self, reason: str) -> None:
        """Stop for the input guard (writer_policy stop): one zero command, exit 1 (``reason``)."""
        with self._lock:
            tag = (None if not self._lockstep or self._last_ns is None
                   else self._last_ns + self._h_ns)
            zero = [0.0] * len(self._joints)
            self._cmd = None
        self.commands_out.publish_cdr(encode_command_cdr(zero, tag),
                                      lambda: encode_command(zero, tag), sign=self._sign)
        self.exit_request.request(1, reason)

    # ------------------------------------------------------------------ properties
    @property
    def joints(self) -> tuple[str, ...]:
        """Joint names, in command order."""
        return self._joints

    @property
    def controller(self) -> Any:
        """The core controller of the law (read it between cycles only)."""
        return self._law.core

    @property
    def counters(self) -> dict[str, int]:
        """A snapshot of the node's counters."""
        with self._lock:
            self._sync_param_rejections()
            return self._counters.as_dict()

    # ------------------------------------------------------------------ inputs
    def on_joint_state(self, msg: JointState | JointStateData | bytes) -> None:
        """Handle a measured joint state ``y_k`` (CDR bytes or message).

        Called by the subscription or, composed, by the producer's outlet in-process.
        """
        out = None
        msg = self._guard.admit('joint_states', msg)  # an allowed writer's, untagged; or None
        if msg is None:
            return
        with self._lock:
            try:
                data = self._js_codec.read(msg)
                y = validate_joint_state(data, self._joints,
                                         need_velocity=self._law.needs_velocity)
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
            self._newest_state_ns = ns
            repeated = ns == last
            fresh = self._watch.state(now, repeated)
            if repeated:
                # already answered: send the same command again, never step twice (with
                # lockstep the plant's re-publish of state 0, input; without, a frozen
                # stamp, not answered once the watchdog tripped)
                self._counters.inc('repeated_states')
                if fresh:
                    self._resume(now)
                if not self._tripped and self._cmd is not None:
                    self._counters.inc('commands')
                    out = (None, self._cmd)
            elif self._paired:
                if self._tripped:  # states back after a loss: the reference gets its time too
                    self._watch.reference(now, repeated=False)
                if not self._ref_held and self._watch.reference_lost(now):
                    self._lose_reference(now)
                if self._ref_held:
                    out = self._cycle(ns, y, self._held_point(y), now, 'held')
                else:
                    pair = self._pairer.add_a(ns, y)
                    if pair is not None:
                        out = self._cycle(ns, pair[0], pair[1], now, 'paired')
                    else:
                        self._waiting = (ns, y)
            else:
                r, source = self._scheduled(y, ns)
                out = self._cycle(ns, y, r, now, source)
            note, self._note = self._note, None
        if note is not None:
            self.get_logger().info(note)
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
                r = validate_joint_state(data, self._joints,
                                         need_velocity=self._law.needs_velocity)
            except Rejected as exc:
                key = 'rejected_reference_' + exc.key.removeprefix('rejected_')
                self._counters.reject(key, f'reference: {exc}')
                return
            self._counters.inc('references')
            if not self._paired:  # a latest value: held from now on, stamp not used
                self._schedule.hold(r[0], r[1], self._schedule_now(), 'latest')
                return
            ns = data.stamp_ns
            last = self._last_ns
            now = time.monotonic()
            if last is not None and ns <= last:
                if ns == last:
                    self._counters.inc('repeated_references')
                    self._watch.reference(now, repeated=True)
                else:
                    self._counters.reject('stale_stamps', f'reference stamped {ns} ns is older '
                                          f'than the last answered {last} ns')
                return
            self._watch.reference(now, repeated=False)
            if self._ref_held:
                self._ref_held = False
                self._note = 'paired reference back: pairing by stamp again'
            pair = self._pairer.add_b(ns, r)
            if pair is not None:
                out = self._cycle(ns, pair[0], pair[1], now, 'paired')
            note, self._note = self._note, None
        if note is not None:
            self.get_logger().info(note)
        if out is not None:
            self._emit(out)

    def on_trajectory(self, msg: JointTrajectory) -> None:
        """Handle a ``trajectory_msgs/JointTrajectory`` on ``~/joint_trajectory``.

        Validated (:func:`fost_controller.core.trajectory.validate_points`), started at its
        header stamp (zero = now, node clock) and scheduled
        (:meth:`~fost_controller.core.trajectory.ReferenceSchedule.accept`): it replaces the
        rest of the current reference. A refused one is counted (``rejected_trajectory_*``)
        and logged with the reason; nothing changes.
        """
        stamp = msg.header.stamp
        start_ns = stamp.sec * 1_000_000_000 + stamp.nanosec
        with self._lock:
            now_ns = self._schedule_now()
            no_state = self._newest_state_ns is None
        if self._stamp_time and no_state:
            self._counters.reject('rejected_trajectory_no_state',
                                  'joint_trajectory: reference_time stamp and no joint state '
                                  'yet to start it at; send it once the states arrive')
            return
        try:
            pts = validate_points(
                list(msg.joint_names), self._joints,
                [p.time_from_start.sec + p.time_from_start.nanosec * 1e-9 for p in msg.points],
                [list(p.positions) for p in msg.points],
                [list(p.velocities) for p in msg.points])
            with self._lock:
                knots = self._schedule.accept(pts, start_ns, now_ns)
        except TrajectoryError as exc:
            self._counters.reject(f'rejected_trajectory_{exc.key}', f'joint_trajectory: {exc}')
            return
        self._counters.inc('trajectories')
        when = 'now' if start_ns == 0 or start_ns <= now_ns else (
            f'in {(start_ns - now_ns) * 1e-9:.3f} s')
        self.get_logger().info(
            f'joint_trajectory accepted: {len(msg.points)} points to '
            f'{pts.times[-1]:g} s after its start ({when}), {knots} knots, velocities '
            f"{'given' if pts.velocities is not None else 'by finite differences'}")

    def _schedule_now(self) -> int:
        """Return the present of the schedule (ns): the node clock, or the newest state stamp.

        ``reference_time`` stamp before any state: 0 (a held point is then held from the start).
        """
        if self._stamp_time:
            return 0 if self._newest_state_ns is None else self._newest_state_ns
        return self.get_clock().now().nanoseconds

    def _scheduled(self, y: _Sample, ns: int) -> tuple[_Sample, str]:
        """Return the scheduled reference for the state stamped ``ns`` (holding ``y`` if none).

        Sampled at ``ns`` (``reference_time`` stamp) or at the node clock now (clock).
        """
        now_ns = self._schedule_now()
        if self._schedule.empty:
            self._schedule.hold(y[0], None, now_ns, 'first_state')
            self._note = (f'no reference yet: holding the first measured position '
                          f'{np.round(y[0], 6).tolist()} rad')
        pt = self._schedule.sample(now_ns)
        if pt is None:  # a held point scheduled later than now (clock stepped back)
            self._schedule.hold(y[0], None, now_ns, 'first_state')
            pt = self._schedule.sample(now_ns)
        assert pt is not None  # a point held from now_ns on is in effect at now_ns
        return (pt.position, pt.velocity), pt.source

    def _held_point(self, y: _Sample) -> _Sample:
        """Paired, reference lost: its last point (velocity zero), else ``y``'s positions."""
        pos = self._held[0] if self._held is not None else y[0]
        return pos, np.zeros(len(self._joints))

    def _lose_reference(self, now: float) -> None:
        """Paired: the reference stream is lost; answer the states with its last point."""
        self._ref_held = True
        self._pairer.clear()
        self._counters.inc('reference_losses')
        held = (np.round(self._held[0], 6).tolist() if self._held is not None
                else 'the measured position')
        self._note = (f'paired reference lost (none fresh for more than state_timeout = '
                      f'{self._state_timeout:g} s): holding its last point {held} rad and '
                      'regulating until it returns')

    def _on_watchdog(self) -> None:
        """Check a paired reference for loss, then the joint states (the mixin)."""
        if self._paired:
            out = None
            now = time.monotonic()
            with self._lock:
                if (not self._tripped and not self._ref_held
                        and self._watch.reference_lost(now) and self._watch.verdict(now) is None):
                    self._lose_reference(now)
                    w, self._waiting = self._waiting, None
                    if w is not None and (self._last_ns is None or w[0] > self._last_ns):
                        out = self._cycle(w[0], w[1], self._held_point(w[1]), now, 'held')
                note, self._note = self._note, None
            if note is not None:
                self.get_logger().warning(note)
            if out is not None:
                self._emit(out)
        super()._on_watchdog()

    def _on_pairer_drop(self, ns: int, which: str) -> None:
        stream = 'joint state' if which == 'a' else 'reference'
        self._counters.reject('unpaired_dropped', f'{stream} stamped {ns} ns found no partner')

    # ------------------------------------------------------------------ the cycle
    def _cycle(self, ns: int, ys: _Sample, rs: _Sample, now: float,
               source: str) -> tuple[ControllerState | None, _Command]:
        """Compute cycle ``ns`` under the lock; return the messages to publish.

        ``source``: where ``rs`` came from (``ControllerState.reference_source``).
        """
        self._watch.cycle(now, paired=source == 'paired')
        self._waiting = None
        if source == 'paired':
            self._held = rs
        self._resume(now)
        if self._dirty:
            self._apply_staged()
        (y, yd), (r, rd) = ys, rs
        u_unsat, rows = self._law.step(r, rd, y, yd)
        lim = self._effort_limit
        u = np.clip(u_unsat, -lim, lim, out=self._u)
        values = u.tolist()
        tag = ns if self._lockstep else None
        cmd = self._cmd = (encode_command_cdr(values, tag), values, tag)
        prev = self._prev_cycle_ns
        if prev is not None and abs(ns - prev - self._h_ns) > max(1, self._h_ns // 100):
            self._counters.inc('irregular_intervals')
            if not self._warned_irregular:
                self._warned_irregular = True
                self.get_logger().warning(
                    f'cycle interval {(ns - prev) * 1e-9:.6g} s differs from h = '
                    f'{self._h:g} s (counted in irregular_intervals; the GL operators '
                    'assume samples h apart; reported once)')
        self._prev_cycle_ns = ns
        self._last_ns = ns
        state = None
        # the state is filled and written only when someone reads it (~40 us a cycle)
        if self._publish_state and self.state_out.observed:
            state = self._state_msgs.cycle(ns, self._cycle_index, source, r, y, u, rows)
        self._cycle_index += 1
        self._counters.inc('cycles')
        self._counters.inc('commands')
        return state, cmd

    def _emit(self, out: tuple[ControllerState | None, _Command | None]) -> None:
        state, cmd = out
        # the command first: the loop's output does not wait for the observers' report
        if cmd is not None:
            data, values, tag = cmd
            self.commands_out.publish_cdr(data, lambda: encode_command(values, tag),
                                          sign=self._sign)
        if state is not None:
            self.state_out.publish(state)

    def _apply_staged(self) -> None:
        for i, g in self._pending_gains.items():
            self._law.set_gains(i, g)
        self._pending_gains.clear()
        for name, value in self._pending_options.items():
            setattr(self, '_' + name, value)
        self._pending_options.clear()
        self._dirty = False

    # ------------------------------------------------------------------ parameters
    def _pre_set_parameters(self, params: list[Parameter]) -> list[Parameter]:
        # every runtime set request passes here; accepted ones reach the post-set callback
        self._param_attempts += 1
        return coerce_request(self, params)

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        reason = request_refusal(params, self._gain_specs, self._gain_values, self._live_gains)
        if reason is not None:
            self._counters.last_rejection = f'param_rejections: {reason}'
            self.get_logger().warning(f'parameter change rejected: {reason}')
            return SetParametersResult(successful=False, reason=reason)
        if self._ready:
            self._param_note = [(p.name, self.get_parameter(p.name).value, p.value)
                                for p in params]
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
                elif p.name in ('state_timeout', 'timeout_rate'):
                    setattr(self, '_' + p.name, float(p.value))
                    restart_watchdog = True
                elif p.name == 'timeout_policy':
                    self._timeout_policy = str(p.value)  # from the next loss command on
            for i in changed:
                self._pending_gains[i] = dict(self._gain_values[i])
            self._dirty = bool(self._pending_gains or self._pending_options)
        if restart_watchdog:
            self._start_watchdog()
        notes, self._param_note = self._param_note, []
        if notes:
            self.get_logger().info('parameter changed: ' + ', '.join(
                f'{name} {old!r} -> {new!r}' for name, old, new in notes)
                + ' (from the next cycle)')

    def _sync_param_rejections(self) -> None:
        """Bring ``param_rejections`` up to date: set requests that did not succeed."""
        with self._lock:
            rejected = self._param_attempts - self._param_accepts
            self._counters.inc('param_rejections',
                               rejected - self._counters.get('param_rejections'))

    # ------------------------------------------------------------------ reset, watchdog, counters
    def _on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Any:
        with self._lock:
            self._law.reset()
            cycles = self._cycle_index
            self._cycle_index = 0
            self._last_ns = None
            self._prev_cycle_ns = None
            self._pairer.clear()
            self._waiting = None
        response.success = True
        response.message = (
            f'reset {self._ctype} controller: cleared the error and U '
            f'histories (L = {self._memory} samples) of joints {list(self._joints)}, the '
            f'cycle counter (was {cycles}), the last answered stamp and the inputs waiting for '
            'a partner; gains and parameters kept')
        self.get_logger().info(response.message)
        return response

    def outlets(self) -> tuple[Outlet | None, ...]:
        """Return the outlets whose readers :meth:`close` waits for."""
        return (self.commands_out, self.state_out)


def main(args=None) -> int:  # the spelling test_install_layout looks for
    """Run the controller node until SIGINT/SIGTERM (exit 2 on a configuration error).

    ``args`` (``list[str] | None``) are the command-line arguments for ``rclpy.init``
    (``--ros-args ...``); None reads ``sys.argv``.
    """
    return node_main(ControllerNode, 'controller_node', args)


if __name__ == '__main__':
    sys.exit(main())
