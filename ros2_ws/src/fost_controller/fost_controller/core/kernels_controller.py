"""Numba step of the FOSTFPID / FOFPID / IOSTFPID controllers (Sections 4-5, eqs. 20-42).

One SISO loop per call (:func:`controller_step`), all loops with input checks
(:func:`controller_step_all`), and the in-kernel gain change and reset of one loop. The
arguments are the packed arrays of :mod:`.kernel_layout`. The hot kernels allocate nothing, so
that a fused ``@njit`` episode loop elsewhere can call them directly ~10^8 times: the fuzzy
scratch is on the stack and they are compiled without the numba runtime (:data:`~.jit.HOT`),
so they emit no reference counting. CPU independence: no libm call (see :mod:`.kernels_exact`);
without ``fastmath`` numba emits no FMA and reorders nothing.
"""

from __future__ import annotations

import math

import numpy as np

from .jit import HOT as _HOT
from .jit import njit
from .kernel_layout import (
    FLAG_ALPHA_INSIDE,
    FLAG_GL_BLOCKED,
    GL_BLOCK,
    KIND_FOFPID,
    KIND_IOSTFPID,
    KIND_MASK,
    OUT_ALPHA,
    OUT_DE,
    OUT_DE_SAT,
    OUT_E,
    OUT_E_SAT,
    OUT_INTEGRAL,
    OUT_U,
    OUT_U_FUZZY,
    STATUS_BAD_R,
    STATUS_BAD_Y,
    STATUS_OK,
    WORK_TAIL0,
)
from .kernels_exact import pow_pos
from .kernels_fuzzy import fuzzy_pair, sat
from .kernels_gl import gl_blocked, gl_dot, gl_weights_row

__all__ = ['controller_step', 'controller_step_all', 'reset_loop', 'set_loop_gains']


@njit(cache=True, nogil=True, error_model='numpy', **_HOT)
def controller_step(
    i: int,
    r: float,
    y: float,
    kind: int,
    gains: np.ndarray,
    wd: np.ndarray,
    wi: np.ndarray,
    hd: np.ndarray,
    hi: np.ndarray,
    ebuf: np.ndarray,
    ubuf: np.ndarray,
    pos: np.ndarray,
    work: np.ndarray,
    fz_uin: np.ndarray,
    fz_cin: np.ndarray,
    fz_kin: np.ndarray,
    fz_grd: np.ndarray,
    fz_mf: np.ndarray,
    fz_rul: np.ndarray,
    fz_mid: np.ndarray,
    out: np.ndarray,
) -> float:
    """One sample of SISO loop ``i``: advance its state and write ``out[:, i]``; return ``u``.

    e = r - y; de = h^-mu sum w_d e (eq. 20); E = sat(kp e); DE = sat(kd de);
    U = FLC_I(E, DE); alpha = FLC_II(E, DE) (1 if ``kind & KIND_MASK`` is FOFPID);
    I = h^lam sum w_i U (GL order -lam, eq. 20); u = alpha (kupd U + kupi I) (eq. 41). With
    :data:`FLAG_ALPHA_INSIDE` set in ``kind``: I = h^lam sum w_i (alpha U) (``ubuf`` holds
    ``alpha U``) and u = alpha (kupd U) + kupi I. For FOFPID (alpha = 1) both give the same bits.

    ``r`` and ``y`` (rad) must be finite: this kernel does not check (see
    :func:`controller_step_all`). ``u`` is the unsaturated controller output (N·m).

    Both GL sums use :func:`~.kernels_gl.gl_dot`; both fuzzy layers are evaluated together by
    :func:`~.kernels_fuzzy.fuzzy_pair` (bit-identical to :func:`~.kernels_fuzzy.mamdani_eval`
    per layer). ``work`` is not used (the scratch is on the stack); it stays in the signature
    for the :class:`Packed` layout, except for :data:`FLAG_GL_BLOCKED`, whose GL tails live
    in ``work[:, 21:]`` (``ValueError`` if it is narrower than ``21 + 2 GL_BLOCK``). Compiled
    with ``error_model='numpy'`` (every division is guarded, so the ``ZeroDivisionError``
    checks are dead code) and without the numba runtime (:data:`~.jit.HOT`: no reference
    counting; an allocation here would fail to compile). Raises ``ValueError`` for fuzzy
    tables that are not 7-term.
    """
    n_mem = ebuf.shape[1]
    p = pos[i]
    e = r - y
    blocked = (kind & FLAG_GL_BLOCKED) != 0
    if blocked and work.shape[1] < WORK_TAIL0 + 2 * GL_BLOCK:
        raise ValueError('controller_step: FLAG_GL_BLOCKED needs work of 21 + 2 GL_BLOCK columns')
    ebuf[i, p] = e
    if blocked:
        de = hd[i] * gl_blocked(wd, ebuf, work, i, p, WORK_TAIL0)
    else:
        de = hd[i] * gl_dot(wd, ebuf, i, p)
    lo = fz_uin[0]
    up = fz_uin[1]
    x_e = sat(gains[i, 0] * e, lo, up)
    x_de = sat(gains[i, 1] * de, lo, up)
    u_f, alpha = fuzzy_pair(
        x_e, x_de, (kind & KIND_MASK) != KIND_FOFPID, fz_cin, fz_kin, fz_grd, fz_mf, fz_rul,
        fz_mid,
    )
    inside = (kind & FLAG_ALPHA_INSIDE) != 0
    ubuf[i, p] = alpha * u_f if inside else u_f
    if blocked:
        integral = hi[i] * gl_blocked(wi, ubuf, work, i, p, WORK_TAIL0 + GL_BLOCK)
    else:
        integral = hi[i] * gl_dot(wi, ubuf, i, p)
    if inside:
        u = alpha * (gains[i, 2] * u_f) + gains[i, 3] * integral
    else:
        u = alpha * (gains[i, 2] * u_f + gains[i, 3] * integral)
    p += 1
    if p >= n_mem:
        p = 0
    pos[i] = p
    out[OUT_E, i] = e
    out[OUT_DE, i] = de
    out[OUT_E_SAT, i] = x_e
    out[OUT_DE_SAT, i] = x_de
    out[OUT_U_FUZZY, i] = u_f
    out[OUT_ALPHA, i] = alpha
    out[OUT_INTEGRAL, i] = integral
    out[OUT_U, i] = u
    return u


