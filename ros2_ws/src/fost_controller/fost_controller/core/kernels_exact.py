"""Libm-free ``exp`` and ``pow`` kernels: the same bits on every CPU (numba or plain Python).

glibc's ``exp`` and ``pow`` (what ``math.exp`` and ``**`` compile to) have FMA and SSE2 builds
chosen at load time that round differently, and the chaotic closed loop amplifies one ulp; so
the fuzzy memberships use :func:`exp_fast` and the GL scales :func:`pow_pos`, which use only
IEEE ``+ - * /`` (no ``fastmath``: numba neither fuses them into FMAs nor reorders them),
integer operations, table look-ups from :mod:`.exact` and exact scalings by powers of two.
"""

from __future__ import annotations

import math

from .exact import (
    ATANH_HI,
    ATANH_LO,
    ATANH_TERMS,
    EXP2_HI,
    EXP2_LO,
    EXP_C2,
    EXP_C3,
    EXP_C4,
    EXP_C5,
    EXP_C6,
    EXP_INV_LN2_N,
    EXP_LN2_N_DD,
    EXP_LN2_N_HI,
    EXP_LN2_N_LO,
    EXP_MAX,
    EXP_MIN,
    EXP_N,
    EXP_SHIFT,
    EXP_TABLE_BITS,
    EXPDD_TERMS,
    INVFACT_HI,
    INVFACT_LO,
    LN2_DD,
    POW2,
)
from .jit import njit
from .jit import unsigned_index as _u

__all__ = ['exp_fast', 'pow_pos']


@njit(cache=True, nogil=True, inline='always')
def _scale2(y: float, q: int) -> float:
    """``y * 2^q`` for ``y`` in about [0.99, 2.01] and ``-1076 <= q <= 1024``, by exact products.

    Rounded once (round to nearest) only when the result is subnormal; overflows to inf.
    """
    if q < -1022:
        return (y * POW2[_u(q + 54 + 1022)]) * POW2[-54 + 1022]
    if q > 1023:
        return (y * POW2[1023 + 1022]) * 2.0
    return y * POW2[_u(q + 1022)]


@njit(cache=True, nogil=True, inline='always')
def exp_fast(x: float) -> float:
    """``exp(x)``, max error ~0.51 ulp, the same bits on every CPU (scalar twin of exact.exp_fast).

    ``k = round(x N / ln2)`` (``N = 128``), ``r = x - k ln2/N`` (Cody-Waite, ``|r| <= ln2/256``),
    ``exp(x) = 2^floor(k/N) (T + (T p + t))`` with ``T + t = 2^((k mod N)/N)`` (double-double
    table) and ``p = r + r^2 (1/2! + r (1/3! + ... r/6!))``. The same operations in the same
    order as :func:`fost_controller.core.exact.exp_fast`, hence bit-identical to it.
    """
    if not (x >= EXP_MIN and x <= EXP_MAX):
        if x > EXP_MAX:
            return math.inf
        if x < EXP_MIN:
            return 0.0
        return x  # NaN
    kd = x * EXP_INV_LN2_N + EXP_SHIFT
    kd = kd - EXP_SHIFT
    k = int(kd)
    r = (x - kd * EXP_LN2_N_HI) - kd * EXP_LN2_N_LO
    p = r + r * r * (EXP_C2 + r * (EXP_C3 + r * (EXP_C4 + r * (EXP_C5 + r * EXP_C6))))
    j = k & (EXP_N - 1)
    t = EXP2_HI[_u(j)]
    y = t + (t * p + EXP2_LO[_u(j)])
    return _scale2(y, k >> EXP_TABLE_BITS)


@njit(cache=True, nogil=True, inline='always')
def _two_sum(a: float, b: float) -> tuple[float, float]:
    """Return ``(s, e)`` with ``s = fl(a + b)`` and ``a + b = s + e`` exactly (Knuth)."""
    s = a + b
    bb = s - a
    return s, (a - (s - bb)) + (b - bb)


@njit(cache=True, nogil=True, inline='always')
def _fast_two_sum(a: float, b: float) -> tuple[float, float]:
    """Return ``(s, e)``, ``a + b = s + e`` exactly, for ``|a| >= |b|`` (Dekker)."""
    s = a + b
    return s, b - (s - a)


@njit(cache=True, nogil=True, inline='always')
def _two_prod(a: float, b: float) -> tuple[float, float]:
    """Return ``(p, e)``, ``a b = p + e`` exactly (Veltkamp split, no FMA); |a|, |b| < 2^995."""
    p = a * b
    t = 134217729.0 * a  # 2^27 + 1
    ah = t - (t - a)
    al = a - ah
    t = 134217729.0 * b
    bh = t - (t - b)
    bl = b - bh
    return p, ((ah * bh - p) + ah * bl + al * bh) + al * bl


