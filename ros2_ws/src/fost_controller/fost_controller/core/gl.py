"""Grünwald–Letnikov fractional operators with short memory (Section 4, eq. 20).

``D^g x(t_k) ~= h^-g * sum_{i=0}^{L-1} w_i x(t_{k-i})`` with ``w_0 = 1`` and
``w_i = w_{i-1} (1 - (g + 1) / i)`` (= ``(-1)^i binom(g, i)``), memory ``L`` (the paper's
"memory size of 100") and sample time ``h`` (s). ``g > 0`` differentiates (order mu),
``g < 0`` integrates (order lambda), ``g = 0`` is the identity. Samples before the start count
as zero. Integer orders use the same operator: ``g = 1`` is the backward difference
``(x_k - x_{k-1}) / h`` and ``g = -1`` the ``L``-sample rectangular sum ``h sum x``.

This module is the plain-numpy reference; the controller kernel uses
:func:`~.kernels_gl.gl_dot` on the same ring-buffer layout. The scale ``h^-g`` is
:func:`~.exact.pow_exact` (correctly rounded, the same on every CPU; numpy's array ``**``
rounds differently on AVX-512 and AVX2/SSE machines).
"""

from __future__ import annotations

import math
from numbers import Integral, Real

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .exact import pow_exact

__all__ = [
    'MAX_ORDER',
    'GLOperator',
    'gl_weights',
    'validate_h',
    'validate_memory',
    'validate_order',
]

#: Largest admissible ``|order|`` (the controllers only use ``[-1, 1]``).
MAX_ORDER = 2.0


def validate_order(order: object, name: str = 'order') -> float:
    """Return ``order`` as a float, or raise ``ValueError`` unless finite with ``|order| <= 2``."""
    if isinstance(order, bool) or not isinstance(order, Real):
        raise ValueError(
            f'{name} must be a real number in [-{MAX_ORDER}, {MAX_ORDER}], got {order!r}'
        )
    value = float(order)
    if not math.isfinite(value) or abs(value) > MAX_ORDER:
        raise ValueError(
            f'{name} must be finite and in [-{MAX_ORDER}, {MAX_ORDER}], got {value!r}'
        )
    return value


def validate_memory(memory: object, name: str = 'memory') -> int:
    """Return ``memory`` as an int, or raise ``ValueError`` unless it is an integer >= 1."""
    if isinstance(memory, bool) or not isinstance(memory, Integral) or int(memory) < 1:
        raise ValueError(f'{name} must be an integer >= 1, got {memory!r}')
    return int(memory)


#: Smallest accepted sample time (s). Below it ``h**-order`` of the GL scale can overflow
#: (h = 5e-324 gives inf), and no controller runs faster than a nanosecond anyway.
H_MIN = 1e-9


def validate_h(h: object, name: str = 'h') -> float:
    """Return ``h`` (s) as a float, or raise ``ValueError`` unless finite and in [H_MIN, inf)."""
    if isinstance(h, bool) or not isinstance(h, Real):
        raise ValueError(f'{name} must be a finite real number >= {H_MIN:g} (s), got {h!r}')
    value = float(h)
    if not math.isfinite(value) or value < H_MIN:
        raise ValueError(f'{name} must be finite and >= {H_MIN:g} (s), got {value!r}')
    return value


def gl_weights(order: float, memory: int = 100) -> NDArray[np.float64]:
    """GL weights ``w_0..w_{L-1}`` of eq. 20 for ``order`` (``|order| <= 2``), shape (L,).

    ``w_0 = 1``, ``w_i = w_{i-1} (1 - (order + 1) / i)``; equal to ``(-1)^i binom(order, i)``.
    """
    g = validate_order(order)
    n = validate_memory(memory)
    factors = np.empty(n, dtype=np.float64)
    factors[0] = 1.0
    i = np.arange(1, n, dtype=np.float64)
    factors[1:] = 1.0 - (g + 1.0) / i
    return np.cumprod(factors)


