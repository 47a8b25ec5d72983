"""Mamdani kernels of the two fuzzy layers (Section 4): one layer, and both layers fused.

Speed and exactness (the batched tuner spends ~85 % of its time in the controller step): both
layers are evaluated in one pass (:func:`fuzzy_pair`) that shares the 14 input memberships and
the 49 rule strengths, runs the 7 x M aggregation as a loop LLVM vectorises and adds the four
centroid sums in one loop; scratch lives on the stack (:func:`~.jit.stack_f64`). Every
floating-point operation and its order are those of the single-layer :func:`mamdani_eval`, so
the outputs are bit-identical to it (min/max selects are exact in any grouping); no
``fastmath``.
"""

from __future__ import annotations

import numpy as np

from .jit import njit, stack_f64
from .jit import unsigned_index as _u
from .kernels_exact import exp_fast

__all__ = ['fuzzy_pair', 'mamdani_eval', 'sat']


@njit(cache=True, nogil=True)
def sat(x: float, lo: float, hi: float) -> float:
    """Saturate ``x`` to ``[lo, hi]`` (NaN passes through unchanged)."""
    if x < lo:
        return lo
    if x > hi:
        return hi
    return x


@njit(cache=True, nogil=True, inline='always')
def mamdani_eval(
    e: float,
    de: float,
    lo: float,
    hi: float,
    cin: np.ndarray,
    kin: float,
    grd: np.ndarray,
    mf: np.ndarray,
    rul: np.ndarray,
    mid: float,
    work: np.ndarray,
    i: int,
) -> float:
    """Crisp output of one two-input Mamdani layer for inputs ``(e, de)``.

    Parameters are one layer's tables (row ``layer`` of the packed ``fz_*`` arrays):
    input universe ``[lo, hi]`` (inputs are saturated to it), input centres ``cin`` (T,),
    ``kin = 1 / (2 sigma_in^2)``, output grid ``grd`` (M,), output MFs ``mf`` (T, M), rules
    ``rul`` (T, T) ``[DE term, E term] -> output term`` and the fallback ``mid``. ``work[i]``
    (at least 3 T long) is scratch; nothing is allocated.

    Gaussian input MFs ``exp(-(x - c)^2 kin)``, rule strength ``min(mu_E, mu_DE)``, min
    implication, max aggregation and discrete centroid ``sum(y m(y)) / sum(m(y))`` on the grid.
    Uses ``max_r min(w_r, mu_k(y)) = min(max_{r->k} w_r, mu_k(y))``: rules are aggregated into
    one strength per output term first. Returns ``mid`` if every strength is 0. The loop for
    the paper's sizes (T = 7, M = 101) has literal bounds, which lets LLVM unroll it (about 2x
    faster); other sizes take the generic loop with identical arithmetic.

    The single-layer reference kernel: :func:`~.kernels_controller.controller_step` evaluates
    both layers with :func:`fuzzy_pair` instead, which gives bit-identical results (tested) in
    less time.
    """
    nt = cin.shape[0]
    nm = grd.shape[0]
    x_e = sat(e, lo, hi)
    x_de = sat(de, lo, hi)
    for a in range(nt):
        d = x_e - cin[a]
        work[i, a] = exp_fast(-(d * d) * kin)
        d = x_de - cin[a]
        work[i, nt + a] = exp_fast(-(d * d) * kin)
    s0 = 2 * nt
    for k in range(nt):
        work[i, s0 + k] = 0.0
    for b in range(nt):
        mb = work[i, nt + b]
        for a in range(nt):
            ma = work[i, a]
            fire = ma if ma < mb else mb
            k = s0 + rul[b, a]
            if fire > work[i, k]:
                work[i, k] = fire
    num = 0.0
    den = 0.0
    if nt == 7 and nm == 101:
        for j in range(101):
            m = 0.0
            for k in range(7):
                v = mf[k, j]
                s = work[i, 14 + k]
                if s < v:
                    v = s
                if v > m:
                    m = v
            num += grd[j] * m
            den += m
    else:
        for j in range(nm):
            m = 0.0
            for k in range(nt):
                v = mf[k, j]
                s = work[i, s0 + k]
                if s < v:
                    v = s
                if v > m:
                    m = v
            num += grd[j] * m
            den += m
    if den > 0.0:
        return num / den
    return mid


#: Output-grid points per pass of the fused centroid (the stack scratch holds 2 chunks).
_GRID_CHUNK = 128
if not 4 <= _GRID_CHUNK <= 128:  # pragma: no cover - guards an edit of the constant
    raise ValueError(f'_GRID_CHUNK must be in [4, 128] (scratch of 256), got {_GRID_CHUNK}')


