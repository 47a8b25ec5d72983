"""The parameters of the controller node: declaration with descriptors, defaults, checks.

Every parameter is declared through :func:`fost_ros.params.declare` (description with the
unit, read-only flag, range), as in every node of the graph. :func:`declare_structure` declares
the read-only ones and validates them into a :class:`~fost_controller.core.controllers.
ControllerConfig`; :func:`declare_options` the run-time options; :func:`gain_layout` and
:func:`declare_gains` the per-joint gains ``<joint>.kp|kd|kupd|kupi|mu|lambda`` (defaults
:data:`fost_controller.core.gains.DEFAULT_GAINS`). ``config/controller.yaml`` documents them.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from typing import Any

from fost_ros.params import declare

from fost_controller.core.controllers import GAIN_MAX, ControllerConfig, ControllerType
from fost_controller.core.gains import DEFAULT_GAINS
from fost_controller.input_watchdog import TIMEOUT_POLICIES, check_timeout_policy

__all__ = ['GAIN_PARAMETERS', 'declare_gains', 'declare_options', 'declare_structure',
           'gain_layout']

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
_INT64_MAX = 2**63 - 1


def declare_structure(node: Any) -> tuple[ControllerConfig, list[str], str]:
    """Declare the read-only parameters; return ``(config, joints, reference_topic)``.

    Raises
    ------
    ValueError
        Bad ``joints``, or ``controller_type``, ``h``, ``memory`` the core rejects (the message
        names the parameter).

    """
    ctype = declare(node, 'controller_type', ControllerType.FOSTFPID.value,
                    'Controller law: fostfpid (self-tuned, eq. 41), fofpid (alpha = 1, eq. 36) '
                    'or iostfpid (mu = lambda = 1, eq. 42).', read_only=True,
                    constraints='one of ' + ', '.join(c.value for c in ControllerType))
    joints = list(declare(node, 'joints', ['joint1', 'joint2', 'joint3'],
                          'Joint names: the order of the command vector and of '
                          'ControllerState.joints, one SISO loop each (incoming JointState '
                          'names may come in any order).', read_only=True,
                          constraints='non-empty, unique, [A-Za-z][A-Za-z0-9_]*'))
    h = declare(node, 'h', 1e-3, 'Controller sample time h (s) of the Grunwald-Letnikov '
                'operators; must equal the period of the joint-state stamps (1 ms in the '
                'graph).', read_only=True, limits=(0.0, math.inf), constraints='finite > 0')
    memory = declare(node, 'memory', 100, 'Grunwald-Letnikov memory L (samples) of D^mu e and '
                     'I^lambda U.', read_only=True, limits=(1, _INT64_MAX),
                     constraints='integer >= 1')
    reference_topic = declare(node, 'reference_topic', '/reference', 'Topic of the reference '
                              '(sensor_msgs/JointState, position = theta_r in rad), paired with '
                              'joint_states by identical stamp.', read_only=True)
    if not joints or len(set(joints)) != len(joints) or not all(
            _JOINT_NAME.match(j) for j in joints):
        raise ValueError(f'parameter joints = {joints!r}: must be non-empty, unique names '
                         'matching [A-Za-z][A-Za-z0-9_]*')
    try:
        config = ControllerConfig(controller_type=ctype, h=h, memory=memory)
    except ValueError as exc:
        raise ValueError(f'controller parameters: {exc}') from None
    return config, joints, str(reference_topic)


def declare_options(node: Any) -> dict[str, Any]:
    """Declare the run-time options; return name -> value (ValueError: bad timeout_policy)."""
    opts = {
        'effort_limit': declare(
            node, 'effort_limit', 200.0, 'Saturation of the command: u = clip(u_unsaturated, '
            '-effort_limit, effort_limit) (N*m); paper 200.', limits=(0.0, math.inf),
            constraints='finite > 0'),
        'state_timeout': declare(
            node, 'state_timeout', 1.0, 'Input-loss watchdog (s, wall time): with no valid, '
            'fresh joint state or reference for this long (or, lockstep false, states that only '
            'repeat the last stamp) the node applies timeout_policy until fresh input returns; '
            "0 disables. With lockstep keep it above the plant's republish_period (0.5 s).",
            limits=(0.0, 3600.0)),
        'timeout_policy': declare(
            node, 'timeout_policy', 'zero', 'On input loss publish, at timeout_rate and '
            "untagged: 'zero' torques, 'hold' the last command again, or 'none' nothing "
            '(unsafe with an effort interface that keeps applying its last command).',
            constraints='one of ' + ', '.join(TIMEOUT_POLICIES)),
        'timeout_rate': declare(
            node, 'timeout_rate', 0.0, 'Rate (Hz, wall time) of the commands of timeout_policy '
            'on input loss; 0 = the control rate 1/h.', limits=(0.0, 1e4)),
        'lockstep': declare(
            node, 'lockstep', True, 'Tag each command with the stamp of the joint state it '
            "answers (layout.dim[0].label = 'joints@<sec>.<nanosec>'); false sends plain "
            'ros2_control commands (and repeated joint-state stamps count as frozen).'),
        'publish_state': declare(
            node, 'publish_state', True, 'Publish fost_msgs/ControllerState on ~/state every '
            'cycle (and for every command of timeout_policy).'),
    }
    check_timeout_policy(opts['timeout_policy'])
    return opts


def gain_layout(joints: Sequence[str]) -> tuple[dict[str, tuple[int, str]],
                                                list[dict[str, float]]]:
    """Return ``'<joint>.<suffix>' -> (joint index, JointGains field)`` and default values.

    Joint ``i`` defaults to ``DEFAULT_GAINS[i]``; joints beyond its length take its last entry.
    """
    specs: dict[str, tuple[int, str]] = {}
    values: list[dict[str, float]] = []
    for i, joint in enumerate(joints):
        default = DEFAULT_GAINS[min(i, len(DEFAULT_GAINS) - 1)]
        values.append({f: getattr(default, f) for f in GAIN_PARAMETERS.values()})
        for suffix, cfield in GAIN_PARAMETERS.items():
            specs[f'{joint}.{suffix}'] = (i, cfield)
    return specs, values


def declare_gains(node: Any, joints: Sequence[str], values: list[dict[str, float]]) -> None:
    """Declare ``<joint>.<suffix>`` for every joint; store the values taken into ``values``."""
    for i, joint in enumerate(joints):
        for suffix, cfield in GAIN_PARAMETERS.items():
            hi = GAIN_MAX if cfield in ('kp', 'kd', 'kupd', 'kupi') else 1.0
            value = declare(node, f'{joint}.{suffix}', values[i][cfield],
                            f'{joint}: {_GAIN_DESCRIPTIONS[suffix]}.', limits=(0.0, hi),
                            constraints=f'finite, in [0, {hi:g}]')
            values[i][cfield] = float(value)
