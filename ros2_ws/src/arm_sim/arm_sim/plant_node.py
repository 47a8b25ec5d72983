"""ROS 2 node of the simulated arm: the RK4 plant of eq. 1 at h = 1 ms (steps 1 and 7).

A thin adapter over :class:`arm_sim.dynamics.Plant` (all dynamics live there). Per step ``k``
the node publishes ``/clock`` and ``/joint_states`` (stamp ``t_k``; position ``theta_k`` rad,
velocity ``thetadot_k`` rad/s, effort ``tau_{k-1}`` N·m), takes the effort command ``c_k`` from
``commands_topic`` and integrates ``[t_k, t_k+1]`` with ``tau_k = clip(c_k, +-effort_limit)``
held (``tau_k = clip(c_{k-d})`` with ``command_delay = d``, :mod:`arm_sim.command_delay`).
``mode``: ``lockstep`` (state ``k`` waits for the command tagged ``t_k``: deterministic, equal
to the offline simulator) or ``realtime`` (a 1 kHz wall-clock loop, zero-order hold of the
latest valid command). The end of the run goes out on ``/plant/status``.

The node is split by concern: :mod:`arm_sim.plant_params` (parameter table and checks),
:mod:`arm_sim.plant_lockstep` (lockstep stepping, recorder flow control),
:mod:`arm_sim.plant_timing` (the realtime loop, zero-order hold and timing statistics) and
:mod:`arm_sim.plant_status` (``/plant/status``, the end of the run); this module holds the node
itself: configuration, publishing of the states, the input dispatch and the start-up watchdog.
Modes, start-up, timeouts, counters, topics and composition: ``docs/design.md`` ("Lockstep",
"Composition", "Nodes in detail"); parameters: ``plant_node --help``.
"""

from __future__ import annotations

import math
import sys
import threading
import time
from collections.abc import Collection
from typing import Any

import numpy as np
from builtin_interfaces.msg import Time
from fost_msgs.msg import RunStatus
from fost_ros.cdr import JointStateCodec, JointStateData, decode_command, encode_clock
from fost_ros.composition import Outlet
from fost_ros.graph_node import GraphNode
from fost_ros.input_guard import LOCKSTEP_INPUT_QOS, InputGuard
from fost_ros.qos import QOS_DATA, QOS_DATA_PUB, QOS_LATCHED
from fost_ros.runtime import node_main, steady_clock
from fost_ros.stamps import ns_to_stamp, step_ns
from fost_ros.validation import Rejected
from rcl_interfaces.msg import SetParametersResult
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from arm_sim.command_delay import CommandDelay, DelayConfig
from arm_sim.dynamics import ArmParams, Plant, PlantConfig, PlantDivergedError
from arm_sim.plant_lockstep import LockstepMixin
from arm_sim.plant_params import (
    ARM_FIELDS,
    INITIAL_STATES,
    MODES,
    PARAMETERS,
    REALTIME_LOOPS,
    check_option,
    check_realtime_spin,
    declare_parameters,
)
from arm_sim.plant_status import RunStatusMixin
from arm_sim.plant_timing import TimingMixin
from arm_sim.signals import Reference, ReferenceConfig

__all__ = ['MODES', 'PARAMETERS', 'WIRABLE_INPUTS', 'PlantNode', 'main']

#: Inputs a composing container may deliver in-process (:meth:`PlantNode.on_command`).
WIRABLE_INPUTS = ('commands',)

_COUNTER_NAMES = (
    'steps', 'accepted', 'rejected_untagged', 'rejected_stale', 'rejected_length',
    'rejected_nonfinite', 'rejected_encoding', 'republished_state0', 'after_finish',
    'rejected_future', 'late_cycles', 'overruns', 'resyncs', 'stale_commands', 'late_commands',
    'timeout_cycles',
    'untagged_commands', 'recorder_waits', 'rejected_tag',
)