@njit(cache=True, nogil=True, error_model='numpy', **_HOT)
def controller_step_all(
    r: np.ndarray,
    y: np.ndarray,
    kind: int,
    gains: np.ndarray,
    wd: np.ndarray,
    wi: np.ndarray,
    hd: np.ndarray,
    hi: np.ndarray,
    ebuf: np.ndarray,
    ubuf: np.ndarray,
    pos: np.ndarray,
    work: np.ndarray,
    fz_uin: np.ndarray,
    fz_cin: np.ndarray,
    fz_kin: np.ndarray,
    fz_grd: np.ndarray,
    fz_mf: np.ndarray,
    fz_rul: np.ndarray,
    fz_mid: np.ndarray,
    out: np.ndarray,
) -> int:
    """Step all ``N`` loops with ``r``, ``y`` of shape (N,); return a status code.

    Returns :data:`STATUS_BAD_R` / :data:`STATUS_BAD_Y` (and touches nothing) if any entry of
    ``r`` / ``y`` is NaN or infinite, else steps every loop and returns :data:`STATUS_OK`.
    """
    n = gains.shape[0]
    for i in range(n):
        if not math.isfinite(r[i]):
            return STATUS_BAD_R
    for i in range(n):
        if not math.isfinite(y[i]):
            return STATUS_BAD_Y
    for i in range(n):
        controller_step(
            i,
            r[i],
            y[i],
            kind,
            gains,
            wd,
            wi,
            hd,
            hi,
            ebuf,
            ubuf,
            pos,
            work,
            fz_uin,
            fz_cin,
            fz_kin,
            fz_grd,
            fz_mf,
            fz_rul,
            fz_mid,
            out,
        )
    return STATUS_OK


@njit(cache=True, nogil=True)
def set_loop_gains(
    i: int,
    kind: int,
    h: float,
    kp: float,
    kd: float,
    kupd: float,
    kupi: float,
    mu: float,
    lam: float,
    gains: np.ndarray,
    wd: np.ndarray,
    wi: np.ndarray,
    hd: np.ndarray,
    hi: np.ndarray,
) -> None:
    """Write one loop's gains into the packed arrays and recompute its GL weights and scales.

    For ``kind & KIND_MASK == KIND_IOSTFPID`` the orders are forced to ``mu = lam = 1`` (the
    option flags of ``kind`` are ignored here). No validation:
    the caller guarantees finite gains in range (see :class:`~.controllers.JointGains`) and
    ``h > 0``. The loop's history (``ebuf``, ``ubuf``, ``pos``) is not touched.
    """
    if (kind & KIND_MASK) == KIND_IOSTFPID:
        mu = 1.0
        lam = 1.0
    gains[i, 0] = kp
    gains[i, 1] = kd
    gains[i, 2] = kupd
    gains[i, 3] = kupi
    gains[i, 4] = mu
    gains[i, 5] = lam
    gl_weights_row(mu, wd, i)
    gl_weights_row(-lam, wi, i)
    hd[i] = pow_pos(h, -mu)
    hi[i] = pow_pos(h, lam)


@njit(cache=True, nogil=True)
def reset_loop(i: int, ebuf: np.ndarray, ubuf: np.ndarray, pos: np.ndarray) -> None:
    """Zero the history of loop ``i`` (as if no sample had been seen yet)."""
    for j in range(ebuf.shape[1]):
        ebuf[i, j] = 0.0
        ubuf[i, j] = 0.0
    pos[i] = 0
