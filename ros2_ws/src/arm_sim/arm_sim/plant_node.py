"""ROS 2 node of the simulated arm: the RK4 plant of eq. 1 at h = 1 ms (steps 1 and 7).

A thin adapter over :class:`arm_sim.dynamics.Plant` (all dynamics live there). Per step ``k``
(``docs/design.md``) the node publishes ``/clock`` (``t_k``; only at ``k = 0``, every
``clock_period`` of simulated time and at the final state) and then ``/joint_states`` (stamp
``t_k``; position ``theta_k`` rad, velocity ``thetadot_k`` rad/s, effort ``tau_{k-1}`` N·m, 0 at
``k = 0``), takes the effort command ``c_k`` from ``commands_topic``
(``std_msgs/Float64MultiArray``, ordered as ``joints``) and integrates ``[t_k, t_k+1]`` with
``tau_k = clip(c_k, +-effort_limit)`` held.

Modes (parameter ``mode``):

``lockstep``
    State ``k`` is published, then the node waits for the command tagged ``t_k``
    (:func:`fost_ros.stamps.command_stamp_ns`); untagged and otherwise-tagged commands are
    dropped and counted (``rejected_untagged``, ``rejected_stale``). The run is deterministic
    and equals the offline simulator. Start-up: state 0 is re-published every
    ``republish_period`` s (wall) until it is answered, so nodes that join late are no
    deadlock. No answer within ``lockstep_timeout`` s (wall) after that, or none to state 0
    within ``startup_timeout``, ends the run FAILED (a node of the loop died). With
    ``recorder_window = W > 0`` the node also never takes step ``k`` while ``k`` is more than
    ``W`` steps past the last state a recorder reports written on ``recorder_progress_topic``
    (flow control: a recording is lossless however fast the loop runs; counted
    ``recorder_waits``); no progress for ``lockstep_timeout`` while waiting ends the run FAILED.
``realtime``
    After the same start-up handshake (``wait_for_first_command``) a steady 1 kHz wall-clock
    loop steps with a zero-order hold of the latest valid command (tagged or not). A command
    older than ``stale_command_timeout`` s (wall) is replaced per ``command_timeout_policy``
    (``zero`` torque, or ``hold`` the last). Counted and reported at the end (``/plant/status``
    detail and ``~/counters``): cycles, ``late_cycles`` (a cycle started more than
    ``late_threshold`` after its slot), ``overruns`` (more than one period late),
    ``stale_commands`` (cycles whose command did not answer the latest state), the period
    jitter p99 and the latency from publishing state ``k`` to the arrival of the command
    tagged ``t_k`` (p50, p99, microseconds). ``realtime_loop`` chooses a dedicated thread with
    ``time.perf_counter`` deadlines (default) or a 1 ms steady rclpy timer.

In both modes NaN/inf and wrong-length commands are rejected and counted and never integrated.
The node never steps from inside a callback chain it started itself: in a composed process with
in-process delivery (``graph_container --intra-process``) the command answering state ``k``
arrives synchronously inside the publish of state ``k``; :meth:`PlantNode.on_command` only
records it and the node's loop (:meth:`PlantNode._lockstep_loop`) takes the step after the
publish has returned, yielding to the executor every ``slice_s`` of wall time.

``/plant/status`` (``fost_msgs/RunStatus``, transient local): RUNNING at start, FINISHED with
``steps`` and ``sim_time`` when ``duration`` is reached (the final state ``N`` is published
first), FAILED with a detail on :class:`~arm_sim.dynamics.PlantDivergedError` or a timeout, after
which ``main`` exits non-zero. ``duration = 0`` runs until stopped.

Parameters: see :data:`PARAMETERS` (every one has a descriptor with unit and range; structural
ones are read-only; the masses, lengths and ``g`` can be changed live, validated through
:class:`~arm_sim.dynamics.ArmParams`).
"""

from __future__ import annotations

import ctypes
import math
import sys
import threading
import time
from collections.abc import Collection
from typing import Any

