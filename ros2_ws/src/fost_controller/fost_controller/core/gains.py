"""The fuzzy family's gains: fields, ROS names, defaults, joints, and the effort limit.

The controller types and their gain schemas are registered in :mod:`fost_controller.registry`
(the built-ins in :mod:`fost_controller.builtin_controllers`); the former names
``FUZZY_CONTROLLERS``, ``BASELINES``, ``CONTROLLERS``, ``GAIN_FIELDS_OF`` and ``GAIN_UNITS``
remain here as views of it. Here: the :class:`~.controllers.JointGains` fields, the ROS
parameter names (``joint<i>.<name>``, :func:`ros_gain_name`), the default fuzzy gains and the
check of the torque limit.
"""

from __future__ import annotations

import math
from numbers import Real
from typing import Any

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
#: Names read from the controller registry at each access (:func:`__getattr__`).
_REGISTRY_VIEWS = ('BASELINES', 'CONTROLLERS', 'FUZZY_CONTROLLERS', 'GAIN_FIELDS_OF',
                   'GAIN_UNITS')


def __getattr__(name: str) -> Any:
    """Return the views of :mod:`fost_controller.registry` kept under their former names.

    ``FUZZY_CONTROLLERS`` / ``BASELINES`` / ``CONTROLLERS``: the registered names of the fuzzy
    family, of the baseline family, and all; ``GAIN_FIELDS_OF[name]``: a spec's gain fields;
    ``GAIN_UNITS``: ``{'fuzzy' or a baseline name: {field: unit}}``. ``from ... import`` takes a
    snapshot; new code asks the registry.
    """
    if name not in _REGISTRY_VIEWS:
        raise AttributeError(f'module {__name__!r} has no attribute {name!r}')
    from fost_controller import registry

    if name == 'FUZZY_CONTROLLERS':
        return registry.fuzzy_names()
    if name == 'BASELINES':
        return registry.baseline_names()
    if name == 'CONTROLLERS':
        return registry.names()
    if name == 'GAIN_FIELDS_OF':
        return {s.name: s.fields for s in registry.specs()}
    units: dict[str, dict[str, str]] = {}
    for s in registry.specs():
        key = 'fuzzy' if s.family == 'fuzzy' else s.name
        units.setdefault(key, {g.name: g.unit for g in s.gains})
    return units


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
