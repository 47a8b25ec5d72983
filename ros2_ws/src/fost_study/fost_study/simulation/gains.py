"""Gain sets of the simulator: the flat vectors of the tuner and their validation.

A fuzzy controller's gains are 3 :class:`~fost_controller.core.controllers.JointGains`
(joints 1-3); a baseline's are a (3, F) array, one row per joint, columns
gain fields of the controller's registry spec (pid: kp, ki, kd, tf;
computed_torque: kp, ki, kd). The tuner's flat vector concatenates the joints' rows
(``[kp1, kd1, kupd1, kupi1, mu1, lam1, kp2, ...]`` for the fuzzy controllers,
``[kp1, ki1, kd1, tf1, kp2, ...]`` for pid) and a population is a (P, 3, F) array.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from fost_controller import registry
from fost_controller.core.controllers import JointGains
from numpy.typing import ArrayLike, NDArray

from .config import controller_name

__all__ = [
    'Gains',
    'check_baseline_gains',
    'check_gain_array',
    'check_gains',
    'check_gains3',
    'gain_bounds',
    'gain_fields',
    'gains_from_vector',
    'gains_to_vector',
    'parameter_names',
]

#: Gains of one episode: 3 JointGains (fuzzy) or a read-only (3, F) array (baseline).
Gains = tuple[JointGains, ...] | NDArray[np.float64]


def gain_fields(controller_type: object = 'fostfpid') -> tuple[str, ...]:
    """Per-joint gain fields of ``controller_type``, in the order of its gain vectors."""
    return registry.get(controller_name(controller_type)).fields


def _is_baseline(name: str) -> bool:
    return registry.get(name).family != 'fuzzy'


def gain_lower_bounds(controller_type: object = 'fostfpid') -> NDArray[np.float64]:
    """Lower bound of each field of :func:`gain_fields` (the spec's; 0 for the built-ins)."""
    spec = registry.get(controller_name(controller_type))
    return np.array([g.bounds[0] for g in spec.gains])


def gain_bounds(controller_type: object = 'fostfpid') -> NDArray[np.float64]:
    """Upper bound of each field of :func:`gain_fields` (the registry spec's ``bounds``).

    Fuzzy: ``GAIN_MAX`` for kp, kd, kupd, kupi and 1 for mu, lam; pid, computed torque:
    ``GAIN_MAX``.
    """
    spec = registry.get(controller_name(controller_type))
    return np.array([g.bounds[1] for g in spec.gains])


def parameter_names(controller_type: object = 'fostfpid') -> tuple[str, ...]:
    """Names of the flat-vector entries, ``<field><joint>``: ``kp1, kd1, ..., lam3`` (fuzzy)."""
    return tuple(f'{f}{j + 1}' for j in range(3) for f in gain_fields(controller_type))


def gains_to_vector(
    gains: Sequence[JointGains] | ArrayLike, controller_type: object = None
) -> NDArray[np.float64]:
    """Flat (3 F,) vector of one gain set (3 JointGains, or a (3, F) baseline array).

    ``controller_type`` None: 3 JointGains. A baseline name: its (3, F) gains.
    """
    if controller_type is None or not _is_baseline(controller_name(controller_type)):
        g = check_gains3(gains)  # type: ignore[arg-type]
        return np.array([v for jg in g for v in jg.as_tuple()], dtype=np.float64)
    return check_baseline_gains(gains, controller_type).ravel().copy()


def gains_from_vector(x: ArrayLike, controller_type: object = 'fostfpid') -> Gains:
    """Inverse of :func:`gains_to_vector`: 3 JointGains (fuzzy) or a (3, F) array (baseline)."""
    name = controller_name(controller_type)
    f = len(gain_fields(name))
    a = np.asarray(x, dtype=np.float64)
    if a.shape != (3 * f,):
        raise ValueError(f'x must have shape ({3 * f},) for {name}, got {a.shape}')
    if _is_baseline(name):
        return check_baseline_gains(a.reshape(3, f), name)
    j1, j2, j3 = (JointGains.from_sequence(a[6 * j : 6 * j + 6].tolist()) for j in range(3))
    return j1, j2, j3


def check_gains3(gains: Sequence[JointGains]) -> tuple[JointGains, ...]:
    """``gains`` as a tuple of 3 :class:`JointGains`; ValueError naming what is wrong."""
    if isinstance(gains, JointGains):
        raise ValueError('gains must be a sequence of 3 JointGains, got a single JointGains')
    try:
        g = tuple(gains)
    except TypeError:
        raise ValueError(
            f'gains must be a sequence of 3 JointGains, got {type(gains).__name__}'
        ) from None
    if len(g) != 3:
        raise ValueError(f'gains must hold 3 JointGains (one per joint), got {len(g)}')
    for j, jg in enumerate(g):
        if not isinstance(jg, JointGains):
            raise ValueError(f'gains[{j}] must be a JointGains, got {type(jg).__name__}')
    return g


def check_baseline_gains(gains: ArrayLike, controller_type: object) -> NDArray[np.float64]:
    """Read-only (3, F) float64 copy of a baseline's gains (a flat (3 F,) vector accepted).

    ValueError unless every value is finite within the spec's ``bounds`` (naming joint and
    field).
    """
    name = controller_name(controller_type)
    if not _is_baseline(name):
        raise ValueError(f'controller_type = {name!r} is not a baseline '
                         f'{registry.baseline_names()}')
    fields = gain_fields(name)
    try:
        g = np.array(gains, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(
            f'gains of {name} must be a numeric array of shape (3, {len(fields)})'
        ) from None
    if g.shape == (3 * len(fields),):
        g = g.reshape(3, len(fields))
    if g.shape != (3, len(fields)):
        raise ValueError(
            f'gains of {name} must have shape (3, {len(fields)}) (joints x {fields}), got '
            f'{g.shape}'
        )
    _check_range(g[None], name, fields, 'gains')
    g.setflags(write=False)
    return g


def check_gains(gains: object, controller_type: object) -> Gains:
    """Gains of one episode of ``controller_type``, validated (see :data:`Gains`)."""
    if _is_baseline(controller_name(controller_type)):
        return check_baseline_gains(gains, controller_type)  # type: ignore[arg-type]
    return check_gains3(gains)  # type: ignore[arg-type]


def _check_range(g: NDArray[np.float64], name: str, fields: tuple[str, ...], what: str) -> None:
    lo, hi = gain_lower_bounds(name), gain_bounds(name)
    bad = ~(np.isfinite(g) & (g >= lo) & (g <= hi))
    if bad.any():
        p, j, f = (int(v) for v in np.argwhere(bad)[0])
        where = f'candidate {p}, joint {j + 1}' if what == 'candidates' else f'joint {j + 1}'
        raise ValueError(
            f'{where}: {fields[f]} = {g[p, j, f]!r} is out of range; '
            f'valid range: [{lo[f]:g}, {hi[f]:g}]'
        )


def check_gain_array(
    gains: ArrayLike, controller_type: object = 'fostfpid'
) -> NDArray[np.float64]:
    """(P, 3, F) float64 copy of ``gains``; ValueError naming candidate, joint and field."""
    name = controller_name(controller_type)
    fields = gain_fields(name)
    f = len(fields)
    try:
        g = np.array(gains, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f'gains must be a numeric array of shape (P, 3, {f})') from None
    if g.ndim != 3 or g.shape[1:] != (3, f) or g.shape[0] < 1:
        raise ValueError(f'gains must have shape (P, 3, {f}) with P >= 1, got {g.shape}')
    _check_range(g, name, fields, 'candidates')
    return np.ascontiguousarray(g)

