"""The fuzzy family's gains: fields, ROS names, defaults, joints, and the effort limit.

Which controller types exist and their gain schemas (fields, units, bounds) are not kept here:
ask :mod:`fost_controller.registry` at the point of use (``registry.names()``,
``registry.fuzzy_names()``, ``registry.baseline_names()``, ``registry.get(name).fields``; the
built-ins are declared in :mod:`fost_controller.builtin_controllers`). Here: the
:class:`~.controllers.JointGains` fields, the ROS parameter names (``joint<i>.<name>``,
:func:`ros_gain_name`), the default fuzzy gains and the check of the torque limit. Imports
nothing outside :mod:`fost_controller.core`.
"""

from __future__ import annotations

import math
from numbers import Real

from .controllers import JointGains

__all__ = [
    'DEFAULT_GAINS',
    'GAIN_FIELDS',
    'JOINTS',
    'ROS_NAMES',
    'check_effort_limit',
    'ros_gain_name',
]

#: Fields of :class:`JointGains`, in the order of a gain vector (per joint).
GAIN_FIELDS: tuple[str, ...] = ('kp', 'kd', 'kupd', 'kupi', 'mu', 'lam')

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