import numpy as np
from builtin_interfaces.msg import Time
from fost_msgs.msg import RunStatus
from fost_ros.cdr import (
    JointStateCodec,
    JointStateData,
    decode_command,
    encode_clock,
    header_stamp_ns,
)
from fost_ros.composition import Outlet
from fost_ros.graph_node import GraphNode
from fost_ros.input_guard import LOCKSTEP_INPUT_QOS, InputGuard
from fost_ros.params import descriptor
from fost_ros.qos import QOS_DATA, QOS_DATA_PUB, QOS_LATCHED
from fost_ros.runtime import node_main, steady_clock
from fost_ros.stamps import NS_PER_S, ns_to_stamp, step_ns
from fost_ros.validation import Rejected, check_values
from rcl_interfaces.msg import SetParametersResult
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from arm_sim.dynamics import ArmParams, Plant, PlantConfig, PlantDivergedError
from arm_sim.signals import Reference, ReferenceConfig

__all__ = ['MODES', 'PARAMETERS', 'WIRABLE_INPUTS', 'PlantNode', 'main']

#: Inputs a composing container may deliver in-process (:meth:`PlantNode.on_command`).
WIRABLE_INPUTS = ('commands',)
MODES = ('lockstep', 'realtime')
INITIAL_STATES = ('reference', 'zero', 'given')
TIMEOUT_POLICIES = ('zero', 'hold')
REALTIME_LOOPS = ('thread', 'timer')

_INF = math.inf
#: name -> (default, description, read_only, floating/integer range or None)
PARAMETERS: dict[str, tuple[Any, str, bool, tuple[float, float] | None]] = {
    'joints': (['joint1', 'joint2', 'joint3'],
               'Joint names, in the order of /joint_states and of the command vector.', True,
               None),
    'm1': (0.1, 'Tip mass of link 1 (kg), > 0.', False, (0.0, _INF)),
    'm2': (0.1, 'Tip mass of link 2 (kg), > 0.', False, (0.0, _INF)),
    'm3': (0.1, 'Tip mass of link 3 (kg), > 0 (the mass study varies it).', False, (0.0, _INF)),
    'l1': (0.8, 'Length of link 1 (m), > 0.', False, (0.0, _INF)),
    'l2': (0.4, 'Length of link 2 (m), > 0.', False, (0.0, _INF)),
    'l3': (0.2, 'Length of link 3 (m), > 0.', False, (0.0, _INF)),
    'g': (9.8, 'Gravitational acceleration along -y (m/s^2), >= 0.', False, (0.0, _INF)),
    'h': (1e-3, 'RK4 step and period of the published states (s), > 0.', True, (0.0, 1.0)),
    'effort_limit': (200.0, 'Torque saturation: tau = clip(c, -limit, limit) (N*m), > 0.', True,
                     (0.0, _INF)),
    'max_velocity': (1e3, 'Divergence threshold on |thetadot_i| (rad/s), > 0: beyond it the '
                     'run FAILS (PlantDivergedError).', True, (0.0, _INF)),
    'initial_state': ('reference', "Initial state: 'reference' (theta(0) = r(0) of the "
                      "reference_* parameters, at rest; the simulator's default), 'zero', or "
                      "'given' (initial_position / initial_velocity).", True, None),
    'initial_position': ([0.0, 0.0, 0.0], "theta(0) (rad) when initial_state = 'given'.", True,
                         None),
    'initial_velocity': ([0.0, 0.0, 0.0], "thetadot(0) (rad/s) when initial_state = 'given'.",
                         True, None),
    'reference_amplitude': (1.0, 'Amplitude (rad) of the reference used by initial_state = '
                            "'reference' (must match the reference node).", True, (0.0, _INF)),
    'reference_frequency_hz': (0.1, 'Frequency (Hz) of that reference.', True, (0.0, _INF)),
    'reference_phases': ([0.0, -math.pi / 4.0, -math.pi / 2.0],
                         'Phases (rad) of that reference, one per joint.', True, None),
    'mode': ('lockstep', "'lockstep' (step k waits for the command tagged t_k; deterministic) "
             "or 'realtime' (1 kHz wall-clock loop, zero-order hold).", True, None),
    'duration': (10.0, 'Run length (s of simulated time), a multiple of h; 0 = unbounded.',
                 True, (0.0, _INF)),
    'commands_topic': ('/fost_controller/commands', 'Topic of the effort commands '
                       '(std_msgs/Float64MultiArray).', True, None),
    'lockstep_timeout': (5.0, 'Lockstep: wall seconds to wait for the command answering a state '
                         'before the run FAILS (a node of the loop died); 0 = forever.', False,
                         (0.0, 3600.0)),
    'startup_timeout': (120.0, 'Wall seconds to wait for the first answer to state 0 before '
                        'the run FAILS; 0 = forever.', False, (0.0, 86400.0)),
    'republish_period': (0.5, 'Start-up: re-publish state 0 every this many wall seconds until '
                         'it is answered.', False, (0.01, 60.0)),
    'wait_for_subscribers': (0, 'Hold state 0 until /joint_states has at least this many '
                             'subscriptions (a recorder must not miss the start) and, when > 0, '
                             'commands_topic a publisher.', True, (0, 1000)),
    'wait_for_first_command': (True, 'Realtime: start the 1 kHz loop only once state 0 is '
                               'answered (closes the loop first).', True, None),
    'stale_command_timeout': (0.05, 'Realtime: a command older than this (s, wall) is replaced '
                              'per command_timeout_policy.', False, (0.0, 3600.0)),
    'command_timeout_policy': ('zero', "Realtime, command older than stale_command_timeout: "
                               "'zero' torque or 'hold' the last command.", False, None),
    'late_threshold': (5e-4, 'Realtime: a cycle starting more than this (s) after its slot is '
                       'counted late.', True, (0.0, 1.0)),
    'realtime_loop': ('thread', "Realtime loop: 'thread' (perf_counter deadlines, sleep) or "
                      "'timer' (1 ms steady rclpy timer).", True, None),
    'exit_on_finish': (False, 'End the process (exit code 0) shortly after FINISHED instead of '
                       'idling until stopped.', True, None),
    'slice_s': (0.02, 'Composed in-process lockstep: wall seconds the step loop runs before it '
                'yields to the executor.', True, (1e-4, 10.0)),
    'recorder_window': (0, 'Lockstep flow control for a recorder: never step more than this many '
                        'steps ahead of the last /joint_states stamp the recorder reports on '
                        'recorder_progress_topic (0 = do not wait). A recorder that stops '
                        'reporting for lockstep_timeout ends the run FAILED.', True,
                        (0, 1_000_000)),
    'recorder_progress_topic': ('/recorder/progress', 'Where the recorder reports its progress '
                                '(builtin_interfaces/msg/Time: the latest state it wrote).', True,
                                None),
    'clock_period': (0.01, 'Publish /clock every this many seconds of simulated time (a '
                     'multiple of h; h = every step). State 0 and the final state always '
                     'publish it. The data path carries its own stamps, so only the nodes\' '
                     'clocks (sim time) follow /clock; each tick costs every use_sim_time node a '
                     'message.', True, (0.0, 3600.0)),
}