class GLOperator:
    """Streaming GL operator on ``N`` independent channels, each with its own order.

    Parameters
    ----------
    orders : array_like, shape (N,) or scalar
        Order ``g`` per channel, ``|g| <= 2`` (> 0 differentiates, < 0 integrates). A scalar
        gives one channel.
    memory : int
        Memory length ``L >= 1`` (samples); default 100 (the paper's value).
    h : float
        Sample time (s), finite and > 0; default 1e-3.

    Notes
    -----
    The history is a ring buffer ``(N, L)`` initialised to zero (samples before the start count
    as zero). :meth:`update` writes ``x_k`` at :attr:`position` and returns
    ``h^-g * sum_{i<L} w_i x_{k-i}`` per channel.

    """

    def __init__(self, orders: ArrayLike, memory: int = 100, h: float = 1e-3) -> None:
        self._memory = validate_memory(memory)
        self._h = validate_h(h)
        orders_arr = np.atleast_1d(np.asarray(orders, dtype=np.float64))
        if orders_arr.ndim != 1 or orders_arr.size < 1:
            raise ValueError(
                f'orders must be a scalar or a non-empty 1-D array, got shape {orders_arr.shape}'
            )
        self._n = orders_arr.size
        self._buf = np.zeros((self._n, self._memory), dtype=np.float64)
        self._pos = 0
        self._set(orders_arr)

    def _set(self, orders_arr: NDArray[np.float64]) -> None:
        weights = np.empty((self._n, self._memory), dtype=np.float64)
        for c in range(self._n):
            weights[c] = gl_weights(
                validate_order(float(orders_arr[c]), f'orders[{c}]'), self._memory
            )
        self._orders = orders_arr.copy()
        self._weights = weights
        self._scale = pow_exact(self._h, -self._orders)

    @property
    def n_channels(self) -> int:
        """Number of channels ``N``."""
        return self._n

    @property
    def memory(self) -> int:
        """Memory length ``L`` (samples)."""
        return self._memory

    @property
    def h(self) -> float:
        """Sample time (s)."""
        return self._h

    @property
    def orders(self) -> NDArray[np.float64]:
        """Copy of the per-channel orders, shape (N,)."""
        return self._orders.copy()

    @property
    def weights(self) -> NDArray[np.float64]:
        """Copy of the GL weights, shape (N, L)."""
        return self._weights.copy()

    @property
    def scale(self) -> NDArray[np.float64]:
        """Copy of ``h ** -order`` per channel (:func:`~.exact.pow_exact`), shape (N,)."""
        return self._scale.copy()

    @property
    def history(self) -> NDArray[np.float64]:
        """Copy of the ring buffer, shape (N, L); the next sample goes to :attr:`position`."""
        return self._buf.copy()

    @property
    def position(self) -> int:
        """Ring index the next sample is written to."""
        return self._pos

    def update(self, x: ArrayLike) -> NDArray[np.float64]:
        """Push ``x_k`` (shape (N,)) and return ``D^g x(t_k)`` per channel, shape (N,).

        Raises ``ValueError`` (state unchanged) if ``x`` has the wrong shape or is not finite.
        """
        xa = np.asarray(x, dtype=np.float64)
        if xa.shape != (self._n,):
            raise ValueError(f'x must have shape ({self._n},), got {xa.shape}')
        if not np.all(np.isfinite(xa)):
            raise ValueError(f'x must be finite, got {xa!r}')
        p = self._pos
        self._buf[:, p] = xa
        idx = (p - np.arange(self._memory)) % self._memory
        y = self._scale * np.sum(self._weights * self._buf[:, idx], axis=1)
        self._pos = (p + 1) % self._memory
        return y

    def reset(self) -> None:
        """Forget the history (all past samples zero again)."""
        self._buf[:] = 0.0
        self._pos = 0

    def set_orders(self, orders: ArrayLike) -> None:
        """Change the orders (shape (N,) or scalar broadcast); recompute weights, keep history."""
        orders_arr = np.asarray(orders, dtype=np.float64)
        if orders_arr.shape not in ((), (1,), (self._n,)):
            raise ValueError(
                f'orders must be a scalar or have shape ({self._n},), got shape {orders_arr.shape}'
            )
        self._set(np.array(np.broadcast_to(orders_arr, (self._n,)), dtype=np.float64))
