"""Grunwald-Letnikov kernels on the packed ring buffers (eq. 20): weights, plain and blocked sums.

The ring buffers hold the sample of step ``k`` at index ``(pos0 + k) % L``; the GL sum of step
``k`` is ``sum_{j<L} w[j] * buf[(p - j) % L]`` with ``p`` the index just written (layout in
:mod:`.kernel_layout`). Multiply by ``h**-order`` to get eq. 20.
"""

from __future__ import annotations

import numpy as np

from .jit import njit
from .jit import unsigned_index as _u
from .kernel_layout import GL_BLOCK

__all__ = ['gl_block_refresh', 'gl_blocked', 'gl_dot', 'gl_weights_row']


@njit(cache=True, nogil=True)
def gl_weights_row(order: float, w: np.ndarray, i: int) -> None:
    """Write the GL weights of ``order`` into row ``i`` of ``w`` (shape (N, L)).

    ``w[i, 0] = 1``, ``w[i, j] = w[i, j-1] * (1 - (order + 1) / j)`` = ``(-1)^j binom(order, j)``
    (eq. 20). Same recurrence and rounding as :func:`fost_controller.core.gl.gl_weights`.
    """
    n = w.shape[1]
    acc = 1.0
    w[i, 0] = acc
    for j in range(1, n):
        acc = acc * (1.0 - (order + 1.0) / j)
        w[i, j] = acc


@njit(cache=True, nogil=True, inline='always')
def gl_dot(w: np.ndarray, buf: np.ndarray, i: int, p: int) -> float:
    """Unscaled GL sum ``sum_{j<L} w[i, j] * buf[i, (p - j) % L]`` of row ``i``.

    ``p`` is the ring index of the newest sample (already written). Multiply by ``h**-order``
    to get eq. 20. One sequential sum in ``j`` order, from ``0.0``: the ring is read as its two
    contiguous runs ``k = p .. 0`` and ``k = L-1 .. p+1`` (no modulo per term). The order is
    kept on purpose: the closed loop of a tuned controller amplifies rounding differences (a
    pairwise order, as ``np.sum`` uses, is ~3x faster here but moves a 10 s FOSTFPID episode's
    OBF by ~1 %), and recorded results must reproduce. Compiled ``inline='always'``.
    """
    n = buf.shape[1]
    acc = 0.0
    j = 0
    for k in range(p, -1, -1):
        acc += w[i, _u(j)] * buf[i, _u(k)]
        j += 1
    for k in range(n - 1, p, -1):
        acc += w[i, _u(j)] * buf[i, _u(k)]
        j += 1
    return acc


@njit(cache=True, nogil=True, inline='always')
def _gl_tail(
    w: np.ndarray, buf: np.ndarray, work: np.ndarray, i: int, t0: int, t1: int, s: int, col: int
) -> None:
    """Tails ``T_t = sum_{B <= j < L} w[i, j] x_{t-j}`` of ring positions ``t0 <= t < t1``.

    Written to ``work[i, col + t - s]`` (``s`` the block's first position). Each ``T_t`` is one
    sequential sum in ``j`` order from 0.0 (the order of :func:`gl_dot`'s tail); the loop runs
    ``j`` outside and ``t`` inside, a contiguous multiply-add over the block that LLVM
    vectorises (no reassociation: every ``T_t`` is its own chain).
    """
    n = buf.shape[1]
    b = GL_BLOCK if GL_BLOCK < n else n
    c0 = col - s
    for t in range(t0, t1):
        work[i, _u(c0 + t)] = 0.0
    for j in range(b, n):
        wj = w[i, _u(j)]
        q = t0 - j
        if q < 0:
            q += n
        # positions t0 .. t1-1 read ring slots q .. q + (t1 - t0) - 1, wrapping at n
        m = n - q if n - q < t1 - t0 else t1 - t0
        d = c0 + t0 - q
        for k in range(q, q + m):
            work[i, _u(d + k)] += wj * buf[i, _u(k)]
        d2 = c0 + t0 + m
        for k in range(0, t1 - t0 - m):
            work[i, _u(d2 + k)] += wj * buf[i, _u(k)]


@njit(cache=True, nogil=True, inline='always')
def gl_blocked(
    w: np.ndarray, buf: np.ndarray, work: np.ndarray, i: int, p: int, col: int
) -> float:
    """Unscaled GL sum of row ``i`` by blocks: the same terms as :func:`gl_dot`, to rounding.

    ``p`` is the ring index of the newest sample (already written). The ring positions are cut
    into blocks ``[0, B), [B, 2B), ...`` (the last one shorter if ``B`` does not divide ``L``;
    ``B = min(GL_BLOCK, L)``). The sum is ``head + T_p``: ``head = sum_{j<B} w_j x_{k-j}``
    (sequential, every step) and the tail ``T_p = sum_{B<=j<L} w_j x_{k-j}``, which only needs
    samples older than the block: at the block's first position the tails of all its positions
    are computed at once (:func:`_gl_tail`) into ``work[i, col : col + B]``. The same ``L``
    products as :func:`gl_dot`; only the grouping ``head + (tail)`` differs from its single
    chain, so the results agree to rounding (bitwise for ``L <= B``, where the tail is empty).
    Per step ~``B`` dependent and ``L`` vectorised multiply-adds instead of ``L`` dependent ones.
    """
    n = buf.shape[1]
    b = GL_BLOCK if GL_BLOCK < n else n
    r = p % b
    s = p - r
    if r == 0:
        t1 = s + b if s + b < n else n
        _gl_tail(w, buf, work, i, s, t1, s, col)
    acc = 0.0
    j = 0
    k0 = p - b + 1 if p - b + 1 > 0 else 0
    for k in range(p, k0 - 1, -1):
        acc += w[i, _u(j)] * buf[i, _u(k)]
        j += 1
    for k in range(n - 1, n - 1 - (b - j), -1):
        acc += w[i, _u(j)] * buf[i, _u(k)]
        j += 1
    return acc + work[i, _u(col + r)]


@njit(cache=True, nogil=True)
def gl_block_refresh(w: np.ndarray, buf: np.ndarray, work: np.ndarray, i: int, p: int,
                     col: int) -> None:
    """Recompute the tails of positions ``p ..`` end of ``p``'s block (after new weights).

    ``p`` is the ring index the *next* sample goes to. At a block start there is nothing to do
    (the next :func:`gl_blocked` call computes the block). The tails then equal what the new
    weights give on the kept history, as :func:`gl_dot` would.
    """
    n = buf.shape[1]
    b = GL_BLOCK if GL_BLOCK < n else n
    r = p % b
    if r == 0:
        return
    s = p - r
    t1 = s + b if s + b < n else n
    _gl_tail(w, buf, work, i, p, t1, s, col)