class PlantNode(LockstepMixin, TimingMixin, RunStatusMixin, GraphNode):
    """The arm plant node (lockstep or real-time).

    Its input handler takes serialized (CDR) commands or message objects
    (:attr:`cdr_inputs`); it publishes serialized messages
    (:meth:`fost_ros.composition.Outlet.publish_cdr`).

    Parameters
    ----------
    wired_inputs : collection of str
        Inputs delivered in-process by a container (``'commands'``): no subscription is created
        for them; the container calls :meth:`on_command`.
    **node_kwargs
        Passed to :class:`rclpy.node.Node` (``node_name`` defaults to ``'plant'``).

    Raises
    ------
    ValueError
        A parameter the core rejects (the message names it, its value and the valid range).

    """

    wirable = WIRABLE_INPUTS
    default_name = 'plant'
    counter_names = _COUNTER_NAMES

    def __init__(self, *, wired_inputs: Collection[str] = (), **node_kwargs: Any) -> None:
        super().__init__(wired_inputs=wired_inputs, **node_kwargs)
        wired = self.wired
        v = declare_parameters(self)
        try:
            self._configure(v)
        except ValueError:
            self.destroy_node()
            raise
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._post_set_parameters)

        # ---- outputs (Outlets, so that a container can deliver in-process) and inputs
        self.clock_out = Outlet(self.create_publisher(Clock, '/clock', QOS_DATA_PUB))
        self.joint_states_out = Outlet(self.create_publisher(JointState, 'joint_states',
                                                             QOS_DATA_PUB))
        self._status_pub = self.create_publisher(RunStatus, '/plant/status', QOS_LATCHED)
        self._commands_sub = None
        if 'commands' not in wired:
            self._commands_sub = self.create_subscription(
                Float64MultiArray, self._commands_topic, self.on_command,
                QOS_DATA if self._mode == 'realtime' else LOCKSTEP_INPUT_QOS, raw=True)
        self._codec = JointStateCodec(self._joints)
        self._init_lockstep()
        if self._rec_window and self._mode == 'lockstep':
            self._rec_sub = self.create_subscription(Time, self._rec_topic,
                                                     self.on_recorder_progress, QOS_DATA, raw=True)
        # ---- writer checks and tags (fost_ros.input_guard; README "Reliability and security")
        self._guard = InputGuard(self, self._counters, self._stop_for_writer)
        self._guard.watch('commands', self._commands_topic, self._commands_sub, 'command')
        if self._rec_sub is not None:
            self._guard.watch('recorder_progress', self._rec_topic, self._rec_sub, 'other')

        # ---- run state
        self._lock = threading.Lock()
        self._tau = np.zeros(3)
        self._started = False
        self._answered = False
        self._done = False  # finished or failed
        self._state = RunStatus.RUNNING
        self._t_start = time.monotonic()
        self._last_progress = self._t_start
        self._last_publish0 = -math.inf
        self._wall_run_start: float | None = None
        self._wall_run_end: float | None = None
        self._t_first_state: float | None = None
        self._init_timing()
        self._continue_timer = self.create_timer(0.0, self._continue_loop, clock=steady_clock())
        self._continue_timer.cancel()
        self._watchdog = self.create_timer(0.05, self._on_watchdog, clock=steady_clock())
        self.start_counters(extra=self._extra_counters)
        self._publish_status(RunStatus.RUNNING, 'started')
        self.get_logger().info(
            f'plant {self._mode}: h = {self._h:g} s, duration = {self._duration:g} s '
            f'({self._n_steps or "unbounded"} steps), effort_limit = {self._limit:g} N*m, '
            f'{self._arm}, q0 = {self._plant.q.tolist()}, commands on '
            f"'{self._commands_topic}', wired inputs {sorted(wired)}; {self._guard.describe()}")

    def _stop_for_writer(self, reason: str) -> None:
        """Input guard, writer_policy stop: zero torque, no further step, the run FAILED."""
        self._pending = None
        self._latest = None
        self._tau = np.zeros(3)
        self._fail(reason)

    # ------------------------------------------------------------------ configuration
    def _configure(self, v: dict[str, Any]) -> None:
        """Validate the declared values through the core and build the plant (ValueError)."""
        joints = list(v['joints'])
        if len(joints) != 3 or len(set(joints)) != 3 or not all(joints):
            raise ValueError(f'joints = {joints!r}: the arm has 3 distinct, non-empty joint names')
        self._joints = joints
        self._arm = ArmParams(**{f: v[f] for f in ARM_FIELDS})
        config = PlantConfig(self._arm, v['h'], v['effort_limit'], v['max_velocity'])
        self._h = float(config.h)
        self._limit = float(config.effort_limit)
        if v['mode'] not in MODES:
            raise ValueError(f"mode = {v['mode']!r} is not one of {MODES}")
        self._mode = v['mode']
        duration = float(v['duration'])
        n = round(duration / self._h)
        if not math.isfinite(duration) or duration < 0 or abs(n * self._h - duration) > 1e-9 * max(
                1.0, duration):
            raise ValueError(f'duration = {duration!r} is out of range; valid range: 0 '
                             f'(unbounded) or a positive multiple of h = {self._h:g} s')
        self._duration = duration
        self._n_steps = int(n)
        init = v['initial_state']
        if init not in INITIAL_STATES:
            raise ValueError(f'initial_state = {init!r} is not one of {INITIAL_STATES}')
        if init == 'reference':
            ref = Reference(ReferenceConfig(v['reference_amplitude'], v['reference_frequency_hz'],
                                            tuple(v['reference_phases'])))
            q0, qd0 = ref.at_step(0, self._h), np.zeros(3)
        elif init == 'zero':
            q0, qd0 = np.zeros(3), np.zeros(3)
        else:
            q0, qd0 = v['initial_position'], v['initial_velocity']
        self._plant = Plant(config, q0, qd0)  # validates q0, qd0 (shape 3, finite)
        try:  # warm-up: load/compile the numba RK4 kernel now, not in the first step
            Plant(config).step(np.zeros(3))
        except PlantDivergedError:
            pass
        self._delay = CommandDelay(DelayConfig(v['command_delay']))
        self._commands_topic = str(v['commands_topic'])
        check_option('command_timeout_policy', v['command_timeout_policy'])
        if v['realtime_loop'] not in REALTIME_LOOPS:
            raise ValueError(f"realtime_loop = {v['realtime_loop']!r} is not one of "
                             f'{REALTIME_LOOPS}')
        for name in ('lockstep_timeout', 'startup_timeout', 'republish_period',
                     'stale_command_timeout', 'late_threshold', 'slice_s', 'realtime_spin'):
            check_option(name, v[name])
        self._policy = v['command_timeout_policy']
        self._lockstep_timeout = float(v['lockstep_timeout'])
        self._startup_timeout = float(v['startup_timeout'])
        self._republish_period = float(v['republish_period'])
        self._stale_timeout = float(v['stale_command_timeout'])
        self._late_threshold = float(v['late_threshold'])
        self._realtime_loop = v['realtime_loop']
        self._spin = float(v['realtime_spin'])
        check_realtime_spin(self._spin, self._h)
        self._wait_subs = int(v['wait_for_subscribers'])
        self._wait_first = bool(v['wait_for_first_command'])
        self._exit_on_finish = bool(v['exit_on_finish'])
        self._slice = float(v['slice_s'])
        m = round(float(v['clock_period']) / self._h)
        if m < 1 or abs(m * self._h - float(v['clock_period'])) > 1e-9 * max(1.0, m * self._h):
            raise ValueError(f"clock_period = {v['clock_period']!r} is out of range; valid "
                             f'range: a positive multiple of h = {self._h:g} s')
        self._clock_every = int(m)
        self._rec_window = int(v['recorder_window'])
        self._rec_topic = str(v['recorder_progress_topic'])

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        arm = {f: getattr(self._arm, f) for f in ARM_FIELDS}
        try:
            for p in params:
                if p.name in ARM_FIELDS:
                    arm[p.name] = p.value
                elif p.name in PARAMETERS:
                    check_option(p.name, p.value)
            ArmParams(**arm)
        except ValueError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _post_set_parameters(self, params: list[Parameter]) -> None:
        names = {p.name: p.value for p in params}
        if any(n in ARM_FIELDS for n in names):
            arm = {f: names.get(f, getattr(self._arm, f)) for f in ARM_FIELDS}
            self._arm = ArmParams(**arm)
            with self._lock:
                self._plant.set_params(self._arm)
            self.get_logger().info(f'arm parameters now {self._arm}')
        attrs = {'lockstep_timeout': '_lockstep_timeout', 'startup_timeout': '_startup_timeout',
                 'republish_period': '_republish_period',
                 'stale_command_timeout': '_stale_timeout', 'command_timeout_policy': '_policy'}
        for name, attr in attrs.items():
            if name in names:
                value = names[name]
                setattr(self, attr, value if name == 'command_timeout_policy' else float(value))

    # ------------------------------------------------------------------ properties
    @property
    def plant(self) -> Plant:
        """The core plant (read it between steps only)."""
        return self._plant

    @property
    def counters(self) -> dict[str, int]:
        """A snapshot of the node's counters (realtime figures included)."""
        d = self._counters.as_dict()
        d.update(self._extra_counters())
        return d

    @property
    def run_state(self) -> int:
        """``RunStatus.RUNNING``, ``FINISHED`` or ``FAILED``."""
        return self._state

    @property
    def joints(self) -> list[str]:
        """Joint names, in command order."""
        return list(self._joints)

    # ------------------------------------------------------------------ publishing
    def _publish_state(self) -> None:
        """Publish ``/clock`` (every ``clock_period``) then ``/joint_states`` for step ``k``."""
        k = self._plant.k
        ns = step_ns(k, self._h)
        x = self._plant.state.tolist()
        pos, vel, eff = x[:3], x[3:], self._tau.tolist()
        self._mark_published(k)
        if k % self._clock_every == 0 or k == 0 or (self._n_steps and k >= self._n_steps):
            self.clock_out.publish_cdr(encode_clock(ns), lambda: self._clock_msg(ns))
        self.joint_states_out.publish_cdr(
            self._codec.encode(ns, pos, vel, eff),
            lambda: JointStateData(ns, self._joints, pos, vel, eff).to_msg(),
            sign=self._guard.signer.joint_state)

    @staticmethod
    def _clock_msg(ns: int) -> Clock:
        clk = Clock()
        ns_to_stamp(ns, clk.clock)
        return clk

    # ------------------------------------------------------------------ inputs
    def on_command(self, msg: Float64MultiArray | bytes) -> None:
        """Handle an effort command (CDR bytes or message; subscription or in-process): record.

        Lockstep: only the command tagged with the awaited state's stamp is kept; the step is
        taken by :meth:`_lockstep_loop` (directly when this call is not nested inside the
        node's own publish, else when that publish returns). Realtime: the latest valid command
        becomes the held one.
        """
        now = time.perf_counter()
        msg = self._guard.admit('commands', msg)  # an allowed writer's, untagged; or None
        if msg is None:  # rejected and counted (before and after the run's end alike)
            return
        if self._done:
            self._counters.inc('after_finish')
            return
        try:
            values, tag = decode_command(msg)
        except Rejected as exc:
            self._counters.reject(exc.key, str(exc))
            return
        if self._mode == 'realtime':
            self._on_realtime_command(values, tag, now)
            return
        self._on_lockstep_command(values, tag, now)

    # ------------------------------------------------------------------ stepping
    def _step(self, cmd: np.ndarray) -> bool:
        """Integrate one step with ``cmd``, publish the new state; False once the run ended."""
        try:
            with self._lock:
                self._tau = self._plant.step(self._delay.push(cmd))
        except PlantDivergedError as exc:
            self._fail(str(exc))
            return False
        self._counters.inc('steps')
        self._last_progress = time.monotonic()
        final = bool(self._n_steps) and self._plant.k >= self._n_steps
        if final:
            self._done = True  # an answer to the final state is not a command any more
            self._wall_run_end = time.perf_counter()
        self._publish_state()
        if final:
            self._finish()
            return False
        return True

    # ------------------------------------------------------------------ start-up, watchdog
    def start(self) -> None:
        """Publish state 0 (the watchdog also does it, once the subscribers are there)."""
        if self._started:
            return
        self._started = True
        self._last_progress = time.monotonic()
        self._t_first_state = time.perf_counter()
        self._publish_state0()
        if self._mode == 'realtime' and not self._wait_first and not self._started_loop():
            self._start_realtime()

    def _publish_state0(self) -> None:
        """Publish state 0; an answer delivered inside the publish is stepped after it."""
        self._last_publish0 = time.monotonic()
        nested, self._in_loop = self._in_loop, True
        try:
            self._publish_state()
        finally:
            self._in_loop = nested
        if self._pending is not None and not nested:
            self._lockstep_loop()

    def _on_watchdog(self) -> None:
        if self._done:
            return
        now = time.monotonic()
        if not self._started:
            subs = self.joint_states_out.publisher.get_subscription_count()
            pubs = (1 if self._commands_sub is None or not self._wait_subs
                    else self._commands_sub.get_publisher_count())
            if subs >= self._wait_subs and pubs >= 1:
                self.start()
            elif self._startup_timeout and now - self._t_start > self._startup_timeout:
                self._fail(f'{subs} of {self._wait_subs} subscribers of /joint_states and '
                           f"{pubs} publishers of '{self._commands_topic}' after "
                           f'{self._startup_timeout:g} s (wait_for_subscribers)')
            return
        if not self._answered:
            if self._startup_timeout and now - self._last_progress > self._startup_timeout:
                self._fail(f'state 0 was not answered within startup_timeout = '
                           f'{self._startup_timeout:g} s: is the controller running and '
                           f"publishing on '{self._commands_topic}'?")
            elif now - self._last_publish0 >= self._republish_period:
                self._counters.inc('republished_state0')
                self._publish_state0()
            return
        held = self._held_since
        if (held is not None and self._lockstep_timeout and self._pending is not None
                and now - max(held, self._rec_wall) > self._lockstep_timeout):
            self._fail(f'lockstep: the recorder reported no progress on {self._rec_topic!r} for '
                       f'{self._lockstep_timeout:g} s (wall) while the plant waited for it at '
                       f'step {self._plant.k} (recorder_window = {self._rec_window}; last '
                       f'recorded step {self._rec_k}): the recorder died or stalled')
            return
        if (self._mode == 'lockstep' and self._lockstep_timeout and self._pending is None
                and not self._in_loop and now - self._last_progress > self._lockstep_timeout):
            k = self._plant.k
            self._fail(f'lockstep: no command tagged t_{k} = {k * self._h:.6f} s within '
                       f'lockstep_timeout = {self._lockstep_timeout:g} s (wall): a node of the '
                       "loop (controller, disturbance, noise) died or stopped answering on "
                       f"'{self._commands_topic}'")

    def outlets(self) -> tuple[Any, ...]:
        """Return the outlets whose readers :meth:`close` waits for."""
        return (self.joint_states_out, self.clock_out)

    def close(self) -> None:
        """Stop the real-time thread, let the readers catch up (<= 0.5 s), publish counters."""
        self._rt_stop.set()
        thread = self._rt_thread
        if thread is not None and thread.is_alive() and thread is not threading.current_thread():
            thread.join(timeout=1.0)
        super().close()


def main(args: list[str] | None = None) -> int:
    """Run the plant node until the run ends (exit_on_finish), SIGINT or SIGTERM.

    Returns 0 on a clean stop, 1 when the run FAILED, 2 on a configuration error.
    """
    return node_main(PlantNode, 'plant_node', args)


if __name__ == '__main__':
    sys.exit(main())
