"""ROS 2 node of the disturbances: input eq. 48 (step 6) and output eq. 49 (step 3).

Two independent paths, each enabled by a read-only parameter:

* input (``input_enabled``): ``commands`` -> ``commands/disturbed``, ``c_k = u_k + d(t_k)``
  with ``d = InputDisturbance.at_step(k, h)`` (:class:`arm_sim.signals.InputDisturbance`, N·m),
  ``k`` from the command's lockstep tag, which is passed on unchanged;
* output (``output_enabled``): ``joint_states`` -> ``joint_states/disturbed``,
  ``y'_k = theta_k + od_k`` with ``od_k = OutputDisturbance.sample(k)``
  (:class:`arm_sim.signals.OutputDisturbance`, rad; streaming, so steps must come in order,
  :class:`fost_ros.pairing.StepSequencer`), ``k = round(t / h)`` from the stamp.

An amplitude of 0 is exactly transparent (adding 0.0 changes no bit, the simulator adds it too).
Invalid inputs are rejected, counted and not forwarded. Entry points: :class:`DisturbanceNode`
(:meth:`~DisturbanceNode.on_command`, :meth:`~DisturbanceNode.on_joint_state` and their outlets
for in-process composition) and ``main``. Untagged commands, stamp order, parameters and
composition: ``docs/design.md``, "Nodes in detail"; parameters: ``disturbance_node --help``.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Collection
from typing import Any

import numpy as np
from fost_ros.cdr import JointStateData, decode_command, encode_command_cdr, joint_state_codec
from fost_ros.composition import Outlet
from fost_ros.graph_node import GraphNode
from fost_ros.input_guard import InputGuard
from fost_ros.pairing import StepSequencer
from fost_ros.params import declare
from fost_ros.qos import QOS_DATA, QOS_DATA_PUB
from fost_ros.runtime import node_main
from fost_ros.stamps import NS_PER_S, encode_command
from fost_ros.validation import Rejected, check_values, validate_joint_state
from rcl_interfaces.msg import SetParametersResult
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from arm_sim.signals import (
    InputDisturbance,
    InputDisturbanceConfig,
    OutputDisturbance,
    OutputDisturbanceConfig,
)

__all__ = ['WIRABLE_INPUTS', 'DisturbanceNode', 'main']

WIRABLE_INPUTS = ('commands', 'joint_states')
_COUNTER_NAMES = (
    'commands', 'untagged', 'states', 'repeated_states', 'gap_steps', 'rejected_length',
    'rejected_nonfinite', 'rejected_names', 'rejected_offgrid', 'rejected_out_of_order',
    'rejected_gap', 'rejected_encoding', 'rejected_tag',
)
_INPUT_LIVE = ('input_amplitude', 'input_t_on', 'input_t_off')


class DisturbanceNode(GraphNode):
    """Adds the input disturbance to the commands and the output disturbance to the states.

    Parameters
    ----------
    wired_inputs : collection of str
        Inputs (``'commands'``, ``'joint_states'``) a container delivers in-process.
    **node_kwargs
        Passed to :class:`rclpy.node.Node` (``node_name`` defaults to ``'disturbance'``).

    """

    wirable = WIRABLE_INPUTS
    default_name = 'disturbance'
    counter_names = _COUNTER_NAMES

    def __init__(self, *, wired_inputs: Collection[str] = (), **node_kwargs: Any) -> None:
        super().__init__(wired_inputs=wired_inputs, **node_kwargs)
        wired = self.wired
        inf = math.inf

        joints = list(declare(self, 'joints', ['joint1', 'joint2', 'joint3'],
                              'Joint names (commands are ordered so; states are matched by '
                              'name).', read_only=True))
        h = declare(self, 'h', 1e-3, 'Step h (s): k = round(t / h); signals evaluated at k * h.',
                    read_only=True, limits=(0.0, 1.0))
        max_gap = declare(self, 'max_gap', 0, 'Output path: largest forward jump (steps) of the '
                          'state stamps bridged by advancing the filter; larger jumps are '
                          'rejected. 0 in lockstep (every step arrives), e.g. 1000 in realtime.',
                          read_only=True, limits=(0, 2**31 - 1))
        self._input_enabled = bool(declare(self, 'input_enabled', True,
                                           'Disturb the command path (eq. 48).', read_only=True))
        self._output_enabled = bool(declare(self, 'output_enabled', True,
                                            'Disturb the measurement path (eq. 49).',
                                            read_only=True))
        ia = declare(self, 'input_amplitude', 0.0, 'Eq. 48 amplitude A (N*m, either sign; paper '
                     '+-0.5 ... +-5), added to all joints for input_t_on <= t < input_t_off.',
                     limits=(-inf, inf))
        ion = declare(self, 'input_t_on', 2.0, 'Eq. 48 switch-on time (s), >= 0.',
                      limits=(0.0, inf))
        ioff = declare(self, 'input_t_off', 6.0, 'Eq. 48 switch-off time (s), >= input_t_on.',
                       limits=(0.0, inf))
        oa = declare(self, 'output_amplitude', 0.0, 'Eq. 49 pulse amplitude A (rad; paper '
                     '0.05 ... 0.5).', read_only=True, limits=(-inf, inf))
        oper = declare(self, 'output_period', 4.0, 'Eq. 49 pulse period (s), > 0.',
                       read_only=True, limits=(0.0, inf))
        oduty = declare(self, 'output_duty', 0.75, 'Eq. 49 duty cycle (fraction of the period '
                        'high).', read_only=True, limits=(0.0, 1.0))
        oon = declare(self, 'output_t_on', 1.0, 'Eq. 49 gate-on time (s), >= 0.',
                      read_only=True, limits=(0.0, inf))
        otau = declare(self, 'output_tau_filter', 1.0, 'Eq. 49 filter time constant tau of '
                       '1/(tau s + 1) (s), > 0.', read_only=True, limits=(0.0, inf))
        try:
            if len(joints) != 3 or len(set(joints)) != 3:
                raise ValueError(f'joints = {joints!r}: 3 distinct joint names expected')
            self._in_cfg = InputDisturbanceConfig(ia, ion, ioff)
            out_cfg = OutputDisturbanceConfig(oa, oper, oduty, oon, otau, h)
            self._seq = StepSequencer(h, max_gap)
        except ValueError:
            self.destroy_node()
            raise
        self._joints = joints
        self._h = float(h)
        self._input = InputDisturbance.from_config(self._in_cfg)
        self._output = OutputDisturbance.from_config(out_cfg)
        self._last_od: np.ndarray | None = None
        self._state_codec = joint_state_codec(tuple(joints), 3, 3)  # the plant's layout
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._post_set_parameters)

        self.commands_out: Outlet | None = None
        self.joint_states_out: Outlet | None = None
        if self._input_enabled:
            self.commands_out = Outlet(self.create_publisher(
                Float64MultiArray, 'commands/disturbed', QOS_DATA_PUB))
            cmd_sub = None if 'commands' in wired else self.create_subscription(
                Float64MultiArray, 'commands', self.on_command, QOS_DATA,
                raw=True)
        if self._output_enabled:
            self.joint_states_out = Outlet(self.create_publisher(
                JointState, 'joint_states/disturbed', QOS_DATA_PUB))
            js_sub = None if 'joint_states' in wired else self.create_subscription(
                JointState, 'joint_states', self.on_joint_state, QOS_DATA, raw=True)
        # ---- writer checks and tags (fost_ros.input_guard; README "Reliability and security")
        self._guard = InputGuard(self, self._counters,
                                 lambda why: self.exit_request.request(1, why))
        if self._input_enabled:
            self._guard.watch('commands', 'commands', cmd_sub, 'command')
        if self._output_enabled:
            self._guard.watch('joint_states', 'joint_states', js_sub, 'joint_state')
        self.start_counters()
        self.get_logger().info(
            f'input path {"on" if self._input_enabled else "off"} ({self._in_cfg}), output path '
            f'{"on" if self._output_enabled else "off"} ({out_cfg}), wired {sorted(wired)}')

    # ------------------------------------------------------------------ parameters
    def _candidate(self, params: list[Parameter]) -> InputDisturbanceConfig:
        c = {'input_amplitude': self._in_cfg.amplitude, 'input_t_on': self._in_cfg.t_on,
             'input_t_off': self._in_cfg.t_off}
        for p in params:
            if p.name in _INPUT_LIVE:
                c[p.name] = p.value
        return InputDisturbanceConfig(c['input_amplitude'], c['input_t_on'], c['input_t_off'])

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        try:
            self._candidate(params)
        except ValueError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _post_set_parameters(self, params: list[Parameter]) -> None:
        if any(p.name in _INPUT_LIVE for p in params):
            self._in_cfg = self._candidate(params)
            self._input = InputDisturbance.from_config(self._in_cfg)
            self.get_logger().info(f'input disturbance now {self._in_cfg}')

    # ------------------------------------------------------------------ command path
    def on_command(self, msg: Float64MultiArray | bytes) -> None:
        """Add ``d(t_k)`` (eq. 48) to a command; forward it with its tag unchanged."""
        if self.commands_out is None:
            return
        msg = self._guard.admit('commands', msg)
        if msg is None:
            return
        try:
            values, tag = decode_command(msg)
            u = check_values(values, len(self._joints))
        except Rejected as exc:
            self._counters.reject(exc.key, f'command: {exc}')
            return
        if tag is None:
            self._counters.inc('untagged')
            d = self._input.scalar(self.get_clock().now().nanoseconds / NS_PER_S)
        else:
            k = round(tag / (self._h * NS_PER_S))
            d = self._input.scalar(k * self._h)  # t_k as InputDisturbance.at_step takes it
        self._counters.inc('commands')
        c = [ui + d for ui in u]
        self.commands_out.publish_cdr(encode_command_cdr(c, tag), lambda: encode_command(c, tag),
                                      sign=self._guard.signer.command)

    # ------------------------------------------------------------------ measurement path
    def on_joint_state(self, msg: JointState | bytes) -> None:
        """Add ``od_k`` (eq. 49) to a joint state's positions; forward it, stamp unchanged."""
        if self.joint_states_out is None:
            return
        msg = self._guard.admit('joint_states', msg)
        if msg is None:
            return
        try:
            data = self._state_codec.read(msg)
            validate_joint_state(data, self._joints)
            kind, k, gap = self._seq.classify(data.stamp_ns)
        except Rejected as exc:
            self._counters.reject(exc.key, f'joint state: {exc}')
            return
        if kind == 'repeat':
            self._counters.inc('repeated_states')
            od = self._last_od
        else:
            for j in range(k - gap, k):  # bridge a tolerated gap (max_gap)
                self._output.sample(j)
            if gap:
                self._counters.inc('gap_steps', gap)
            od = self._output.sample(k)
            self._last_od = od
        self._counters.inc('states')
        out = JointStateData(data.stamp_ns, data.name,
                             (np.asarray(data.position, dtype=np.float64) + od).tolist(),
                             data.velocity, data.effort)
        codec = joint_state_codec(out.name, len(out.velocity), len(out.effort))
        self.joint_states_out.publish_cdr(
            codec.encode(out.stamp_ns, out.position, out.velocity, out.effort), out.to_msg,
            sign=self._guard.signer.joint_state)

    # ------------------------------------------------------------------ diagnostics
    def outlets(self) -> tuple[Any, ...]:
        """Return the outlets whose readers :meth:`close` waits for."""
        return (self.commands_out, self.joint_states_out)


def main(args: list[str] | None = None) -> int:
    """Run the disturbance node until SIGINT/SIGTERM (exit 2 on a configuration error)."""
    return node_main(DisturbanceNode, 'disturbance_node', args)


if __name__ == '__main__':
    sys.exit(main())
