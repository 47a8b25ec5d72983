"""ROS 2 node of the reference trajectory, eqs. 43-45 (step 2 of ``docs/design.md``).

For every plant state it receives (``/joint_states``, stamp ``t_k``; only the stamp is read),
the node publishes ``/reference`` (``sensor_msgs/JointState``) stamped ``t_k``: position
``r_k = Reference.at_step(k, h)`` (``A sin(2 pi f t + phi_i)``, rad, from
:class:`arm_sim.signals.Reference`) and velocity ``dr/dt = A 2 pi f cos(2 pi f t + phi_i)``
(rad/s). ``k = round(t / h)`` and the time fed to the core is ``k * h``, exactly as in the
offline simulator. With ``publish_ahead`` (default) state ``k`` also sends ``r_{k+1}``, so the
reference hop leaves the loop's critical path; a repeated stamp is answered again with both.

Entry points: :class:`ReferenceNode` (:meth:`ReferenceNode.on_joint_state`,
:attr:`ReferenceNode.reference_out` for in-process composition) and ``main``. Repeated and
off-grid stamps, ``publish_ahead``, parameters and composition: ``docs/design.md``, "Nodes in
detail"; parameters: ``reference_node --help``.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Collection
from typing import Any

import numpy as np
from fost_ros.cdr import JointStateCodec, JointStateData, header_stamp_ns
from fost_ros.composition import Outlet
from fost_ros.graph_node import GraphNode
from fost_ros.input_guard import InputGuard
from fost_ros.params import declare
from fost_ros.qos import QOS_DATA, QOS_DATA_PUB
from fost_ros.runtime import node_main
from fost_ros.stamps import NS_PER_S, step_ns
from fost_ros.validation import Rejected
from rcl_interfaces.msg import SetParametersResult
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from arm_sim.signals import Reference, ReferenceConfig

__all__ = ['WIRABLE_INPUTS', 'ReferenceNode', 'main']

WIRABLE_INPUTS = ('joint_states',)
_COUNTER_NAMES = ('published', 'offgrid', 'repeated_stamps', 'backwards_stamps',
                  'rejected_encoding')
_LIVE = ('amplitude', 'frequency_hz', 'phases')


class ReferenceNode(GraphNode):
    """Publishes the reference ``r(t_k)`` for every plant state stamped ``t_k``.

    Parameters
    ----------
    wired_inputs : collection of str
        ``('joint_states',)`` when a container delivers the plant's states through
        :meth:`on_joint_state`.
    **node_kwargs
        Passed to :class:`rclpy.node.Node` (``node_name`` defaults to ``'reference'``).

    """

    wirable = WIRABLE_INPUTS
    default_name = 'reference'
    counter_names = _COUNTER_NAMES

    def __init__(self, *, wired_inputs: Collection[str] = (), **node_kwargs: Any) -> None:
        super().__init__(wired_inputs=wired_inputs, **node_kwargs)
        wired = self.wired
        inf = math.inf
        joints = list(declare(self, 'joints', ['joint1', 'joint2', 'joint3'],
                              'Joint names of the published reference, one per phase.',
                              read_only=True))
        h = declare(self, 'h', 1e-3, 'Step h (s) of the plant: k = round(t / h), r evaluated at '
                    'k * h.', read_only=True, limits=(0.0, 1.0))
        self._ahead = bool(declare(self, 'publish_ahead', True, 'On state k also publish '
                                   'r_{k+1} (once), so that consumers hold it before state k+1 '
                                   'arrives (the reference hop leaves the critical path).',
                                   read_only=True))
        amplitude = declare(self, 'amplitude', 1.0, 'Amplitude A (rad) of eqs. 43-45, >= 0.',
                            limits=(0.0, inf))
        frequency = declare(self, 'frequency_hz', 0.1, 'Frequency f (Hz), >= 0; the paper has '
                            '0.2 pi rad/s = 0.1 Hz.', limits=(0.0, inf))
        phases = declare(self, 'phases', [0.0, -math.pi / 4.0, -math.pi / 2.0],
                         'Phases phi_i (rad) of joints 1-3 (paper: 0, -pi/4, -pi/2).')
        try:
            if len(joints) != 3 or len(set(joints)) != 3:
                raise ValueError(f'joints = {joints!r}: 3 distinct joint names expected')
            if not (isinstance(h, float) and math.isfinite(h) and h > 0.0):
                raise ValueError(f'h = {h!r} is out of range; valid range: finite > 0 (s)')
            self._config = ReferenceConfig(amplitude, frequency, tuple(phases))
        except ValueError:
            self.destroy_node()
            raise
        self._joints = joints
        self._h = float(h)
        self._ref = Reference(self._config)
        self._last_ns: int | None = None
        self._ahead_ns: int | None = None  # the stamp published ahead, not yet asked for
        self._codec = JointStateCodec(joints, n_velocity=3, n_effort=0)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._post_set_parameters)
        self.reference_out = Outlet(self.create_publisher(JointState, 'reference', QOS_DATA_PUB))
        js_sub = None if 'joint_states' in wired else self.create_subscription(
            JointState, 'joint_states', self.on_joint_state, QOS_DATA, raw=True)
        # ---- writer checks and tags (fost_ros.input_guard; README "Reliability and security")
        self._guard = InputGuard(self, self._counters,
                                 lambda why: self.exit_request.request(1, why))
        self._guard.watch('joint_states', 'joint_states', js_sub, 'joint_state')
        self.start_counters()
        self.get_logger().info(f'reference {self._config} on joints {joints}, h = {h:g} s')

    # ------------------------------------------------------------------ parameters
    def _candidate(self, params: list[Parameter]) -> ReferenceConfig:
        c = {'amplitude': self._config.amplitude, 'frequency_hz': self._config.frequency_hz,
             'phases': self._config.phases}
        for p in params:
            if p.name in _LIVE:
                c[p.name] = tuple(p.value) if p.name == 'phases' else p.value
        return ReferenceConfig(c['amplitude'], c['frequency_hz'], c['phases'])

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        try:
            self._candidate(params)
        except (ValueError, TypeError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _post_set_parameters(self, params: list[Parameter]) -> None:
        if any(p.name in _LIVE for p in params):
            self._config = self._candidate(params)
            self._ref = Reference(self._config)
            self.get_logger().info(f'reference now {self._config}')

    # ------------------------------------------------------------------ values
    def values(self, ns: int) -> tuple[np.ndarray, np.ndarray, bool]:
        """``(r, dr/dt, on_grid)`` at stamp ``ns``: the core at ``k * h`` (or at ``t``)."""
        h = self._h
        k = round(ns / (h * NS_PER_S))
        on_grid = step_ns(k, h) == ns
        t = k * h if on_grid else ns / NS_PER_S
        r = self._ref.at_step(k, h) if on_grid else self._ref.value(t)
        c = self._config
        w = c.omega
        rdot = c.amplitude * w * np.cos(w * t + np.asarray(c.phases))
        return r, rdot, on_grid

    def on_joint_state(self, msg: JointState | JointStateData | bytes) -> None:
        """Publish the reference stamped like this plant state (CDR bytes or message)."""
        msg = self._guard.admit('joint_states', msg)
        if msg is None:
            return
        try:
            ns = header_stamp_ns(msg)
        except Rejected as exc:
            self._counters.reject(exc.key, str(exc))
            return
        last = self._last_ns
        repeated = ns == last
        if last is not None:
            if repeated:
                self._counters.inc('repeated_stamps')
            elif ns < last:
                self._counters.inc('backwards_stamps')
        self._last_ns = ns
        if ns != self._ahead_ns:  # else r_k went out with state k-1
            self._publish(ns)
        if self._ahead:
            k = round(ns / (self._h * NS_PER_S))
            nxt = step_ns(k + 1, self._h)
            if step_ns(k, self._h) == ns and (self._ahead_ns is None or nxt > self._ahead_ns):
                self._ahead_ns = nxt
                self._publish(nxt)
            elif repeated and nxt == self._ahead_ns:
                # a repeated state is answered with everything its first arrival sent: a reader
                # that matched late lost r_{k+1} together with r_k, and needs it at step k+1
                self._publish(nxt)

    def _publish(self, ns: int) -> None:
        r, rdot, on_grid = self.values(ns)
        if not on_grid:
            self._counters.inc('offgrid')
        pos, vel = r.tolist(), rdot.tolist()
        self._counters.inc('published')
        self.reference_out.publish_cdr(
            self._codec.encode(ns, pos, vel),
            lambda: JointStateData(ns, self._joints, pos, vel, ()).to_msg(),
            sign=self._guard.signer.joint_state)

    def outlets(self) -> tuple[Any, ...]:
        """Return the outlets whose readers :meth:`close` waits for."""
        return (self.reference_out,)


def main(args: list[str] | None = None) -> int:
    """Run the reference node until SIGINT/SIGTERM (exit 2 on a configuration error)."""
    return node_main(ReferenceNode, 'reference_node', args)


if __name__ == '__main__':
    sys.exit(main())
