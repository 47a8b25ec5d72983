"""Elementary functions whose results are the same on every x86-64 CPU (stdlib + numpy only).

Why: the tuned FOSTFPID loop is chaotic, so one ulp of difference in a fuzzy MF table, a GL
scale ``h^-mu`` or a per-step membership changes a 10 s run's objective by ~0.1 %, and numpy's
SIMD ``exp`` / ``**``, glibc's ``exp`` / ``pow`` / ``log`` (ifunc builds) and BLAS sums all
depend on the machine. This module builds only on what does not: IEEE-754 ``+ - * /`` and
``sqrt`` (numpy and numba without ``fastmath`` never fuse them into an FMA), exact operations
(power-of-two scaling, comparisons, integer arithmetic) and software arithmetic
(:mod:`decimal`, :mod:`fractions`):

* :func:`exp_exact`, :func:`pow_exact`: element-wise through :mod:`decimal` at
  :data:`DECIMAL_DIGITS` digits, correctly rounded (unless within ~1e-40 of a rounding
  boundary); ~50-250 us per element, for construction-time tables and scale factors.
* :func:`exp_fast`: ``exp`` of an array by Tang's table method, max error ~0.51 ulp; the
  per-step membership ``exp`` of the numpy backend, bit-identical to its scalar twin in the
  numba kernels, :func:`~.kernels_exact.exp_fast`.
* The constant tables of both exps and of the kernels' double-double ``pow``
  (:func:`~.kernels_exact.pow_pos`), computed at import (a few ms).

Which machine dependences, and how they show: ``docs/design.md``, "The controller core".
"""

from __future__ import annotations

import functools
import math
from decimal import Context, Decimal, Overflow, Underflow
from fractions import Fraction

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    'DECIMAL_DIGITS',
    'LN2',
    'exp_exact',
    'exp_fast',
    'pow_exact',
]

#: Significant digits of the :mod:`decimal` evaluation (a double needs 17; the margin makes a
#: wrong final rounding a ~1e-23 event per value).
DECIMAL_DIGITS = 40

# Overflow/underflow give Infinity/0 (float() maps them to inf/0.0 or a subnormal); invalid
# operations (e.g. a negative base with a non-integer exponent) raise.
_CTX = Context(prec=DECIMAL_DIGITS, Emax=999_999, Emin=-999_999)
for _flag in (Overflow, Underflow):
    _CTX.traps[_flag] = False
_CTX60 = Context(prec=60)

#: ``ln 2`` correctly rounded (what every correct ``math.log(2.0)`` returns).
LN2 = float(Decimal(2).ln(_CTX60))


@functools.lru_cache(maxsize=65536)
def _exp1(x: float) -> float:
    if math.isnan(x):
        return x
    if x > 710.0:  # exp(709.79) > DBL_MAX already
        return math.inf
    if x < -746.0:  # exp(-745.14) < 2^-1075 already
        return 0.0
    return float(_CTX.exp(Decimal(x)))


@functools.lru_cache(maxsize=65536)
def _pow1(base: float, exponent: float) -> float:
    if not (math.isfinite(base) and math.isfinite(exponent)) or base < 0.0:
        raise ValueError(
            f'pow_exact needs a finite base >= 0 and a finite exponent, got {base!r}, {exponent!r}'
        )
    if exponent == 0.0:
        return 1.0
    if base == 0.0:
        return 0.0 if exponent > 0.0 else math.inf
    return float(_CTX.power(Decimal(base), Decimal(exponent)))


def exp_exact(x: ArrayLike) -> NDArray[np.float64]:
    """Return ``exp(x)`` element-wise, correctly rounded, the same on every machine.

    Each element goes exactly into a :class:`decimal.Decimal`, ``exp`` is evaluated in
    software at :data:`DECIMAL_DIGITS` digits and ``float()`` rounds the result to the nearest
    double. NaN stays NaN, ``exp(inf) = inf``, ``exp(-inf) = 0``. Scalars are cached
    (:func:`functools.lru_cache`), so repeating a table costs a dictionary look-up per element.
    Returns a float64 array (0-d for a scalar).
    """
    xa = np.asarray(x, dtype=np.float64)
    out = np.fromiter((_exp1(float(v)) for v in xa.flat), dtype=np.float64, count=xa.size)
    return out.reshape(xa.shape)