@njit(cache=True, nogil=True, inline='always')
def _dd_mul(ah: float, al: float, bh: float, bl: float) -> tuple[float, float]:
    """Double-double product ``(ah + al) (bh + bl)``, relative error ~2^-104."""
    p, e = _two_prod(ah, bh)
    e += ah * bl + al * bh
    return _fast_two_sum(p, e)


@njit(cache=True, nogil=True, inline='always')
def _dd_add(ah: float, al: float, bh: float, bl: float) -> tuple[float, float]:
    """Double-double sum ``(ah + al) + (bh + bl)`` (the accurate variant, exact cancellation)."""
    s, e = _two_sum(ah, bh)
    t, f = _two_sum(al, bl)
    e += t
    s, e = _fast_two_sum(s, e)
    e += f
    return _fast_two_sum(s, e)


@njit(cache=True, nogil=True)
def _log_dd(x: float) -> tuple[float, float]:
    """``ln x`` as a double-double (relative error ~1e-31) for a finite ``x > 0``.

    ``x = m 2^e`` with ``m`` in ``[sqrt(1/2), sqrt(2))``, ``ln m = 2 s sum_k s^2k / (2k + 1)``
    with ``s = (m - 1) / (m + 1)`` (``|s| <= 0.1716``, 20 terms), plus ``e ln2``.
    """
    m, e = math.frexp(x)
    if m < 0.7071067811865476:
        m = m + m
        e -= 1
    num = m - 1.0  # exact (Sterbenz)
    dh, dl = _two_sum(m, 1.0)
    q1 = num / dh
    ph, pl = _two_prod(q1, dh)
    q2 = (((num - ph) - pl) - q1 * dl) / dh
    sh, sl = _fast_two_sum(q1, q2)
    zh, zl = _dd_mul(sh, sl, sh, sl)
    ah = ATANH_HI[ATANH_TERMS - 1]
    al = ATANH_LO[ATANH_TERMS - 1]
    for k in range(ATANH_TERMS - 2, -1, -1):
        ah, al = _dd_mul(ah, al, zh, zl)
        ah, al = _dd_add(ah, al, ATANH_HI[k], ATANH_LO[k])
    lh, ll = _dd_mul(sh, sl, ah, al)
    ef = float(e)
    eh, el = _two_prod(ef, LN2_DD[0])
    el += ef * LN2_DD[1]
    eh, el = _fast_two_sum(eh, el)
    return _dd_add(eh, el, 2.0 * lh, 2.0 * ll)


@njit(cache=True, nogil=True)
def _exp_dd(th: float, tl: float) -> float:
    """``exp(th + tl)`` rounded to a double (correctly, but for ~1e-30 relative of the value).

    ``k = round(th N / ln2)``, ``r = t - k ln2/N`` in double-double, ``exp(r)`` by its Taylor
    series to ``r^10/10!`` in double-double, times ``2^(j/N)`` (double-double table), times
    ``2^floor(k/N)`` (a subnormal result is rounded twice).
    """
    if not (th >= EXP_MIN and th <= EXP_MAX):
        if th > EXP_MAX:
            return math.inf
        if th < EXP_MIN:
            return 0.0
        return th  # NaN
    kd = th * EXP_INV_LN2_N + EXP_SHIFT
    kd = kd - EXP_SHIFT
    k = int(kd)
    ph, pl = _two_prod(kd, EXP_LN2_N_DD[0])
    pl += kd * EXP_LN2_N_DD[1]
    rh, rl = _dd_add(th, tl, -ph, -pl)
    eh = INVFACT_HI[EXPDD_TERMS - 1]
    el = INVFACT_LO[EXPDD_TERMS - 1]
    for n in range(EXPDD_TERMS - 2, -1, -1):
        eh, el = _dd_mul(eh, el, rh, rl)
        eh, el = _dd_add(eh, el, INVFACT_HI[n], INVFACT_LO[n])
    j = k & (EXP_N - 1)
    yh, yl = _dd_mul(EXP2_HI[j], EXP2_LO[j], eh, el)
    return _scale2(yh + yl, k >> EXP_TABLE_BITS)


@njit(cache=True, nogil=True)
def pow_pos(x: float, y: float) -> float:
    """``x ** y`` for a finite ``x > 0`` and a finite ``y``, the same bits on every CPU.

    ``exp(y ln x)`` in double-double arithmetic (:func:`_log_dd`, :func:`_exp_dd`), so the
    result is the correctly rounded power unless it lies within ~1e-30 (relative) of a rounding
    boundary; it equals :func:`fost_controller.core.exact.pow_exact` (tested). ``y = 0, 1, -1``
    give ``1``, ``x`` and ``1 / x`` exactly (correctly rounded). About 1 us.
    """
    if y == 0.0:
        return 1.0
    if y == 1.0:
        return x
    if y == -1.0:
        return 1.0 / x
    lh, ll = _log_dd(x)
    th, tl = _two_prod(y, lh)
    tl += y * ll
    th, tl = _fast_two_sum(th, tl)
    return _exp_dd(th, tl)
