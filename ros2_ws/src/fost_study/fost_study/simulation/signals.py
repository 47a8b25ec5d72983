"""Exogenous signals of a study case, precomputed per step for the fused kernels.

The reference (eqs. 43-45) and its velocity, the output disturbance (eq. 49), the additive
sensor noise (eq. 50) and the input disturbance (eq. 48) do not depend on the controller, so
they are computed once per case with the node classes' vectorised methods (bit-equal to their
per-step ones) and cached. The noise draws are the generator's stream
``default_rng(seed).uniform(-1, 1, (N, 3))``, which equals ``N`` successive
``uniform(-1, 1, 3)`` calls of :class:`~arm_sim.signals.SensorNoise`.
"""

from __future__ import annotations

from functools import lru_cache
from typing import NamedTuple

import numpy as np
from arm_sim.signals import Reference, ReferenceConfig
from numpy.typing import NDArray

from .cases import StudyCase

__all__ = [
    'Signals',
    'clear_signal_cache',
    'precompute_signals',
    'reference_velocity',
    'signals_of',
]


class Signals(NamedTuple):
    """Per-step exogenous signals of one case, each read-only float64 (N, 3), row ``k``.

    The argument of the episode kernels (numba takes a NamedTuple of arrays).
    """

    #: Reference ``r_k`` (rad).
    r: NDArray[np.float64]
    #: Output disturbance ``od_k`` (rad), the same on every joint.
    od: NDArray[np.float64]
    #: Additive sensor noise ``r_k per rand_k`` (rad).
    noise: NDArray[np.float64]
    #: Input disturbance ``d(t_k)`` (N·m).
    d: NDArray[np.float64]
    #: Reference velocity ``dr/dt(t_k)`` (rad/s), as the reference node publishes it.
    rd: NDArray[np.float64]


def reference_velocity(config: ReferenceConfig, k: int | np.ndarray, h: float) -> np.ndarray:
    """Return the reference velocity ``A omega cos(omega k h + phi_i)`` (rad/s), ``(..., 3)``.

    The expression of the reference node (``arm_sim.reference_node``) at ``t = k h``.
    """
    t = np.asarray(k) * h
    w = config.omega
    return config.amplitude * w * np.cos(w * t[..., None] + np.asarray(config.phases))


@lru_cache(maxsize=64)
def signals_of(case: StudyCase, reference: ReferenceConfig) -> Signals:
    """Signals of ``case`` with reference ``reference`` (cached; the arrays are read-only)."""
    n, h = case.n_steps, case.h
    k = np.arange(n)
    r = np.ascontiguousarray(Reference(reference).at_step(k, h), dtype=np.float64)
    od1 = case.output_disturbance().trajectory(n)  # bit-equal to sample(k), same on all joints
    od = np.ascontiguousarray(np.repeat(od1[:, None], 3, axis=1))
    noise_cfg = case.sensor_noise().config
    # SensorNoise.sample draws rng.uniform(-1, 1, 3) once per step: the same stream as one
    # (N, 3) draw, and r * per * u is the same elementwise arithmetic.
    draws = np.random.default_rng(noise_cfg.seed).uniform(-1.0, 1.0, (n, 3))
    nz = np.ascontiguousarray(r * float(noise_cfg.per) * draws)
    d = np.ascontiguousarray(case.input_disturbance().at_step(k, h), dtype=np.float64)
    rd = np.ascontiguousarray(reference_velocity(reference, k, h), dtype=np.float64)
    for a in (r, od, nz, d, rd):
        a.setflags(write=False)
    return Signals(r, od, nz, d, rd)


def clear_signal_cache() -> None:
    """Forget every cached :func:`signals_of` result (benchmarks time the precompute)."""
    signals_of.cache_clear()


def precompute_signals(
    case: StudyCase, reference: ReferenceConfig | None = None
) -> dict[str, NDArray[np.float64]]:
    """Per-step exogenous signals of ``case`` (read-only, cached), each (N, 3).

    Keys: ``'r'`` reference (rad), ``'od'`` output disturbance (rad), ``'noise'`` the additive
    sensor noise ``r per rand`` (rad), ``'d'`` the input disturbance (N·m) and ``'rd'`` the
    reference velocity (rad/s).
    """
    if not isinstance(case, StudyCase):
        raise ValueError(f'case must be a StudyCase, got {type(case).__name__}')
    ref = ReferenceConfig() if reference is None else reference
    s = signals_of(case, ref)
    return {'r': s.r, 'od': s.od, 'noise': s.noise, 'd': s.d, 'rd': s.rd}
