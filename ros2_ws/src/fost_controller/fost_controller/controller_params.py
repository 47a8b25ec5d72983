"""The parameters of the controller node: declaration with descriptors, defaults, checks.

Every parameter is declared through :func:`fost_ros.params.declare` (description with the
unit, read-only flag, range), as in every node of the graph. :func:`declare_structure` declares
the read-only ones and validates them (:class:`Structure`, with the nominal arm model of
``robot_description`` / ``robot_description_file`` for a spec that ``needs_model``);
:func:`declare_options` the run-time options; :func:`gain_layout` and :func:`declare_gains` the
per-joint gains ``<joint>.<ROS name>`` of the controller type's registry spec
(:mod:`fost_controller.registry`: names, units, ranges, defaults, descriptions):
``kp|kd|kupd|kupi|mu|lambda`` for the fuzzy family (live), ``kp|ki|kd|tf`` for ``pid`` and
``kp|ki|kd`` for ``computed_torque`` (read-only: the baselines' cores keep their gains).
``config/controller.yaml`` documents them.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from fost_ros.params import declare

from fost_controller import registry
from fost_controller.core.arm_model import ArmModel
from fost_controller.core.controllers import (
    ALPHA_INTEGRAL,
    DEFAULT_ALPHA_INTEGRAL,
    GL_SCHEMES,
    ControllerConfig,
)
from fost_controller.core.gl import validate_h
from fost_controller.input_watchdog import TIMEOUT_POLICIES, check_timeout_policy

__all__ = ['GAIN_PARAMETERS', 'REFERENCE_MODES', 'REFERENCE_TIMES', 'Structure',
           'declare_gains', 'declare_options', 'declare_structure', 'gain_layout']

#: Values of ``reference_mode`` (see the node's docstring and ``config/controller.yaml``):
#: ``auto`` the newest of a latest-value JointState on ``reference_topic`` and a JointTrajectory
#: on ``~/joint_trajectory``; ``latest`` the JointState only; ``trajectory`` the JointTrajectory
#: only; ``paired`` the JointState paired with each joint state by identical stamp (the lockstep
#: graphs). Without any reference the position measured at the first state is held.
REFERENCE_MODES = ('auto', 'latest', 'trajectory', 'paired')

#: Values of ``reference_time``: the time at which the scheduled reference (trajectories, held
#: points) is sampled for a joint state: ``clock`` the node's clock when the state arrives;
#: ``stamp`` the state's header stamp (the driver's sampling time).
REFERENCE_TIMES = ('clock', 'stamp')

#: Per-joint parameter suffix -> :class:`JointGains` field (the ROS name spells ``lambda``).
GAIN_PARAMETERS: dict[str, str] = {
    'kp': 'kp', 'kd': 'kd', 'kupd': 'kupd', 'kupi': 'kupi', 'mu': 'mu', 'lambda': 'lam',
}

_JOINT_NAME = re.compile(r'^[A-Za-z][A-Za-z0-9_]*$')
_INT64_MAX = 2**63 - 1


@dataclass(frozen=True)
class Structure:
    """The read-only parameters, validated (see :func:`declare_structure`)."""

    controller_type: str
    h: float
    memory: int
    joints: tuple[str, ...]
    reference_topic: str
    model: ArmModel | None  # the nominal arm (computed_torque only)
    alpha_integral: str = DEFAULT_ALPHA_INTEGRAL
    gl_scheme: str = 'direct'
    reference_mode: str = 'auto'
    reference_time: str = 'clock'
    busy_poll: bool = False


def declare_structure(node: Any) -> Structure:
    """Declare the read-only parameters and validate them.

    Raises
    ------
    ValueError
        Bad ``joints``, ``controller_type``, ``h``, ``memory`` the core rejects, or (for
        ``computed_torque``) a missing or unparsable URDF; the message names the parameter.

    """
    known = registry.names()
    ctype = declare(node, 'controller_type', 'fostfpid',
                    'Controller law: ' + ', '.join(f'{s.name} ({s.summary})'
                                                   for s in registry.specs()) + '.',
                    read_only=True, constraints='one of ' + ', '.join(known))
    joints = list(declare(node, 'joints', ['joint1', 'joint2', 'joint3'],
                          'Joint names: the order of the command vector and of '
                          'ControllerState.joints, one SISO loop each (incoming JointState '
                          'names may come in any order).', read_only=True,
                          constraints='non-empty, unique, [A-Za-z][A-Za-z0-9_]*'))
    h = declare(node, 'h', 1e-3, 'Controller sample time h (s) of the Grunwald-Letnikov '
                'operators; must equal the period of the joint-state stamps (1 ms in the '
                'graph).', read_only=True, limits=(0.0, math.inf), constraints='finite > 0')
    memory = declare(node, 'memory', 100, 'Grunwald-Letnikov memory L (samples) of D^mu e and '
                     'I^lambda U (fuzzy controllers).', read_only=True, limits=(1, _INT64_MAX),
                     constraints='integer >= 1')
    alpha_integral = declare(node, 'alpha_integral', DEFAULT_ALPHA_INTEGRAL,
                             'Place of the self-tuning factor on the integral path of eq. 41: '
                             'inside (kupi * I^lambda[alpha * U], the project default, closest '
                             "to the paper's tables) or outside (alpha * kupi * I^lambda[U], as "
                             'printed); the reading key alpha_integral (fuzzy controllers). '
                             'Use the value the gains were tuned with.',
                             read_only=True, constraints='one of ' + ', '.join(ALPHA_INTEGRAL))
    gl_scheme = declare(node, 'gl_scheme', 'direct', 'Evaluation of the GL sums: direct (L '
                        'multiply-adds per step) or blocked (the same sum, older samples once '
                        'per block; equal to rounding, faster for L >> 64).', read_only=True,
                        constraints='one of ' + ', '.join(GL_SCHEMES))
    reference_topic = declare(node, 'reference_topic', '/reference', 'Topic of the JointState '
                              'reference (position = theta_r in rad, velocity in rad/s): the '
                              'latest value (reference_mode auto, latest) or paired with '
                              'joint_states by identical stamp (paired).', read_only=True)
    reference_mode = declare(node, 'reference_mode', 'auto', 'Where the reference comes from: '
                             'auto = the newest of a JointState on reference_topic (latest '
                             'value, held) and a trajectory_msgs/JointTrajectory on '
                             '~/joint_trajectory (cubic Hermite, held at its end); latest = the '
                             'JointState only; trajectory = the JointTrajectory only; paired = '
                             'the JointState with the stamp of each joint state (lockstep '
                             'graphs; when it stops for state_timeout its last point is held). '
                             'Before any reference the position measured at the first joint '
                             'state is held.', read_only=True,
                             constraints='one of ' + ', '.join(REFERENCE_MODES))
    reference_time = declare(node, 'reference_time', 'clock', 'Time at which a trajectory or a '
                             'held point is sampled for each joint state (reference_mode auto, '
                             'latest, trajectory): clock = the node clock when the state '
                             "arrives; stamp = the state's header stamp, the driver's sampling "
                             'time (the reference of that very sample, whatever the transport '
                             'delay or a lagging /clock; a trajectory stamped 0 starts at the '
                             "newest state's stamp, header stamps are on the driver's clock, "
                             'and one sent before any state is refused).', read_only=True,
                             constraints='one of ' + ', '.join(REFERENCE_TIMES))
    busy_poll = declare(node, 'busy_poll', False, 'Run as its own process (controller_node), '
                        'poll for the next message instead of sleeping until woken: one CPU '
                        'busy at 100 %, no wake-up on the path from a joint state to its '
                        'command. For a controller on a core of its own (run_graph pins the '
                        "loop's processes in realtime; taskset); ignored inside a "
                        'graph_container.', read_only=True)
    urdf = declare(node, 'robot_description', '', 'URDF text of the arm: the nominal model of '
                   'computed_torque (ArmModel.from_urdf); empty: robot_description_file.',
                   read_only=True)
    urdf_file = declare(node, 'robot_description_file', '', 'Path of the URDF file of the arm '
                        '(used by computed_torque when robot_description is empty).',
                        read_only=True)
    if not joints or len(set(joints)) != len(joints) or not all(
            _JOINT_NAME.match(j) for j in joints):
        raise ValueError(f'parameter joints = {joints!r}: must be non-empty, unique names '
                         'matching [A-Za-z][A-Za-z0-9_]*')
    if reference_mode not in REFERENCE_MODES:
        raise ValueError(f'parameter reference_mode = {reference_mode!r} is not one of '
                         f'{REFERENCE_MODES}')
    if reference_time not in REFERENCE_TIMES:
        raise ValueError(f'parameter reference_time = {reference_time!r} is not one of '
                         f'{REFERENCE_TIMES}')
    if ctype not in known:
        raise ValueError(f'controller parameters: controller_type = {ctype!r} is not one of '
                         f'{known}')
    spec = registry.get(ctype)
    try:
        if spec.family != 'fuzzy':
            h = validate_h(h)
        else:
            ControllerConfig(controller_type=ctype, h=h, memory=memory,
                             alpha_integral=alpha_integral, gl_scheme=gl_scheme)
    except ValueError as exc:
        raise ValueError(f'controller parameters: {exc}') from None
    model = None
    if spec.needs_model:
        model = _load_model(str(urdf), str(urdf_file), ctype)
    return Structure(str(ctype), float(h), int(memory), tuple(joints), str(reference_topic),
                     model, str(alpha_integral), str(gl_scheme), str(reference_mode),
                     str(reference_time), bool(busy_poll))


def _load_model(urdf: str, urdf_file: str, ctype: str) -> ArmModel:
    """Return the nominal arm of ``robot_description`` (else ``robot_description_file``)."""
    name = 'robot_description'
    if not urdf:
        if not urdf_file:
            raise ValueError(f'controller_type {ctype} needs robot_description (URDF '
                             'text) or robot_description_file (a URDF path)')
        name = f'robot_description_file = {urdf_file!r}'
        try:
            urdf = Path(urdf_file).read_text()
        except OSError as exc:
            raise ValueError(f'{name}: cannot read it: {exc}') from None
    try:
        return ArmModel.from_urdf(urdf)
    except ValueError as exc:
        raise ValueError(f'{name}: {exc}') from None


def declare_options(node: Any, controller_type: str) -> dict[str, Any]:
    """Declare the run-time options; return name -> value (ValueError: bad timeout_policy).

    ``effort_limit`` is read-only for the baselines (their cores saturate and wind up against it).
    """
    opts = {
        'effort_limit': declare(
            node, 'effort_limit', 200.0, 'Saturation of the command: u = clip(u_unsaturated, '
            '-effort_limit, effort_limit) (N*m); paper 200.', limits=(0.0, math.inf),
            constraints='finite > 0', read_only=registry.get(controller_type).saturates),
        'state_timeout': declare(
            node, 'state_timeout', 1.0, 'Input-loss watchdog (s, wall time): with no valid, '
            'fresh joint state for this long (stopped, invalid, or only repeating the last '
            'answered stamp: frozen) the node applies timeout_policy until fresh states return '
            '(checked every min(state_timeout/10, 10 ms), never faster than timeout_rate); a '
            'paired reference silent this long is replaced by its last point, held. 0 disables. '
            "With lockstep keep it above the plant's republish_period (0.5 s).",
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
            node, 'lockstep', False, 'Tag each command with the stamp of the joint state it '
            "answers (layout.dim[0].label = 'joints@<sec>.<nanosec>'), for the lockstep plant "
            'of the graphs (their tools set it true); false (the default, a deployed '
            'controller) sends plain ros2_control effort commands.'),
        'publish_state': declare(
            node, 'publish_state', True, 'Publish fost_msgs/ControllerState on ~/state every '
            'cycle (and for every command of timeout_policy).'),
    }
    check_timeout_policy(opts['timeout_policy'])
    return opts


def gain_layout(controller_type: str, joints: Sequence[str]) -> tuple[
        dict[str, tuple[int, str]], list[dict[str, float]]]:
    """Return ``'<joint>.<ROS name>' -> (joint index, gain field)`` and the default values.

    Joint ``i`` takes the spec's defaults (:meth:`~fost_controller.registry.GainSpec.
    default_for`: the fuzzy family ``DEFAULT_GAINS[i]``, joints beyond its length its last
    entry; the baselines one value for every joint).
    """
    spec = registry.get(controller_type)
    specs: dict[str, tuple[int, str]] = {}
    values = spec.default_gains(len(joints))
    for i, joint in enumerate(joints):
        for g in spec.gains:
            specs[f'{joint}.{g.ros_name}'] = (i, g.name)
    return specs, values


def declare_gains(node: Any, controller_type: str, joints: Sequence[str],
                  values: list[dict[str, float]]) -> None:
    """Declare ``<joint>.<ROS name>`` for every joint; store the values taken into ``values``.

    Range and description from the spec's :class:`~fost_controller.registry.GainSpec`; the
    gains are read-only unless the spec's family is ``fuzzy`` (live gains).
    """
    spec = registry.get(controller_type)
    read_only = spec.family != 'fuzzy'
    for i, joint in enumerate(joints):
        for g in spec.gains:
            lo, hi = g.bounds
            value = declare(node, f'{joint}.{g.ros_name}', values[i][g.name],
                            f'{joint}: {g.description}.', read_only=read_only,
                            limits=(lo, hi), constraints=f'finite, in [{lo:g}, {hi:g}]')
            values[i][g.name] = float(value)
