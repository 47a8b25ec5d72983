"""ROS 2 node of the sensor noise, eq. 50 (step 4 of ``docs/design.md``).

``/joint_states/disturbed`` (``y'_k``) and ``/reference`` (``r_k``) are paired by identical stamp
(:class:`fost_ros.pairing.StampPairer`) and ``y_k = y'_k + r_k * per * rand_k`` goes out on
``/joint_states/measured`` (stamp, names, velocity and effort passed on), with the noise from
:class:`arm_sim.signals.SensorNoise` (``rand_k = rng.uniform(-1, 1, 3)``, seeded ``seed``).
Exactly one draw per step, also at ``per = 0``, so the stream is the same in every case of a
study and equals the offline simulator's. Steps must come in order
(:class:`fost_ros.pairing.StepSequencer`): a repeated stamp (the plant's start-up re-publish)
is answered with the same draw; a stamp going backwards or jumping ahead by more than
``max_gap`` steps is rejected with a reason; a tolerated gap consumes the missing steps' draws.

Parameters: ``joints``, ``h``, ``seed`` (integer >= 0), ``hold`` (s, a multiple of ``h``),
``law`` (``uniform_pm1`` or ``uniform_01``), ``max_gap`` (read-only); ``per``
(fraction of the reference, >= 0) live, validated through
:class:`~arm_sim.signals.SensorNoiseConfig` (the generator keeps its state across a change).

Composition: ``wired_inputs`` may hold ``'joint_states'`` and ``'reference'``
(:meth:`NoiseNode.on_joint_state`, :meth:`NoiseNode.on_reference`); the output is
:attr:`NoiseNode.joint_states_out`. Every outgoing message is a new object.
"""

from __future__ import annotations

import dataclasses
import sys
from collections.abc import Collection
from typing import Any

import numpy as np
from fost_ros.cdr import JointStateData, joint_state_codec
from fost_ros.composition import Outlet
from fost_ros.graph_node import GraphNode
from fost_ros.input_guard import InputGuard
from fost_ros.pairing import StampPairer, StepSequencer
from fost_ros.params import declare
from fost_ros.qos import QOS_DATA, QOS_DATA_PUB
from fost_ros.runtime import node_main
from fost_ros.validation import Rejected, validate_joint_state
from rcl_interfaces.msg import SetParametersResult
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from arm_sim.signals import NOISE_LAWS, SensorNoise, SensorNoiseConfig

__all__ = ['WIRABLE_INPUTS', 'NoiseNode', 'main']

WIRABLE_INPUTS = ('joint_states', 'reference')
_COUNTER_NAMES = (
    'states', 'repeated_states', 'repeated_references', 'gap_steps', 'unpaired_dropped',
    'rejected_length', 'rejected_nonfinite', 'rejected_names', 'rejected_offgrid',
    'rejected_out_of_order', 'rejected_gap', 'rejected_encoding',
)


