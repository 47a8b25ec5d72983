"""A running controller node as the tuner's arm: parameter services and topics (rclpy).

What it uses of the controller node (``fost_controller`` controller_node, any deployment: a
real arm's driver, the MuJoCo driver, ``driver_host``, the lockstep or realtime graph): its
parameter services (the read-only ``controller_type``, ``h``, ``joints``, ``effort_limit``,
``reference_mode`` and ``reference_time``, which must be ``stamp``, are checked at start; the
18 gains are set in one ``set_parameters_atomically`` request), ``<node>/joint_trajectory``
(the tuning trajectory and the moves), and ``/joint_states`` with ``<node>/state`` paired by
stamp: a sample is ``(t_k, theta_k, thetadot_k, u_k)``, times in s since the first paired
stamp (integer nanoseconds underneath), positions in rad, speeds in rad/s, torques in N·m.

Entry point: :class:`RosArm` (:attr:`RosArm.lost` and :attr:`RosArm.rejected` count the
samples not used); every failure, a refused parameter or no sample for ``timeout`` s of wall
time, raises :class:`ArmError`. ``gate`` meters a lockstep plant run with ``recorder_window >
0`` so that every action lands at a defined cycle. Sample order, losses and the gate in full:
``docs/tuning.md``, "Tuning on the arm: what the tuner uses of the controller node".
"""

from __future__ import annotations

import heapq
import os
import time
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from fost_study.live_tuning.backend import Check, Samples
from fost_study.live_tuning.plan import Knots
from fost_study.tuning.records import vector_gains

__all__ = ['ArmError', 'RosArm']

_NS = 1_000_000_000
_ROS_FIELD = {'kp': 'kp', 'kd': 'kd', 'kupd': 'kupd', 'kupi': 'kupi', 'mu': 'mu',
              'lam': 'lambda'}


class ArmError(RuntimeError):
    """The controller node refused, did not answer, or its loop stopped."""


