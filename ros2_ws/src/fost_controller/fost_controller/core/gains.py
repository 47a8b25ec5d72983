"""The gains schema: controller names, per-joint gain fields, units, defaults, effort limit.

One place for what the node, the tuner and the studies must agree on (``docs/design.md``):

* the controller names: the paper's fuzzy family (:class:`~.controllers.ControllerType`:
  ``fostfpid``, ``fofpid``, ``iostfpid``) and the baselines ``pid`` (:mod:`.pid`) and
  ``computed_torque`` (:mod:`.computed_torque`);
* the per-joint gain fields of each controller (:data:`GAIN_FIELDS_OF`), their units and ROS
  parameter names (``joint<i>.<name>``, :func:`ros_gain_name`);
* the default gains and the check of the torque limit.
"""

from __future__ import annotations

import math
from numbers import Real

from .controllers import ControllerType, JointGains

__all__ = [
    'BASELINES',
    'CONTROLLERS',
    'FUZZY_CONTROLLERS',
    'GAIN_FIELDS_OF',
    'GAIN_UNITS',
    'DEFAULT_GAINS',
    'GAIN_FIELDS',
    'JOINTS',
    'ROS_NAMES',
    'check_effort_limit',
    'ros_gain_name',
]

#: The paper's fuzzy controllers (:class:`ControllerType`), in the paper's order.
FUZZY_CONTROLLERS: tuple[str, ...] = tuple(t.value for t in ControllerType)
#: Baselines on the same plant: a discrete PID per joint and computed torque (nominal model).
BASELINES: tuple[str, ...] = ('pid', 'computed_torque')
#: Every ``controller_type``, as the node, the tuner and the studies spell it.
CONTROLLERS: tuple[str, ...] = FUZZY_CONTROLLERS + BASELINES
#: Fields of :class:`JointGains`, in the order of a gain vector (per joint).
GAIN_FIELDS: tuple[str, ...] = ('kp', 'kd', 'kupd', 'kupi', 'mu', 'lam')
#: Per-joint gain fields of each controller, in the order of its gain vector.
#: pid: ``u = kp e + ki I[e] + kd D_f[e]`` (``tf``: derivative filter time constant);
#: computed_torque: ``tau = M(q) (rdd + kp e + kd ed + ki I[e]) + b(q, qd)``.
GAIN_FIELDS_OF: dict[str, tuple[str, ...]] = {
    **{c: GAIN_FIELDS for c in FUZZY_CONTROLLERS},
    'pid': ('kp', 'ki', 'kd', 'tf'),
    'computed_torque': ('kp', 'ki', 'kd'),
}
#: Units of each field per controller family (for descriptors, bounds and docs).
GAIN_UNITS: dict[str, dict[str, str]] = {
    'fuzzy': {'kp': '1/rad', 'kd': 's^mu/rad', 'kupd': 'N*m', 'kupi': 'N*m/s^lambda',
              'mu': '1', 'lam': '1'},
    'pid': {'kp': 'N*m/rad', 'ki': 'N*m/(rad*s)', 'kd': 'N*m*s/rad', 'tf': 's'},
    'computed_torque': {'kp': '1/s^2', 'ki': '1/s^3', 'kd': '1/s'},
}
#: ROS parameter name of each field (``lambda`` is a Python keyword, hence ``lam`` in code).
ROS_NAMES: dict[str, str] = {'kp': 'kp', 'kd': 'kd', 'kupd': 'kupd', 'kupi': 'kupi', 'mu': 'mu',
                             'lam': 'lambda', 'ki': 'ki', 'tf': 'tf'}
#: Joint names of the arm, as ``/joint_states`` names them.
JOINTS: tuple[str, ...] = ('joint1', 'joint2', 'joint3')

#: A hand-picked gain set (joints 1-3) with which the tracking study runs stably for all three
#: controllers: a random search (log-uniform kp 1-2000, kd 0.01-20, kupd 0.5-100, kupi 1-3000,
#: mu, lam 0.2-1; 3 s tracking runs), refined by a few rounds of multiplicative perturbation on
#: the sum of log OBF of the three controllers, then rounded. 10 s tracking OBF: FOSTFPID
#: 0.0198, FOFPID 0.0272, IOSTFPID 0.0436 (IOSTFPID forces mu = lam = 1). The node's built-in
#: default; the shipped tuned gains are in ``config/<controller>.yaml``.
DEFAULT_GAINS: tuple[JointGains, JointGains, JointGains] = (
    JointGains(kp=300.0, kd=8.0, kupd=25.0, kupi=150.0, mu=0.65, lam=0.7),
    JointGains(kp=300.0, kd=2.0, kupd=5.0, kupi=20.0, mu=1.0, lam=0.5),
    JointGains(kp=150.0, kd=9.0, kupd=2.0, kupi=60.0, mu=0.6, lam=0.9),
)


def ros_gain_name(joint: int, field: str) -> str:
    """Return the ROS parameter name of gain ``field`` of joint ``joint`` (1-based)."""
    return f'joint{joint}.{ROS_NAMES[field]}'


def check_effort_limit(value: object) -> float:
    """Return the torque limit (N·m) as a float; ``ValueError`` unless finite and > 0."""
    if isinstance(value, bool) or not isinstance(value, Real) or not math.isfinite(value) \
            or value <= 0.0:
        raise ValueError(f'effort_limit = {value!r} must be a finite number > 0 (N·m)')
    return float(value)