def pow_exact(base: ArrayLike, exponent: ArrayLike) -> NDArray[np.float64]:
    """Return ``base ** exponent`` element-wise (broadcast), correctly rounded, CPU-independent.

    Both arguments go exactly into :class:`decimal.Decimal`; ``power`` is evaluated in software
    at :data:`DECIMAL_DIGITS` digits and ``float()`` rounds to the nearest double (so
    ``pow_exact(0.001, 1) == 0.001``, ``pow_exact(0.001, -1) == 1000``, ``pow_exact(4, 0.5) ==
    2``). Defined for a finite ``base >= 0`` and a finite ``exponent`` (``x^0 = 1``, ``0^y`` is
    0 for ``y > 0`` and inf for ``y < 0``); anything else raises ``ValueError``. Scalar pairs are
    cached. Returns a float64 array of the broadcast shape (0-d for scalars).
    """
    b, e = np.broadcast_arrays(
        np.asarray(base, dtype=np.float64), np.asarray(exponent, dtype=np.float64)
    )
    out = np.fromiter(
        (_pow1(float(u), float(v)) for u, v in zip(b.flat, e.flat, strict=True)),
        dtype=np.float64,
        count=b.size,
    )
    return out.reshape(b.shape)


# ------------------------------------------------------------------------------------------
# Tables of the table-driven exps (exp_fast here and in kernels_exact; its double-double pow)
# ------------------------------------------------------------------------------------------
def _dd(value: Fraction | Decimal) -> tuple[float, float]:
    """``value`` as a double-double ``hi + lo`` (``hi`` nearest double, ``lo`` nearest rest)."""
    fr = Fraction(value)
    hi = float(fr)
    return hi, float(fr - Fraction(hi))


#: ``log2 N`` and table size ``N`` of the exps: ``exp(x) = 2^(q + j/N) exp(r)`` with
#: ``k = q N + j = round(x N / ln2)``.
EXP_TABLE_BITS = 7
EXP_N = 1 << EXP_TABLE_BITS
_LN2_DEC = Decimal(2).ln(_CTX60)
_LN2_N = Fraction(_LN2_DEC) / EXP_N


def _exp2_table() -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``2^(j/N)`` for ``j < N`` as double-doubles, by square roots and products at 60 digits."""
    step = Decimal(2)
    for _ in range(EXP_TABLE_BITS):
        step = _CTX60.sqrt(step)
    hi = np.empty(EXP_N)
    lo = np.empty(EXP_N)
    value = Decimal(1)
    for j in range(EXP_N):
        hi[j], lo[j] = _dd(value)
        value = _CTX60.multiply(value, step)
    return hi, lo


#: ``2^(j/N) = EXP2_HI[j] + EXP2_LO[j]``, ``j = 0 .. N-1``.
EXP2_HI, EXP2_LO = _exp2_table()
#: ``N / ln 2`` (nearest double).
EXP_INV_LN2_N = float(1 / _LN2_N)
#: ``ln2 / N`` split for Cody-Waite reduction: ``HI`` has 32 significant bits, so ``k HI`` is
#: exact for ``|k| < 2^21``; ``LO`` = nearest double of the rest.
EXP_LN2_N_HI = math.ldexp(round(math.ldexp(float(_LN2_N), 39)), -39)
EXP_LN2_N_LO = float(_LN2_N - Fraction(EXP_LN2_N_HI))
#: ``ln2 / N`` as a double-double (range reduction of the double-double exp).
EXP_LN2_N_DD = _dd(_LN2_N)
#: ``1.5 * 2^52``: ``(x + SHIFT) - SHIFT`` rounds ``|x| < 2^51`` to the nearest integer.
EXP_SHIFT = 6755399441055744.0
#: Taylor coefficients ``1/n!`` of ``expm1(r) = r + r^2 (C2 + r (C3 + ...))`` (nearest doubles).
EXP_C2, EXP_C3, EXP_C4, EXP_C5, EXP_C6 = (
    float(Fraction(1, math.factorial(n))) for n in range(2, 7)
)
#: ``2^q`` for ``q = -1022 .. 1023`` (index ``q + 1022``).
POW2 = np.ldexp(1.0, np.arange(-1022, 1024))
#: Largest / smallest argument the exps evaluate; above: inf, below: 0.
EXP_MAX = 709.79
EXP_MIN = -745.2

# Double-double constants of kernels_exact.pow_pos: ln 2, atanh-series and exp-series coefficients.
#: ``ln 2`` as a double-double.
LN2_DD = _dd(_LN2_DEC)
#: Terms of ``atanh(s)/s = sum_k z^k / (2k + 1)``, ``z = s^2 <= 0.0295``: 20 reach 1e-33.
ATANH_TERMS = 20
ATANH_HI = np.array([_dd(Fraction(1, 2 * k + 1))[0] for k in range(ATANH_TERMS)])
ATANH_LO = np.array([_dd(Fraction(1, 2 * k + 1))[1] for k in range(ATANH_TERMS)])
#: Terms of ``exp(r) = sum_n r^n / n!``, ``|r| <= ln2 / 256``: 11 (n = 0..10) reach 1e-36.
EXPDD_TERMS = 11
INVFACT_HI = np.array([_dd(Fraction(1, math.factorial(n)))[0] for n in range(EXPDD_TERMS)])
INVFACT_LO = np.array([_dd(Fraction(1, math.factorial(n)))[1] for n in range(EXPDD_TERMS)])
for _arr in (EXP2_HI, EXP2_LO, POW2, ATANH_HI, ATANH_LO, INVFACT_HI, INVFACT_LO):
    _arr.setflags(write=False)


def _exp_reduced(xs: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Return ``(y, q)`` with ``exp(xs) ~ y 2^q``, ``y`` in about [0.99, 2.01] (see exp_fast)."""
    kd = xs * EXP_INV_LN2_N + EXP_SHIFT
    kd = kd - EXP_SHIFT
    k = kd.astype(np.int64)
    r = (xs - kd * EXP_LN2_N_HI) - kd * EXP_LN2_N_LO
    p = r + r * r * (EXP_C2 + r * (EXP_C3 + r * (EXP_C4 + r * (EXP_C5 + r * EXP_C6))))
    j = k & (EXP_N - 1)
    t = EXP2_HI[j]
    y = t + (t * p + EXP2_LO[j])
    return y, k >> EXP_TABLE_BITS