class RosArm:
    """The tuner's view of a running controller node (see the module notes).

    Parameters
    ----------
    node : str
        The controller node's name (``/fost_controller``).
    joint_states : str
        The arm's joint states topic.
    timeout : float
        Wall seconds to wait for the node, an answer or the next sample.
    gate : str or None
        Progress topic of a lockstep plant's ``recorder_window`` (None: no gate).
    gate_quiet : float
        Gate: wall seconds without a new sample that mean the plant is held.

    """

    def __init__(self, node: str = '/fost_controller', joint_states: str = '/joint_states',
                 timeout: float = 10.0, gate: str | None = None, gate_quiet: float = 0.2,
                 reorder: int = 200) -> None:
        import rclpy
        from builtin_interfaces.msg import Time
        from fost_msgs.msg import ControllerState
        from fost_ros.runtime import make_executor
        from rclpy.parameter_client import AsyncParameterClient
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import JointState
        from trajectory_msgs.msg import JointTrajectory

        self.remote = node if node.startswith('/') else '/' + node
        self.timeout, self.gate_quiet, self.reorder = float(timeout), float(gate_quiet), reorder
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(f'fost_tune_live_{os.getpid()}', context=self.context)
        # a driver on wall time does not wait: the C++ event queue (a tenth of the Python
        # executor's cost per message) keeps the tuner up with its 2,000 messages a second;
        # a gated lockstep plant waits for the tuner, which keeps the Python executor there
        self.executor = make_executor('single' if gate else 'events', context=self.context)
        self.executor.add_node(self.node)
        self.client = AsyncParameterClient(self.node, self.remote)
        qos = QoSProfile(depth=2000, reliability=ReliabilityPolicy.RELIABLE)
        self._js: dict[int, tuple[list[float], list[float]]] = {}
        self._cs: dict[int, list[float]] = {}
        self._ready: list[int] = []  # heap of paired stamps (ns) not yet processed
        self._epoch: int | None = None
        self._newest: int | None = None
        self._newest_pos: NDArray[np.float64] = np.zeros(3)
        self._last_processed: int | None = None
        self._last_wall = time.monotonic()
        self.lost = 0
        self.rejected = 0
        self._received = 0  # messages taken (joint states and controller states)
        self._check_node()
        self.node.create_subscription(JointState, joint_states, self._on_js, qos)
        cs_sub = self.node.create_subscription(ControllerState, f'{self.remote}/state',
                                               self._on_cs, qos)
        self._traj = self.node.create_publisher(JointTrajectory,
                                                f'{self.remote}/joint_trajectory', qos)
        self._Time = Time
        self._gate = (self.node.create_publisher(Time, gate, qos) if gate else None)
        # the controller is up: be matched with its ~/state and ~/joint_trajectory before any
        # state comes, or the report of the first one is lost (and a gated plant waits forever)
        deadline = time.monotonic() + self.timeout
        while (cs_sub.get_publisher_count() < 1 or self._traj.get_subscription_count() < 1):
            if time.monotonic() > deadline:
                raise ArmError(f'{self.remote}/state and /joint_trajectory not matched within '
                               f'{self.timeout:g} s')
            self.executor.spin_once(timeout_sec=0.01)

    # ---------------------------------------------------------------- setup
    def _call(self, future: Any, what: str) -> Any:
        self.executor.spin_until_future_complete(future, timeout_sec=self.timeout)
        if not future.done() or future.result() is None:
            raise ArmError(f'{self.remote}: no answer to {what} within {self.timeout:g} s')
        return future.result()

    def _check_node(self) -> None:
        from rclpy.parameter import parameter_value_to_python

        if not self.client.wait_for_services(timeout_sec=self.timeout):
            raise ArmError(f'{self.remote}: parameter services not available within '
                           f'{self.timeout:g} s (is the node running? same ROS_DOMAIN_ID?)')
        names = ['controller_type', 'h', 'joints', 'effort_limit', 'reference_mode',
                 'reference_time']
        res = self._call(self.client.get_parameters(names), 'get_parameters')
        v = dict(zip(names, (parameter_value_to_python(x) for x in res.values), strict=True))
        from fost_controller import registry

        fuzzy = registry.fuzzy_names()
        if v['controller_type'] not in fuzzy:
            raise ArmError(f'{self.remote} runs controller_type {v["controller_type"]!r}: live '
                           f'tuning needs live gains ({fuzzy})')
        if v['reference_mode'] not in ('auto', 'trajectory'):
            raise ArmError(f'{self.remote} has reference_mode {v["reference_mode"]!r}: it '
                           'ignores ~/joint_trajectory (start it with reference_mode auto or '
                           'trajectory)')
        if v['reference_time'] != 'stamp':
            raise ArmError(f'{self.remote} has reference_time {v["reference_time"]!r}: it '
                           'samples its trajectory at its own clock, which may lag the states '
                           "(the episodes are timed on the states' stamps; start it with "
                           'reference_time stamp)')
        self.controller_type = str(v['controller_type'])
        self.h = float(v['h'])
        self.joints = list(v['joints'])
        self.effort_limit = float(v['effort_limit'])
        self._h_ns = round(self.h * _NS)

    def gains(self) -> list[float]:
        """Return the node's 18 gains in force (``kp1, kd1, kupd1, kupi1, mu1, ...``)."""
        from rclpy.parameter import parameter_value_to_python

        from fost_study.tuning.space import FIELDS

        names = [f'{j}.{_ROS_FIELD[f]}' for j in self.joints for f in FIELDS]
        res = self._call(self.client.get_parameters(names), 'get_parameters')
        return [float(parameter_value_to_python(v)) for v in res.values]

    # ---------------------------------------------------------------- input
    def _on_js(self, msg: Any) -> None:
        self._received += 1
        ns = msg.header.stamp.sec * _NS + msg.header.stamp.nanosec
        names = list(msg.name)
        if any(j not in names for j in self.joints) or len(msg.position) != len(names):
            self.rejected += 1  # not this arm's state: never scored
            return
        order = [names.index(j) for j in self.joints]
        # a driver without velocities: 0 (the velocity limit then cannot trip)
        vel = ([msg.velocity[i] for i in order] if len(msg.velocity) == len(names)
               else [0.0] * len(order))
        self._js[ns] = ([msg.position[i] for i in order], vel)
        self._pair(ns)

    def _on_cs(self, msg: Any) -> None:
        self._received += 1
        if msg.header.frame_id:  # a timeout policy's report answers no state
            return
        ns = msg.header.stamp.sec * _NS + msg.header.stamp.nanosec
        by = {j.name: j.effort for j in msg.joints}
        self._cs[ns] = [by[j] for j in self.joints]
        self._pair(ns)

    def _pair(self, ns: int) -> None:
        if ns in self._js and ns in self._cs:
            if self._last_processed is not None and ns <= self._last_processed:
                return
            heapq.heappush(self._ready, ns)
            if self._epoch is None:
                self._epoch = ns
            if self._newest is None or ns > self._newest:
                self._newest = ns
                self._newest_pos = np.array(self._js[ns][0])
            self._last_wall = time.monotonic()

    def _spin(self) -> None:
        self.executor.spin_once(timeout_sec=0.02)
        self._drain()
        if time.monotonic() - self._last_wall > self.timeout:
            raise ArmError(f'no joint state answered by {self.remote} for {self.timeout:g} s '
                           '(is the arm running?)')

    def _drain(self, limit: int = 100_000) -> None:
        """Take every message already waiting (a driver on wall time does not wait for us).

        Gated (a lockstep plant held by the tuner's progress): nothing, the plant waits.
        """
        if self._gate is not None:
            return
        for _ in range(limit):
            before = self._received
            self.executor.spin_once(timeout_sec=0.0)
            if self._received == before:
                return

    def _wait_first(self) -> None:
        self._last_wall = time.monotonic()
        while self._newest is None:
            self._spin()

    def _wait_held(self) -> None:
        """Gate: wait until no new sample came for ``gate_quiet`` s (the plant is held)."""
        if self._gate is None:
            return
        while time.monotonic() - self._last_wall < self.gate_quiet:
            self.executor.spin_once(timeout_sec=0.01)

    def _s(self, ns: int) -> float:
        return (ns - (self._epoch or 0)) / _NS

    # ---------------------------------------------------------------- Arm
    def now(self) -> float:
        """Seconds (since the first paired stamp) of the newest answered state."""
        self._wait_first()
        self._wait_held()
        self._drain()  # the newest the arm has sent, not the newest taken so far
        return self._s(self._newest or 0)

    def position(self) -> NDArray[np.float64]:
        """Joint positions (rad) of the newest answered state."""
        self._wait_first()
        self._wait_held()
        self._drain()
        return self._newest_pos.copy()

    def set_gains(self, x18: Sequence[float]) -> None:
        """Set the 18 gains in one atomic request; ArmError with the node's reason if refused."""
        from rclpy.parameter import Parameter

        self._wait_held()
        params = [Parameter(f'{j}.{_ROS_FIELD[f]}', value=float(v))
                  for j, block in zip(self.joints, vector_gains(x18), strict=True)
                  for f, v in block.items()]
        res = self._call(self.client.set_parameters_atomically(params),
                         'set_parameters_atomically')
        if not res.result.successful:
            raise ArmError(f'{self.remote} refused the gains: {res.result.reason}')

    def send(self, knots: Knots, t0: float, immediate: bool = False) -> None:
        """Publish ``knots`` as a JointTrajectory started at ``t0`` (s since the first stamp).

        ``immediate``: header stamp 0, the node starts it on reception (never refused as past).
        """
        from builtin_interfaces.msg import Duration
        from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

        self._wait_held()
        msg = JointTrajectory()
        stamp = 0 if immediate else (self._epoch or 0) + round(t0 * _NS)
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, _NS)
        msg.joint_names = list(self.joints)
        for t, p, v in zip(knots.times, knots.positions, knots.velocities, strict=True):
            ns = round(float(t) * _NS)
            pt = JointTrajectoryPoint(positions=[float(a) for a in p],
                                      velocities=[float(a) for a in v])
            pt.time_from_start = Duration(sec=ns // _NS, nanosec=ns % _NS)
            msg.points.append(pt)
        self._traj.publish(msg)
        if self._gate is not None:  # let it arrive before the plant goes on
            deadline = time.monotonic() + 0.05
            while time.monotonic() < deadline:
                self.executor.spin_once(timeout_sec=0.01)

    def run(self, t_from: float, t_end: float, check: Check | None) -> Samples:
        """Process samples in stamp order until the one stamped ``t_end`` (see :class:`Arm`)."""
        self._wait_first()
        end_ns = (self._epoch or 0) + round(t_end * _NS)
        from_ns = (self._epoch or 0) + round(t_from * _NS)
        ts: list[float] = []
        th: list[list[float]] = []
        us: list[list[float]] = []
        self._last_wall = time.monotonic()
        while True:
            while self._ready:
                ns = self._ready[0]
                if ns >= end_ns:
                    return self._samples(ts, th, us, None)
                expected = (None if self._last_processed is None
                            else self._last_processed + self._h_ns)
                if expected is not None and ns > expected and len(self._ready) < self.reorder:
                    break  # wait for the missing state a while
                heapq.heappop(self._ready)
                if expected is not None and ns > expected:
                    self.lost += (ns - expected) // self._h_ns
                self._last_processed = ns
                pos, vel = self._js.pop(ns)
                u = self._cs.pop(ns)
                if self._gate is not None:
                    s, n = divmod(ns, _NS)
                    self._gate.publish(self._Time(sec=s, nanosec=n))
                if ns < from_ns:
                    continue
                t = self._s(ns)
                ts.append(t)
                th.append(pos)
                us.append(u)
                if check is not None:
                    a = check(t, np.array(pos), np.array(vel), np.array(u))
                    if a is not None:
                        return self._samples(ts, th, us, a)
            self._spin()
            self._prune()

    def _prune(self) -> None:
        """Forget unpaired inputs older than the last processed sample."""
        if self._last_processed is None:
            return
        for d in (self._js, self._cs):
            if len(d) > 4 * self.reorder:
                for k in [k for k in d if k <= self._last_processed]:
                    del d[k]

    @staticmethod
    def _samples(ts: list[float], th: list[list[float]], us: list[list[float]],
                 abort: Any) -> Samples:
        return Samples(np.array(ts), np.array(th).reshape(-1, 3), np.array(us).reshape(-1, 3),
                       abort)

    def close(self) -> None:
        """Destroy the helper node and its context."""
        import rclpy

        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
