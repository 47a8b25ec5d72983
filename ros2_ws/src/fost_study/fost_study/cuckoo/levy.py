"""Lévy-flight steps of the cuckoo search (Mantegna 1994).

Computed so that a seed gives the same steps on every x86-64 CPU: numpy's SIMD ``power``
rounds differently with and without AVX-512, so ``|v|^(1/beta)`` goes through the core's
libm-free :func:`~fost_controller.core.kernels_exact.pow_pos` (same bits as the correctly rounded
``pow_exact``). ``sigma_u`` is one scalar from glibc's ``gamma``/``sin`` (the FMA build on
every CPU with FMA).
"""

from __future__ import annotations

import math

import numpy as np
from fost_controller.core.kernels_exact import pow_pos

from fost_study.cuckoo.config import FloatArray, _check_real

__all__ = ['levy_steps', 'mantegna_sigma']


def mantegna_sigma(beta: float) -> float:
    r"""Return the standard deviation ``sigma_u`` of ``u`` in Mantegna's algorithm.

    .. math::

        \sigma_u(\beta) = \left[\frac{\Gamma(1+\beta)\,\sin(\pi\beta/2)}
        {\Gamma\!\left(\frac{1+\beta}{2}\right)\,\beta\,2^{(\beta-1)/2}}\right]^{1/\beta}

    With it, ``u / |v|^(1/beta)`` has the same power-law tail as the unit-scale symmetric
    beta-stable law, ``P(|L| > x) ~ (2/pi) Gamma(beta) sin(pi beta / 2) x^-beta``.

    Parameters
    ----------
    beta : float
        Lévy exponent in ``(0, 2)``.

    Returns
    -------
    float
        ``sigma_u`` (dimensionless); ``0.696574...`` for ``beta = 1.5``.

    """
    b = _check_real('beta', beta, '(0, 2)', lambda v: 0.0 < v < 2.0)
    num = math.gamma(1.0 + b) * math.sin(math.pi * b / 2.0)
    den = math.gamma((1.0 + b) / 2.0) * b * 2.0 ** ((b - 1.0) / 2.0)
    return (num / den) ** (1.0 / b)


def levy_steps(rng: np.random.Generator, shape: tuple[int, ...], beta: float) -> FloatArray:
    """Draw Lévy steps by Mantegna's algorithm, ``L = u / |v|^(1/beta)``.

    Parameters
    ----------
    rng : numpy.random.Generator
        Source of randomness; ``u`` (all of ``shape``) is drawn before ``v``.
    shape : tuple of int
        Output shape.
    beta : float
        Lévy exponent in ``(0, 2)``.

    Returns
    -------
    ndarray
        Steps with ``u ~ N(0, sigma_u(beta)^2)`` and ``v ~ N(0, 1)`` (dimensionless).

    """
    sigma = mantegna_sigma(beta)
    u = rng.standard_normal(shape) * sigma
    v = rng.standard_normal(shape)
    inv = 1.0 / beta
    scale = np.array([pow_pos(x, inv) for x in np.abs(v).ravel().tolist()], dtype=np.float64)
    return u / scale.reshape(v.shape)