def exp_fast(x: ArrayLike) -> NDArray[np.float64]:
    """Return ``exp(x)`` element-wise from IEEE ``+ - *`` and table look-ups: CPU-independent.

    Tang's table method (as in glibc's ``exp``, without FMA): ``k = round(x N / ln2)``
    (``N = 128``), ``j = k mod N``, ``q = floor(k / N)``, ``r = x - k ln2/N`` (Cody-Waite:
    ``k HI`` exact, ``|r| <= ln2/256``), ``exp(x) = 2^q (T_j + (T_j p + t_j))`` with
    ``T_j + t_j = 2^(j/N)`` (double-double table) and ``p = r + r^2 (1/2! + r (1/3! + ... r/6!))
    ~ expm1(r)``; ``2^q`` is applied by exact multiplications (rounded once only when the
    result is subnormal). Max error ~0.51 ulp (the correctly rounded value in all but ~1 in
    1000 arguments). NaN stays NaN, ``x > 709.79`` gives inf, ``x < -745.2`` gives 0.

    Bit-identical to the scalar :func:`~.kernels_exact.exp_fast` of the kernels (same
    operations in the same order). Returns a float64 array of the shape of ``x``. About 30
    numpy operations per call whatever the size (the per-step memberships of the numpy backend
    are 2 calls on a few dozen elements).
    """
    xa = np.asarray(x, dtype=np.float64)
    if xa.size and xa.min() >= -708.0 and xa.max() <= 709.0:  # q in [-1022, 1022]; no NaN
        y, q = _exp_reduced(xa)
        return y * POW2[q + 1022]
    ok = (xa >= EXP_MIN) & (xa <= EXP_MAX)
    y, q = _exp_reduced(np.where(ok, xa, 0.0))
    out = y * POW2[np.clip(q, -1022, 1023) + 1022]
    big = q > 1023
    if big.any():
        with np.errstate(over='ignore'):
            out[big] = (y[big] * POW2[1023 + 1022]) * 2.0
    small = q < -1022
    if small.any():
        out[small] = (y[small] * POW2[q[small] + 54 + 1022]) * POW2[-54 + 1022]
    out = np.where(ok, out, np.where(xa > EXP_MAX, np.inf, np.where(xa < EXP_MIN, 0.0, xa)))
    return out.reshape(xa.shape)
