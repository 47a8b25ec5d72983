"""The arm and its controller stepped in this process: the measurement's backend.

The loop of ``driver_host`` (the controller loaded into the MuJoCo driver's process, the
driver ``synchronous``) without the middleware and without the wall clock: cycle ``k`` takes
state ``k`` (stamp ``k h``, the position :meth:`arm_sim.mujoco_arm.MujocoArm.measured_position`),
samples the reference schedule of the controller node
(:class:`fost_controller.core.trajectory.ReferenceSchedule`: the trajectory messages, the first
measured position held before any), steps the control law of the node
(:func:`fost_controller.control_laws.make_law`), clips ``u_k`` to ``+-effort_limit`` and hands
it to the driver's cycle (:class:`arm_sim.mujoco_arm.ArmDriver`, which applies it
``command_delay`` cycles later, integrates one period and returns state ``k + 1``). Gains set
between cycles take effect at the next one, as the node applies staged parameters. The same
cores the nodes run; what it leaves out is message transport and pacing, so it runs as fast as
the two cores compute (about 0.1 ms a cycle).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from arm_sim.mujoco_arm import ArmDriver, DriverConfig, MujocoArm, MujocoArmConfig
from fost_controller.control_laws import make_law
from fost_controller.core.trajectory import NS_PER_S, ReferenceSchedule, TrajectoryPoints
from numpy.typing import NDArray

from fost_study.live_tuning.backend import Check, Samples
from fost_study.live_tuning.plan import Knots
from fost_study.tuning.records import vector_gains

__all__ = ['DirectArm']

_JOINTS = ('joint1', 'joint2', 'joint3')


class DirectArm:
    """The driver's and the controller's cores in one loop (see the module notes).

    Parameters
    ----------
    controller : str
        A fuzzy ``controller_type`` (live gains).
    x18 : sequence of float
        Gains in force at the start.
    arm : MujocoArmConfig
        The engine (URDF, friction, damping, ...).
    command_delay : int
        Cycles between a command and its application (the driver's ``command_delay``).
    q0 : sequence of float
        Initial joint angles (rad), at rest.
    h, memory, effort_limit, alpha_integral :
        The controller node's parameters.

    """

    def __init__(self, controller: str, x18: Sequence[float], arm: MujocoArmConfig,
                 command_delay: int = 0, q0: Sequence[float] = (0.0, 0.0, 0.0),
                 h: float = 1e-3, memory: int = 100, effort_limit: float = 200.0,
                 alpha_integral: str = 'inside') -> None:
        self.h = float(h)
        self._limit = float(effort_limit)
        self._law = make_law(controller, self.h, memory, _JOINTS, list(vector_gains(x18)),
                             effort_limit, alpha_integral=alpha_integral)
        self._arm = MujocoArm(arm, q0)
        self._driver = ArmDriver(self._arm, DriverConfig(
            rate=1.0 / self.h, command_delay=int(command_delay), synchronous=True))
        self._schedule = ReferenceSchedule(3)
        self._k = 0
        self._y = self._arm.measured_position().copy()
        self._schedule.hold(self._y, None, 0, 'first_state')  # the node's first cycle
        self._yd = self._arm.qd.copy()
        self._u = np.zeros(3)

    # -------------------------------------------------------------------------- Arm
    def now(self) -> float:
        """Stamp (s) of the newest answered state, ``(k - 1) h`` (0 before any)."""
        return max(self._k - 1, 0) * self.h

    def position(self) -> NDArray[np.float64]:
        """Joint positions (rad) of the newest state."""
        return self._y.copy()

    def set_gains(self, x18: Sequence[float]) -> None:
        """Set every joint's gains (effective from the next cycle)."""
        for i, g in enumerate(vector_gains(x18)):
            self._law.set_gains(i, g)

    def send(self, knots: Knots, t0: float, immediate: bool = False) -> None:
        """Schedule ``knots`` from stamp ``t0`` (s), as the node takes a trajectory message.

        Nothing is late here: ``immediate`` changes nothing.
        """
        points = TrajectoryPoints(knots.times, knots.positions, knots.velocities)
        now_ns = self._k * round(self.h * NS_PER_S)
        self._schedule.accept(points, round(t0 * NS_PER_S), now_ns)

    def run(self, t_from: float, t_end: float, check: Check | None) -> Samples:
        """Step cycles until the state stamped ``t_end`` (s) is answered (see :class:`Arm`)."""
        k_from = math.ceil(t_from / self.h - 1e-9)
        k_end = math.ceil(t_end / self.h - 1e-9)
        ts: list[float] = []
        th: list[NDArray[np.float64]] = []
        us: list[NDArray[np.float64]] = []
        abort = None
        while self._k < k_end:
            k = self._k
            t, y, yd = k * self.h, self._y, self._yd
            u = self._cycle(k)
            if k >= k_from:
                ts.append(t)
                th.append(y)
                us.append(u)
                if check is not None:
                    abort = check(t, y, yd, u)
                    if abort is not None:
                        break
        return Samples(np.array(ts), np.array(th).reshape(-1, 3), np.array(us).reshape(-1, 3),
                       abort)

    def close(self) -> None:
        """Nothing to release."""

    # -------------------------------------------------------------------------- loop
    def _cycle(self, k: int) -> NDArray[np.float64]:
        """Answer state ``k`` and integrate to state ``k + 1``; return ``u_k`` (N·m)."""
        t_ns = k * round(self.h * NS_PER_S)
        ref: Any = self._schedule.sample(t_ns)
        if ref is None:  # as the node: a hold scheduled later than now, hold the measurement
            self._schedule.hold(self._y, None, t_ns, 'first_state')
            ref = self._schedule.sample(t_ns)
        v, _ = self._law.step(ref.position, ref.velocity, self._y, self._yd)
        u = np.clip(v, -self._limit, self._limit)
        self._u = u
        self._driver.published(float(k))
        self._driver.command(u, float(k) + 0.5)
        self._driver.cycle(float(k) + 0.75)
        self._k = k + 1
        self._y = self._arm.measured_position().copy()
        self._yd = self._arm.qd.copy()
        return u
