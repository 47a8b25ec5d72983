"""Gain sets of the simulator: the flat vectors of the tuner and their validation.

A fuzzy controller's gains are 3 :class:`~fost_controller.core.controllers.JointGains`
(joints 1-3); the tuner's flat vector is ``[kp1, kd1, kupd1, kupi1, mu1, lam1, kp2, ...]`` and a
population is a ``(P, 3, 6)`` array (fields :data:`~fost_controller.core.gains.GAIN_FIELDS`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from fost_controller.core.controllers import GAIN_MAX, JointGains
from fost_controller.core.gains import GAIN_FIELDS
from numpy.typing import ArrayLike, NDArray

__all__ = [
    'check_gain_array',
    'check_gains3',
    'gains_from_vector',
    'gains_to_vector',
    'parameter_names',
]


def parameter_names() -> tuple[str, ...]:
    """Names of the 18 flat-vector entries: ``kp1, kd1, kupd1, kupi1, mu1, lam1, kp2, ...``."""
    return tuple(f'{f}{j + 1}' for j in range(3) for f in GAIN_FIELDS)


def gains_to_vector(gains: Sequence[JointGains]) -> NDArray[np.float64]:
    """Flat (18,) vector ``[kp1, kd1, kupd1, kupi1, mu1, lam1, kp2, ...]`` of 3 JointGains."""
    g = check_gains3(gains)
    return np.array([v for jg in g for v in jg.as_tuple()], dtype=np.float64)


def gains_from_vector(x: ArrayLike) -> tuple[JointGains, JointGains, JointGains]:
    """Inverse of :func:`gains_to_vector` (validated by :class:`JointGains`)."""
    a = np.asarray(x, dtype=np.float64)
    if a.shape != (18,):
        raise ValueError(f'x must have shape (18,), got {a.shape}')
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


def check_gain_array(gains: ArrayLike) -> NDArray[np.float64]:
    """(P, 3, 6) float64 copy of ``gains``; ValueError naming candidate, joint and field."""
    try:
        g = np.array(gains, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError('gains must be a numeric array of shape (P, 3, 6)') from None
    if g.ndim != 3 or g.shape[1:] != (3, 6) or g.shape[0] < 1:
        raise ValueError(f'gains must have shape (P, 3, 6) with P >= 1, got {g.shape}')
    hi = np.array([GAIN_MAX] * 4 + [1.0, 1.0])
    bad = ~(np.isfinite(g) & (g >= 0.0) & (g <= hi))
    if bad.any():
        p, j, f = (int(v) for v in np.argwhere(bad)[0])
        raise ValueError(
            f'candidate {p}, joint {j + 1}: {GAIN_FIELDS[f]} = {g[p, j, f]!r} is out of range; '
            f'valid range: [0, {hi[f]:g}]'
        )
    return np.ascontiguousarray(g)