@njit(cache=True, nogil=True, inline='always')
def fuzzy_pair(
    x_e: float,
    x_de: float,
    two: bool,
    fz_cin: np.ndarray,
    fz_kin: np.ndarray,
    fz_grd: np.ndarray,
    fz_mf: np.ndarray,
    fz_rul: np.ndarray,
    fz_mid: np.ndarray,
) -> tuple[float, float]:
    """Crisp outputs ``(U, alpha)`` of layers I and II for saturated inputs ``(x_e, x_de)``.

    The same arithmetic as :func:`mamdani_eval` on each layer (hence bit-identical results),
    organised for speed; ``alpha`` is 1 unless ``two``. T must be 7 (the rule tables are
    7 x 7; :class:`~.controllers.ControllerConfig` enforces it; other tables raise
    ``ValueError``), any grid size M works.

    * The 14 Gaussian memberships are computed once for both layers when their input centres
      and widths are equal (always, for a :class:`~.controllers.ControllerConfig`), and so is
      each rule strength ``min(mu_E, mu_DE)``; only the rule -> output-term scatter (branch
      free ``max``) differs per layer.
    * Aggregation ``m_j = max_k min(s_k, mu_k(y_j))`` runs with the grid index innermost and
      the strengths in registers, a loop LLVM vectorises (min/max are exact, so lane order is
      irrelevant), writing ``m`` to stack scratch in chunks of :data:`_GRID_CHUNK` points.
    * One pass then adds ``sum y_j m_j`` and ``sum m_j`` of both layers in grid order (the
      same sequential order as :func:`mamdani_eval`), four independent chains interleaved.

    Scratch is on the stack (:func:`~.jit.stack_f64`); nothing is allocated.
    """
    if fz_mf.shape[1] != 7 or fz_cin.shape[1] != 7 or fz_rul.shape[1] != 7 or fz_rul.shape[2] != 7:
        raise ValueError('controller_step needs fuzzy tables of 7 terms (7 x 7 rules)')
    nm = fz_mf.shape[2]
    nl = 2 if two else 1
    mid0 = fz_mid[0]
    mid1 = fz_mid[1]
    mu = stack_f64(32)  # [0:8] mu_E, [8:16] mu_DE of layer I; [16:32] the same, layer II
    st = stack_f64(16)  # [0:8] term strengths of layer I, [8:16] of layer II
    agg = stack_f64(256)  # 2 * _GRID_CHUNK: aggregated MF of one grid chunk, per layer
    sep = fz_kin[1] != fz_kin[0]
    for a in range(7):
        sep = sep or fz_cin[1, a] != fz_cin[0, a]
    o2 = 16 if sep else 0  # where layer II's memberships are
    for lay in range(nl if sep else 1):
        kin = fz_kin[lay]
        for a in range(7):
            d = x_e - fz_cin[lay, a]
            mu[16 * lay + a] = exp_fast(-(d * d) * kin)
            d = x_de - fz_cin[lay, a]
            mu[16 * lay + 8 + a] = exp_fast(-(d * d) * kin)
    for k in range(16):
        st[k] = 0.0
    for b in range(7):
        mb = mu[8 + b]
        for a in range(7):
            ma = mu[a]
            fire = ma if ma < mb else mb
            k = fz_rul[0, b, a] & 7
            c = st[k]
            st[k] = fire if fire > c else c
            if two:
                if sep:
                    ma = mu[o2 + a]
                    mb2 = mu[o2 + 8 + b]
                    fire = ma if ma < mb2 else mb2
                k = 8 + (fz_rul[1, b, a] & 7)
                c = st[k]
                st[k] = fire if fire > c else c
    # FOFPID (nl = 1): the second pair of sums repeats layer I; being independent of the
    # first pair it costs next to nothing and keeps the loop free of a branch.
    lay2 = nl - 1
    num0 = 0.0
    den0 = 0.0
    num1 = 0.0
    den1 = 0.0
    for c0 in range(0, nm, _GRID_CHUNK):
        c1 = c0 + _GRID_CHUNK if c0 + _GRID_CHUNK < nm else nm
        for lay in range(nl):
            s0 = st[8 * lay]
            s1 = st[8 * lay + 1]
            s2 = st[8 * lay + 2]
            s3 = st[8 * lay + 3]
            s4 = st[8 * lay + 4]
            s5 = st[8 * lay + 5]
            s6 = st[8 * lay + 6]
            base = _GRID_CHUNK * lay - c0
            for j in range(c0, c1):
                v = fz_mf[lay, 0, _u(j)]
                # mamdani_eval starts from m = 0 and takes max(0, min(s0, v)): the same value,
                # as strengths and MFs are >= 0 (only a NaN in the MF table would differ).
                m = s0 if s0 < v else v
                v = fz_mf[lay, 1, _u(j)]
                v = s1 if s1 < v else v
                m = v if v > m else m
                v = fz_mf[lay, 2, _u(j)]
                v = s2 if s2 < v else v
                m = v if v > m else m
                v = fz_mf[lay, 3, _u(j)]
                v = s3 if s3 < v else v
                m = v if v > m else m
                v = fz_mf[lay, 4, _u(j)]
                v = s4 if s4 < v else v
                m = v if v > m else m
                v = fz_mf[lay, 5, _u(j)]
                v = s5 if s5 < v else v
                m = v if v > m else m
                v = fz_mf[lay, 6, _u(j)]
                v = s6 if s6 < v else v
                m = v if v > m else m
                agg[base + j] = m
        base2 = _GRID_CHUNK * lay2 - c0
        for j in range(c0, c1):
            m = agg[j - c0]
            num0 += fz_grd[0, _u(j)] * m
            den0 += m
            m = agg[base2 + j]
            num1 += fz_grd[lay2, _u(j)] * m
            den1 += m
    u_f = num0 / den0 if den0 > 0.0 else mid0
    alpha = 1.0
    if two:
        alpha = num1 / den1 if den1 > 0.0 else mid1
    return u_f, alpha