_COUNTER_NAMES = (
    'steps', 'accepted', 'rejected_untagged', 'rejected_stale', 'rejected_length',
    'rejected_nonfinite', 'rejected_encoding', 'republished_state0', 'after_finish',
    'rejected_future', 'late_cycles', 'overruns', 'resyncs', 'stale_commands', 'late_commands',
    'timeout_cycles',
    'untagged_commands', 'recorder_waits',
)
_ARM_FIELDS = ('m1', 'm2', 'm3', 'l1', 'l2', 'l3', 'g')
_RING = 1 << 16  # wall publish times kept for the latency measurement (states)
_FUTURE_SLACK = 100  # realtime: tags up to this many steps beyond the latest state pass
_PR_SET_TIMERSLACK = 29


def _reduce_timer_slack() -> None:
    """Ask Linux for 1 ns timer slack on this thread (default 50 us): tighter sleeps."""
    if sys.platform.startswith('linux'):
        try:
            ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_TIMERSLACK, 1, 0, 0, 0)
        except (OSError, AttributeError):
            pass


def _percentile_us(values: np.ndarray, q: float) -> int:
    return int(round(float(np.percentile(values, q)) * 1e6)) if values.size else 0


class PlantNode(GraphNode):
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
        v: dict[str, Any] = {}
        for name, (default, desc, ro, rng) in PARAMETERS.items():
            kw: dict[str, Any] = {}
            if rng is not None:
                kw['ir' if isinstance(default, int) and not isinstance(default, bool)
                   else 'fp'] = rng
            v[name] = self.declare_parameter(name, default,
                                             descriptor(desc, read_only=ro, **kw)).value
        try:
            self._configure(v)
        except ValueError:
            self.destroy_node()
            raise
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._post_set_parameters)

        # ---- outputs (Outlets, so that a container can deliver in-process) and inputs
        self.clock_out = Outlet(self.create_publisher(Clock, '/clock', QOS_DATA_PUB))
        self.joint_states_out = Outlet(self.create_publisher(JointState, '/joint_states',
                                                             QOS_DATA_PUB))
        self._status_pub = self.create_publisher(RunStatus, '/plant/status', QOS_LATCHED)
        self._commands_sub = None
        if 'commands' not in wired:
            self._commands_sub = self.create_subscription(
                Float64MultiArray, self._commands_topic, self.on_command,
                QOS_DATA if self._mode == 'realtime' else LOCKSTEP_INPUT_QOS, raw=True)
        self._codec = JointStateCodec(self._joints)
        self._rec_k = -1  # the last step the recorder reported written
        self._rec_wall = time.monotonic()
        self._held_since: float | None = None
        self._rec_sub = None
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
        self._pending: np.ndarray | None = None
        self._in_loop = False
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
        self._pub_wall = np.zeros(_RING)
        self._pub_k = np.full(_RING, -1, dtype=np.int64)
        self._latencies: list[float] = []
        self._jitter: list[float] = []
        self._latest: tuple[np.ndarray, int | None, float] | None = None
        self._rt_thread: threading.Thread | None = None
        self._rt_stop = threading.Event()
        self._rt_timer: Any = None
        self._rt_n = 0
        self._rt_prev_start: float | None = None
        self._rt_t0 = 0.0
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
        self._arm = ArmParams(**{f: v[f] for f in _ARM_FIELDS})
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
        self._commands_topic = str(v['commands_topic'])
        self._check_option('command_timeout_policy', v['command_timeout_policy'])
        if v['realtime_loop'] not in REALTIME_LOOPS:
            raise ValueError(f"realtime_loop = {v['realtime_loop']!r} is not one of "
                             f'{REALTIME_LOOPS}')
        for name in ('lockstep_timeout', 'startup_timeout', 'republish_period',
                     'stale_command_timeout', 'late_threshold', 'slice_s'):
            self._check_option(name, v[name])
        self._policy = v['command_timeout_policy']
        self._lockstep_timeout = float(v['lockstep_timeout'])
        self._startup_timeout = float(v['startup_timeout'])
        self._republish_period = float(v['republish_period'])
        self._stale_timeout = float(v['stale_command_timeout'])
        self._late_threshold = float(v['late_threshold'])
        self._realtime_loop = v['realtime_loop']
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

    @staticmethod
    def _check_option(name: str, value: Any) -> None:
        if name == 'command_timeout_policy':
            if value not in TIMEOUT_POLICIES:
                raise ValueError(f'command_timeout_policy = {value!r} is not one of '
                                 f'{TIMEOUT_POLICIES}')
            return
        low_ok = (lambda x: x > 0.0) if name in ('republish_period', 'slice_s') else (
            lambda x: x >= 0.0)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
                math.isfinite(value) and low_ok(value)):
            rng = 'finite > 0' if name in ('republish_period', 'slice_s') else 'finite >= 0'
            raise ValueError(f'{name} = {value!r} is out of range; valid range: {rng} (s)')

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        arm = {f: getattr(self._arm, f) for f in _ARM_FIELDS}
        try:
            for p in params:
                if p.name in _ARM_FIELDS:
                    arm[p.name] = p.value
                elif p.name in PARAMETERS:
                    self._check_option(p.name, p.value)
            ArmParams(**arm)
        except ValueError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _post_set_parameters(self, params: list[Parameter]) -> None:
        names = {p.name: p.value for p in params}
        if any(n in _ARM_FIELDS for n in names):
            arm = {f: names.get(f, getattr(self._arm, f)) for f in _ARM_FIELDS}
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
        i = k % _RING
        self._pub_k[i] = k
        self._pub_wall[i] = time.perf_counter()
        if k % self._clock_every == 0 or k == 0 or (self._n_steps and k >= self._n_steps):
            self.clock_out.publish_cdr(encode_clock(ns), lambda: self._clock_msg(ns))
        self.joint_states_out.publish_cdr(
            self._guard.signer.joint_state(self._codec.encode(ns, pos, vel, eff)),
            lambda: JointStateData(ns, self._joints, pos, vel, eff).to_msg())

    @staticmethod
    def _clock_msg(ns: int) -> Clock:
        clk = Clock()
        ns_to_stamp(ns, clk.clock)
        return clk

    def _publish_status(self, state: int, detail: str) -> None:
        msg = RunStatus(state=state, steps=self._plant.k, sim_time=self._plant.t, detail=detail)
        msg.header.stamp = ns_to_stamp(step_ns(self._plant.k, self._h))
        self._status_pub.publish(msg)

    def _extra_counters(self) -> dict[str, int]:
        """Return the run's figures for the counters message.

        Wall time (us, from the first answer), latency percentiles (state published -> its
        command received, us) and, in realtime, cycles and the period jitter p99.
        """
        s = self.realtime_stats()
        out = {'wall_us': int(round(s['wall_s'] * 1e6)), 'latency_us_p50': s['latency_us_p50'],
               'latency_us_p99': s['latency_us_p99']}
        if self._mode == 'realtime':
            out.update(cycles=s['cycles'], jitter_us_p99=s['jitter_us_p99'])
        return out

    def realtime_stats(self) -> dict[str, Any]:
        """Real-time figures so far: cycles, rate, late %, jitter p99, latency p50/p99."""
        cycles = self._rt_n
        start = self._wall_run_start
        end = self._wall_run_end if self._wall_run_end is not None else time.perf_counter()
        wall = (end - start) if start is not None else 0.0
        lat = np.asarray(self._latencies[-200000:])
        jit = np.asarray(self._jitter[-200000:])
        late = self._counters.get('late_cycles')
        return {
            'cycles': cycles,
            'wall_s': wall,
            'rate_hz': cycles / wall if wall > 0 else 0.0,
            'late_cycles': late,
            'late_pct': 100.0 * late / cycles if cycles else 0.0,
            'overruns': self._counters.get('overruns'),
            'stale_commands': self._counters.get('stale_commands'),
            'jitter_us_p99': _percentile_us(jit, 99.0),
            'latency_us_p50': _percentile_us(lat, 50.0),
            'latency_us_p99': _percentile_us(lat, 99.0),
        }

    # ------------------------------------------------------------------ inputs
    def on_command(self, msg: Float64MultiArray | bytes) -> None:
        """Handle an effort command (CDR bytes or message; subscription or in-process): record.

        Lockstep: only the command tagged with the awaited state's stamp is kept; the step is
        taken by :meth:`_lockstep_loop` (directly when this call is not nested inside the
        node's own publish, else when that publish returns). Realtime: the latest valid command
        becomes the held one.
        """
        now = time.perf_counter()
        if self._done:
            self._counters.inc('after_finish')
            return
        msg = self._guard.admit('commands', msg)  # an allowed writer's, untagged; or None
        if msg is None:
            return
        try:
            values, tag = decode_command(msg)
        except Rejected as exc:
            self._counters.reject(exc.key, str(exc))
            return
        if self._mode == 'realtime':
            self._on_realtime_command(values, tag, now)
            return
        if tag is None:
            self._counters.reject('rejected_untagged', 'lockstep command without the '
                                  "'joints@<sec>.<nanosec>' tag of the state it answers")
            return
        awaited = step_ns(self._plant.k, self._h)
        if tag != awaited or self._pending is not None:
            why = 'again' if tag == awaited else f'while waiting for {awaited} ns'
            self._counters.reject('rejected_stale', f'command tagged {tag} ns {why}')
            return
        try:
            cmd = np.array(check_values(values, 3))
        except Rejected as exc:
            self._counters.reject(exc.key, str(exc))
            return
        self._counters.inc('accepted')
        self._record_latency(tag, now)
        self._pending = cmd
        if not self._answered:
            self._answered = True
            self._wall_run_start = now
        if not self._in_loop:
            self._lockstep_loop()

    def _record_latency(self, tag: int, now: float) -> None:
        k = round(tag / (self._h * NS_PER_S))
        i = k % _RING
        if self._pub_k[i] == k:
            self._latencies.append(now - self._pub_wall[i])
            if len(self._latencies) > 400_000:
                del self._latencies[:200_000]

    def _on_realtime_command(self, values: tuple[float, ...], tag: int | None,
                             now: float) -> None:
        latest = self._latest
        if tag is not None and latest is not None and latest[1] is not None and tag <= latest[1]:
            self._counters.reject('rejected_stale', f'command tagged {tag} ns is not newer than '
                                  f'the held one ({latest[1]} ns)')
            return
        newest = step_ns(self._plant.k + _FUTURE_SLACK, self._h)
        if tag is not None and tag > newest:  # would hold off every genuine command after it
            self._counters.reject('rejected_future', f'command tagged {tag} ns answers no '
                                  'published state (the latest is '
                                  f'{step_ns(self._plant.k, self._h)} ns)')
            return
        try:
            cmd = np.array(check_values(values, 3))
        except Rejected as exc:
            self._counters.reject(exc.key, str(exc))
            return
        self._counters.inc('accepted')
        if tag is None:
            self._counters.inc('untagged_commands')
        else:
            self._record_latency(tag, now)
            if tag < step_ns(self._plant.k, self._h):
                self._counters.inc('late_commands')
        self._latest = (cmd, tag, now)
        self._answered = True
        if self._started and not self._started_loop():
            self._start_realtime()

    # ------------------------------------------------------------------ lockstep loop
    def on_recorder_progress(self, msg: Any) -> None:
        """The recorder wrote the state stamped ``msg`` (``builtin_interfaces/Time``, CDR or
        message): steps held by ``recorder_window`` may go on."""
        msg = self._guard.admit('recorder_progress', msg)
        if msg is None:
            return
        try:
            ns = (header_stamp_ns(msg) if isinstance(msg, (bytes, bytearray, memoryview))
                  else msg.sec * NS_PER_S + msg.nanosec)
        except Rejected as exc:
            self._counters.reject(exc.key, f'recorder progress: {exc}')
            return
        k = round(ns / (self._h * NS_PER_S))
        if k > self._rec_k:
            self._rec_k = k
            self._rec_wall = time.monotonic()
        if self._pending is not None and not self._in_loop and not self._held():
            self._lockstep_loop()

    def _held(self) -> bool:
        """True while the recorder is more than ``recorder_window`` steps behind (lockstep)."""
        if self._rec_window and self._mode == 'lockstep' and (
                self._plant.k - self._rec_k > self._rec_window):
            if self._held_since is None:
                self._held_since = time.monotonic()
                self._counters.inc('recorder_waits')
            return True
        self._held_since = None
        return False

    def _lockstep_loop(self) -> None:
        """Take every step whose command is there; yield after ``slice_s`` of wall time."""
        self._in_loop = True
        deadline = time.perf_counter() + self._slice
        try:
            while self._pending is not None and not self._done:
                if self._held():  # on_recorder_progress resumes
                    return
                cmd, self._pending = self._pending, None
                if not self._step(cmd):
                    return
                if self._pending is not None and time.perf_counter() > deadline:
                    self._continue_timer.reset()  # continue from the executor, not recursively
                    return
        finally:
            self._in_loop = False

    def _continue_loop(self) -> None:
        self._continue_timer.cancel()
        if self._pending is not None and not self._in_loop:
            self._lockstep_loop()

    def _step(self, cmd: np.ndarray) -> bool:
        """Integrate one step with ``cmd``, publish the new state; False once the run ended."""
        try:
            with self._lock:
                self._tau = self._plant.step(cmd)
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

    # ------------------------------------------------------------------ realtime loop
    def _started_loop(self) -> bool:
        return self._rt_thread is not None or self._rt_timer is not None

    def _start_realtime(self) -> None:
        self._rt_t0 = time.perf_counter()
        self._wall_run_start = self._rt_t0
        self._last_progress = time.monotonic()
        if self._realtime_loop == 'timer':
            self._rt_timer = self.create_timer(self._h, self._rt_timer_cb, clock=steady_clock())
        else:
            # a thread woken at its deadline waits for the GIL at most this long (and so does a
            # command arriving on the executor thread while the loop holds it)
            sys.setswitchinterval(min(sys.getswitchinterval(), 5e-5))
            self._rt_thread = threading.Thread(target=self._rt_thread_main, name='plant-1kHz',
                                               daemon=True)
            self._rt_thread.start()

    def _rt_thread_main(self) -> None:
        _reduce_timer_slack()
        h = self._h
        while not self._rt_stop.is_set() and not self._done:
            self._rt_cycle(time.perf_counter())
            delay = self._rt_t0 + self._rt_n * h - time.perf_counter()
            if delay > 0.0:
                time.sleep(delay)

    def _rt_timer_cb(self) -> None:
        h = self._h
        now = time.perf_counter()
        # catch up every slot that is due (the rcl timer skips missed periods)
        while not self._done and self._rt_t0 + self._rt_n * h <= now + 1e-6:
            self._rt_cycle(now)
            now = time.perf_counter()

    def _rt_cycle(self, now: float) -> None:
        """One real-time cycle ``n``: step ``k = n`` with the held command, publish ``k + 1``."""
        h = self._h
        n = self._rt_n
        lateness = now - (self._rt_t0 + n * h)
        if lateness > self._late_threshold:
            self._counters.inc('late_cycles')
        if lateness > h:
            self._counters.inc('overruns')
            if lateness > 0.05:  # more than 50 slots behind: re-anchor instead of bursting
                self._counters.inc('resyncs')
                self._rt_t0 = now - n * h
        prev = self._rt_prev_start
        if prev is not None:
            self._jitter.append(abs(now - prev - h))
            if len(self._jitter) > 400_000:
                del self._jitter[:200_000]
        self._rt_prev_start = now
        latest = self._latest
        if latest is None or time.perf_counter() - latest[2] > self._stale_timeout:
            self._counters.inc('timeout_cycles')
            cmd = np.zeros(3) if self._policy == 'zero' or latest is None else latest[0]
        else:
            cmd = latest[0]
        if latest is None or (latest[1] is not None
                              and latest[1] != step_ns(self._plant.k, self._h)):
            self._counters.inc('stale_commands')
        self._rt_n = n + 1
        self._step(cmd)

    # ------------------------------------------------------------------ end of run
    def _finish(self) -> None:
        self._done = True
        self._rt_stop.set()
        self._state = RunStatus.FINISHED
        if self._wall_run_end is None:
            self._wall_run_end = time.perf_counter()
        wall = self._wall_run_end - (self._wall_run_start or self._wall_run_end)
        detail = (f'{self._plant.k} steps, {self._plant.t:.6g} s simulated in {wall:.3f} s wall '
                  f'(real-time factor {self._plant.t / wall if wall > 0 else math.inf:.3f})')
        if self._mode == 'realtime':
            s = self.realtime_stats()
            detail += (f'; realtime {s["rate_hz"]:.1f} Hz, late {s["late_pct"]:.2f} % '
                       f'(> {self._late_threshold * 1e6:.0f} us), overruns {s["overruns"]}, '
                       f'jitter p99 {s["jitter_us_p99"]} us, latency p50 {s["latency_us_p50"]} '
                       f'/ p99 {s["latency_us_p99"]} us, stale commands {s["stale_commands"]}')
        if self._t_first_state is not None and self._wall_run_start is not None:
            detail += (f'; state 0 answered {self._wall_run_start - self._t_first_state:.3f} s '
                       'after it was first published')
        self._publish_status(RunStatus.FINISHED, detail)
        self.publish_counters()
        self.get_logger().info(f'FINISHED: {detail}; counters {self.counters}')
        if self._exit_on_finish:
            self._exit_later(0.5, 0, 'finished')

    def _fail(self, detail: str) -> None:
        if self._done:
            return
        self._done = True
        self._state = RunStatus.FAILED
        self._wall_run_end = time.perf_counter()
        detail += self._guard.summary()  # names the unexpected writers, if any
        self._publish_status(RunStatus.FAILED, detail)
        self.publish_counters()
        self.get_logger().error(f'FAILED at step {self._plant.k}: {detail}')
        self.exit_request.set_code(1, detail)  # the process ends non-zero, whoever stops it
        # linger briefly so that the latched FAILED status reaches the subscribers
        self._exit_later(0.3, 1, detail)

    def _exit_later(self, delay: float, code: int, reason: str) -> None:
        """Request the exit after ``delay`` s (from any thread; the spin loop polls it)."""
        timer = threading.Timer(delay, self.exit_request.request, (code, reason))
        timer.daemon = True
        timer.start()

    def outlets(self) -> tuple[Any, ...]:
        """The outlets whose readers :meth:`close` waits for."""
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

    Returns 0 on a clean stop, 1 when the run FAILED, 2 on a configuration error."""
    return node_main(PlantNode, 'plant_node', args)


if __name__ == '__main__':
    sys.exit(main())