class NoiseNode(GraphNode):
    """Adds reference-proportional uniform noise to the joint positions (eq. 50).

    Parameters
    ----------
    wired_inputs : collection of str
        Inputs (``'joint_states'``, ``'reference'``) a container delivers in-process.
    **node_kwargs
        Passed to :class:`rclpy.node.Node` (``node_name`` defaults to ``'noise'``).

    """

    wirable = WIRABLE_INPUTS
    default_name = 'noise'
    counter_names = _COUNTER_NAMES

    def __init__(self, *, wired_inputs: Collection[str] = (), **node_kwargs: Any) -> None:
        super().__init__(wired_inputs=wired_inputs, **node_kwargs)
        wired = self.wired
        joints = list(declare(self, 'joints', ['joint1', 'joint2', 'joint3'],
                              'Joint names (inputs are matched by name).', read_only=True))
        h = declare(self, 'h', 1e-3, 'Step h (s) of the stamps: k = round(t / h).',
                    read_only=True, limits=(0.0, 1.0))
        per = declare(self, 'per', 0.0, 'Noise level per (fraction of the reference, >= 0; '
                      "paper 0.001 ... 0.010): y = y' + r * per * U(-1, 1).", limits=(0.0, 1e6))
        seed = declare(self, 'seed', 0, 'Seed of numpy.random.default_rng (integer >= 0): runs '
                       'are repeatable.', read_only=True, limits=(0, 2**63 - 1))
        hold = declare(self, 'hold', 1e-3, 'Sample-and-hold time of rand (s), a multiple of h: a '
                       'new draw every hold / h steps (the reading key noise_hold; 0.001 = '
                       'every step).', read_only=True, limits=(0.0, 1e6))
        law = declare(self, 'law', 'uniform_pm1', 'Law of rand (the reading key noise_law): '
                      'uniform_pm1 (U(-1, 1)) or uniform_01 (U(0, 1), MATLAB rand).',
                      read_only=True, constraints='one of ' + ', '.join(NOISE_LAWS))
        max_gap = declare(self, 'max_gap', 0, 'Largest forward jump (steps) of the stamps '
                          'bridged by drawing the missing steps; larger jumps are rejected. 0 in '
                          'lockstep.', read_only=True, limits=(0, 2**31 - 1))
        try:
            if len(joints) != 3 or len(set(joints)) != 3:
                raise ValueError(f'joints = {joints!r}: 3 distinct joint names expected')
            self._cfg = SensorNoiseConfig(per, seed, hold, h, law)
            self._seq = StepSequencer(h, max_gap)
        except ValueError:
            self.destroy_node()
            raise
        self._joints = joints
        self._rng = np.random.default_rng(seed)
        self._noise = SensorNoise.from_config(self._cfg, self._rng)
        self._last_noise: np.ndarray | None = None
        self._state_codec = joint_state_codec(tuple(joints), 3, 3)  # the plant's layout
        self._ref_codec = joint_state_codec(tuple(joints), 3, 0)
        self._pairer: StampPairer[JointStateData, np.ndarray] = StampPairer(
            capacity=64, on_drop=self._on_drop)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._post_set_parameters)
        self.joint_states_out = Outlet(self.create_publisher(
            JointState, 'joint_states/measured', QOS_DATA_PUB))
        js_sub = ref_sub = None
        if 'joint_states' not in wired:
            js_sub = self.create_subscription(JointState, 'joint_states/disturbed',
                                              self.on_joint_state, QOS_DATA, raw=True)
        if 'reference' not in wired:
            ref_sub = self.create_subscription(JointState, 'reference', self.on_reference,
                                               QOS_DATA, raw=True)
        # ---- writer checks and tags (fost_ros.input_guard; README "Reliability and security")
        self._guard = InputGuard(self, self._counters,
                                 lambda why: self.exit_request.request(1, why))
        self._guard.watch('joint_states', 'joint_states/disturbed', js_sub, 'joint_state')
        self._guard.watch('reference', 'reference', ref_sub, 'joint_state')
        self.start_counters()
        self.get_logger().info(f'sensor noise {self._cfg}, wired {sorted(wired)}')

    # ------------------------------------------------------------------ parameters
    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        try:
            for p in params:
                if p.name == 'per':
                    dataclasses.replace(self._cfg, per=p.value)
        except ValueError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _post_set_parameters(self, params: list[Parameter]) -> None:
        for p in params:
            if p.name == 'per':
                self._cfg = dataclasses.replace(self._cfg, per=p.value)
                self._noise.set_per(p.value)  # same stream, same place in the hold
                self.get_logger().info(f'sensor noise now {self._cfg}')

    # ------------------------------------------------------------------ inputs
    def on_joint_state(self, msg: JointState | bytes) -> None:
        """Offer a disturbed joint state ``y'_k``; publishes ``y_k`` once ``r_k`` is there."""
        msg = self._guard.admit('joint_states', msg)
        if msg is None:
            return
        try:
            msg = self._state_codec.read(msg)
            validate_joint_state(msg, self._joints)
        except Rejected as exc:
            self._counters.reject(exc.key, f'joint state: {exc}')
            return
        ns = msg.stamp_ns
        if self._seq.last_k is not None and self._last_noise is not None:
            try:
                if self._seq.step_of(ns) == self._seq.last_k:
                    self._counters.inc('repeated_states')
                    self._emit(msg, self._last_noise)
                    return
            except Rejected as exc:
                self._counters.reject(exc.key, f'joint state: {exc}')
                return
        pair = self._pairer.add_a(ns, msg)
        if pair is not None:
            self._process(ns, *pair)

    def on_reference(self, msg: JointState | bytes) -> None:
        """Offer a reference ``r_k``."""
        msg = self._guard.admit('reference', msg)
        if msg is None:
            return
        try:
            data = self._ref_codec.read(msg)
            r, _ = validate_joint_state(data, self._joints)
        except Rejected as exc:
            self._counters.reject(exc.key, f'reference: {exc}')
            return
        ns = data.stamp_ns
        last = self._seq.last_k
        if last is not None:
            try:
                if self._seq.step_of(ns) <= last:
                    self._counters.inc('repeated_references')
                    return
            except Rejected as exc:
                self._counters.reject(exc.key, f'reference: {exc}')
                return
        pair = self._pairer.add_b(ns, np.array(r))
        if pair is not None:
            self._process(ns, *pair)

    def _on_drop(self, ns: int, which: str) -> None:
        stream = 'joint state' if which == 'a' else 'reference'
        self._counters.reject('unpaired_dropped', f'{stream} stamped {ns} ns found no partner')

    def _process(self, ns: int, msg: JointStateData, r: np.ndarray) -> None:
        try:
            kind, k, gap = self._seq.classify(ns)
        except Rejected as exc:
            self._counters.reject(exc.key, f'joint state: {exc}')
            return
        if kind == 'repeat':  # only reached when the first state repeats before any output
            noise = self._last_noise if self._last_noise is not None else self._noise.sample(r)
        else:
            for _ in range(gap):  # a tolerated gap consumes the missing steps' draws
                self._noise.sample(r)
            if gap:
                self._counters.inc('gap_steps', gap)
            noise = self._noise.sample(r)
        self._last_noise = noise
        self._emit(msg, noise)

    def _emit(self, msg: JointStateData, noise: np.ndarray) -> None:
        names = msg.name
        pos = np.asarray(msg.position, dtype=np.float64)
        if list(names) != self._joints:  # noise is per joint: add it in the message's order
            index = {n: i for i, n in enumerate(self._joints)}
            noise = noise[[index[n] for n in names]]
        out = JointStateData(msg.stamp_ns, names, (pos + noise).tolist(), msg.velocity,
                             msg.effort)
        self._counters.inc('states')
        codec = joint_state_codec(out.name, len(out.velocity), len(out.effort))
        self.joint_states_out.publish_cdr(
            codec.encode(out.stamp_ns, out.position, out.velocity, out.effort), out.to_msg,
            sign=self._guard.signer.joint_state)

    # ------------------------------------------------------------------ diagnostics
    def outlets(self) -> tuple[Any, ...]:
        """Return the outlets whose readers :meth:`close` waits for."""
        return (self.joint_states_out,)


def main(args: list[str] | None = None) -> int:
    """Run the noise node until SIGINT/SIGTERM (exit 2 on a configuration error)."""
    return node_main(NoiseNode, 'noise_node', args)


if __name__ == '__main__':
    sys.exit(main())
