"""Numba kernels for the FOSTFPID / FOFPID / IOSTFPID controllers (Sections 4-5, eqs. 20-42).

Numba is an accelerator, not a requirement: when it cannot be imported, :func:`njit` returns
the decorated function unchanged and every kernel below runs as plain Python with the same
results (only slower). All kernels are ``@njit(cache=True, nogil=True)`` scalar loops without
``fastmath``; the hot kernels (:func:`gl_dot`, :func:`mamdani_eval`, :func:`controller_step`,
:func:`controller_step_all`) allocate nothing, so that a fused ``@njit`` episode loop elsewhere
can call them directly ~10^8 times.

Speed and exactness of :func:`controller_step` (the batched tuner spends ~85 % of its time
there): both fuzzy layers are evaluated in one pass (:func:`_fuzzy_pair`) that shares the 14
input memberships and the 49 rule strengths, runs the 7 x M aggregation as a loop LLVM
vectorises and adds the four centroid sums in one loop; scratch lives on the stack
(:func:`_stack_f64`) and the kernel is compiled without the numba runtime (:data:`_HOT`), so
it emits no reference counting. Every floating-point operation and its order are those of the
straightforward kernel (sequential GL sums, :func:`mamdani_eval` per layer), so its outputs are
bit-identical to it (min/max selects are exact in any grouping); no ``fastmath``.

CPU independence: the kernels call no libm. glibc's ``exp`` and ``pow`` (what ``math.exp`` and
``**`` compile to) have FMA and SSE2 builds chosen at load time that round differently, and
the chaotic loop amplifies one ulp; so memberships use :func:`exp_fast` and the GL scales
:func:`pow_pos`, which use only IEEE ``+ - * /``, integer operations and tables from
:mod:`.exact`. Without ``fastmath`` numba emits no FMA and reorders nothing (the LLVM IR has no
``contract``/``reassoc`` flags); vectorised loops (``min``/``max`` selects, gathers) and the
vector width chosen for the host CPU do not change any result.

Packed layout
-------------
The controller state and parameters are plain arrays, one row per SISO loop ``i`` (``N`` loops:
3 joints for a node, ``P * 3`` flattened for a batch of ``P`` particles). ``T`` is the number of
fuzzy terms (7), ``M`` the number of output-grid points (101), ``L`` the GL memory (100).
The argument order of :func:`controller_step` after ``(i, r, y)`` is exactly the field order of
:class:`fost_controller.core.controllers.Packed` (what :func:`~.controllers.pack` returns)
followed by ``out``:

====== ============ ======= =================================================================
name   shape        dtype   meaning
====== ============ ======= =================================================================
kind   scalar       int     controller code | option flags: bits 0-1 (``kind & KIND_MASK``)
                            0 = FOSTFPID, 1 = FOFPID (alpha = 1, layer II skipped),
                            2 = IOSTFPID; flag :data:`FLAG_ALPHA_INSIDE` (4): alpha inside the
                            integral, ``u = alpha kupd U + kupi I^lam[alpha U]`` (``ubuf``
                            then holds ``alpha U``); without it ``u = alpha (kupd U + kupi
                            I^lam[U])`` (eq. 41 as printed, the default); flag
                            :data:`FLAG_GL_BLOCKED` (8): both GL sums by :func:`gl_blocked`
gains  (N, 6)       float64 columns kp, kd, kupd, kupi, mu, lam (*effective* orders: 1, 1 for
                            IOSTFPID whatever the user's JointGains said)
wd     (N, L)       float64 GL weights of order +mu (differentiator), ``gl_weights(mu, L)``
wi     (N, L)       float64 GL weights of order -lam (integrator), ``gl_weights(-lam, L)``
hd     (N,)         float64 h ** -mu   (scale of the GL derivative, eq. 20)
hi     (N,)         float64 h ** lam   (scale of the GL integral,   eq. 20)
ebuf   (N, L)       float64 state: ring buffer of the error e (zeros before the start)
ubuf   (N, L)       float64 state: ring buffer of the layer-I output U
pos    (N,)         int64   state: ring index the *next* sample is written to, 0 <= pos < L
work   (N, 3 T)     float64 scratch of :func:`mamdani_eval` (per loop, so loops may run on
                            different threads): [0:T] mu of E, [T:2T] mu of DE, [2T:3T]
                            output-term strengths; :func:`controller_step` leaves it untouched
                            (its scratch is on the stack). With :data:`FLAG_GL_BLOCKED`:
                            (N, 3 T + 2 B), B = :data:`GL_BLOCK`, and [3T:3T+B], [3T+B:3T+2B]
                            hold the tails of the current block of D^mu and I^lam (state)
fz_uin (2,)         float64 input universe (lo, hi) of E and DE, both layers
fz_cin (2, T)       float64 input MF centres, row 0 = layer I, row 1 = layer II
fz_kin (2,)         float64 1 / (2 sigma_in^2) of the Gaussian input MFs, per layer
fz_grd (2, M)       float64 output grid (M evenly spaced points of the output universe)
fz_mf  (2, T, M)    float64 output MFs sampled on the grid
fz_rul (2, T, T)    int64   rule table: fz_rul[layer, DE term, E term] -> output term index
fz_mid (2,)         float64 centre of the output universe (returned if all strengths are 0)
out    (8, N)       float64 output rows: e, de, E, DE, U, alpha, integral, u (see OUT_*)
====== ============ ======= =================================================================

The ring buffers hold the sample of step ``k`` at index ``(pos0 + k) % L``; the GL sum of step
``k`` is ``sum_{j<L} w[j] * buf[(p - j) % L]`` with ``p`` the index just written.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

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

try:
    from numba import njit as _numba_njit
    from numba import types as _nb_types
    from numba.core import cgutils as _nb_cgutils
    from numba.core.config import DISABLE_JIT as _NB_DISABLE_JIT
    from numba.extending import intrinsic as _nb_intrinsic

    HAVE_NUMBA = True
except ImportError:  # pragma: no cover - exercised only where numba is absent
    _numba_njit = None
    HAVE_NUMBA = False
    _NB_DISABLE_JIT = True


def _no_nrt_option() -> dict[str, bool]:
    """``{'_nrt': False}`` where numba has that (internal, long-standing) option, else ``{}``.

    A kernel compiled without the numba runtime emits no reference counting (otherwise every
    array argument whose last use numba cannot pair up costs an atomic ``NRT_incref`` /
    ``NRT_decref`` call per invocation: ~20 per controller step, ~10 % of its time) and fails
    to compile if it ever allocates. Without the option the kernels are the same, only slower.
    """
    if not HAVE_NUMBA:
        return {}
    try:
        from numba.core.cpu import CPUTargetOptions
    except ImportError:  # pragma: no cover - numba reorganised
        return {}
    return {'_nrt': False} if hasattr(CPUTargetOptions, '_nrt') else {}


#: Extra ``njit`` options of the allocation-free hot kernels.
_HOT = _no_nrt_option()

__all__ = [
    'HAVE_NUMBA',
    'FLAG_ALPHA_INSIDE',
    'FLAG_GL_BLOCKED',
    'GL_BLOCK',
    'KIND_FOFPID',
    'KIND_FOSTFPID',
    'KIND_IOSTFPID',
    'KIND_MASK',
    'N_OUT',
    'OUT_ALPHA',
    'OUT_DE',
    'OUT_DE_SAT',
    'OUT_E',
    'OUT_E_SAT',
    'OUT_INTEGRAL',
    'OUT_U',
    'OUT_U_FUZZY',
    'STATUS_BAD_R',
    'STATUS_BAD_Y',
    'STATUS_OK',
    'controller_step',
    'controller_step_all',
    'exp_fast',
    'gl_blocked',
    'gl_block_refresh',
    'gl_dot',
    'gl_weights_row',
    'mamdani_eval',
    'njit',
    'pow_pos',
    'reset_loop',
    'sat',
    'set_loop_gains',
    'WORK_TAIL0',
]


def njit(*args: Any, **kwargs: Any) -> Any:
    """Compile with ``numba.njit`` when numba is importable, else return the function unchanged.

    Accepts both the bare form ``@njit`` and the called form ``@njit(cache=True, ...)``.
    """
    if _numba_njit is not None:
        return _numba_njit(*args, **kwargs)
    if len(args) == 1 and callable(args[0]) and not kwargs:
        return args[0]

    def _identity(func: Callable[..., Any]) -> Callable[..., Any]:
        return func

    return _identity


def _stack_f64(n: int) -> Any:
    """Uninitialised float64 scratch of ``n`` elements (``n`` a literal int) on the stack.

    Compiled: an ``alloca`` in the entry block of the calling kernel, typed as a raw pointer
    (``p[k]`` loads/stores, no bounds or negative-index handling, nothing allocated on the heap,
    private to the calling thread). It lives until the *calling function* returns, so only use
    it in the function that calls it (or in helpers inlined into it with ``inline='always'``).
    Plain Python (no numba, or ``NUMBA_DISABLE_JIT=1``): a numpy array of zeros.
    """
    return np.zeros(n)


if HAVE_NUMBA and not _NB_DISABLE_JIT:

    def _make_stack_intrinsic(nbtype: Any) -> Any:
        @_nb_intrinsic
        def _stack(typingctx: Any, n: Any) -> Any:
            if not isinstance(n, _nb_types.IntegerLiteral):
                return None
            size = n.literal_value

            def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
                ty = context.get_value_type(nbtype)
                count = context.get_constant(_nb_types.intp, size)
                return _nb_cgutils.alloca_once(builder, ty, size=count)

            return _nb_types.CPointer(nbtype)(n), codegen

        return _stack

    _stack_f64 = _make_stack_intrinsic(_nb_types.float64)  # noqa: F811


# Controller kinds (the ``kind`` argument of the kernels: ``kind & KIND_MASK``).
KIND_FOSTFPID = 0
KIND_FOFPID = 1
KIND_IOSTFPID = 2
#: Bits of ``kind`` that hold the controller kind; the higher bits are option flags.
KIND_MASK = 3
#: Flag of ``kind``: alpha acts inside the integral, ``u = alpha kupd U + kupi I^lam[alpha U]``.
FLAG_ALPHA_INSIDE = 4
#: Flag of ``kind``: both GL sums by the blocked scheme :func:`gl_blocked` (long memories).
FLAG_GL_BLOCKED = 8
#: Head length ``B`` (samples) of :func:`gl_blocked`: the newest ``B`` terms are summed every
#: step, the older ones once per block of ``B`` steps.
GL_BLOCK = 64
#: First column of the GL tails in ``work`` (after the 3 T = 21 columns of mamdani_eval).
WORK_TAIL0 = 21

# Rows of the (8, N) output buffer.
OUT_E = 0  # e = r - y
OUT_DE = 1  # de = D^mu e
OUT_E_SAT = 2  # E = sat(kp e)
OUT_DE_SAT = 3  # DE = sat(kd de)
OUT_U_FUZZY = 4  # U = FLC_I(E, DE)
OUT_ALPHA = 5  # alpha = FLC_II(E, DE) (1 for FOFPID)
OUT_INTEGRAL = 6  # I = I^lam[U] (I^lam[alpha U] with FLAG_ALPHA_INSIDE)
OUT_U = 7  # u = alpha (kupd U + kupi I) (alpha (kupd U) + kupi I with FLAG_ALPHA_INSIDE)
N_OUT = 8

# Return codes of controller_step_all.
STATUS_OK = 0
STATUS_BAD_R = 1
STATUS_BAD_Y = 2


@njit(cache=True, nogil=True)
def sat(x: float, lo: float, hi: float) -> float:
    """Saturate ``x`` to ``[lo, hi]`` (NaN passes through unchanged)."""
    if x < lo:
        return lo
    if x > hi:
        return hi
    return x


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
def _u(k: int) -> Any:
    """``k`` (known to be >= 0) as an unsigned index: numba then skips negative-index fix-ups."""
    return np.uint64(k)


# ------------------------------------------------------------------------------------------
# exp and pow with the same result on every CPU (see fost_controller.core.exact: glibc's exp
# and pow, which math.exp and ** compile to, have FMA and SSE2 builds that round differently).
# Only IEEE + - * / (no fastmath: numba neither fuses them into FMAs nor reorders them),
# integer operations, table look-ups and exact scalings by powers of two.
# ------------------------------------------------------------------------------------------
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

    The single-layer reference kernel: :func:`controller_step` evaluates both layers with
    :func:`_fuzzy_pair` instead, which gives bit-identical results (tested) in less time.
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
def _fuzzy_pair(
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

    Scratch is on the stack (:func:`_stack_f64`); nothing is allocated.
    """
    if fz_mf.shape[1] != 7 or fz_cin.shape[1] != 7 or fz_rul.shape[1] != 7 or fz_rul.shape[2] != 7:
        raise ValueError('controller_step needs fuzzy tables of 7 terms (7 x 7 rules)')
    nm = fz_mf.shape[2]
    nl = 2 if two else 1
    mid0 = fz_mid[0]
    mid1 = fz_mid[1]
    mu = _stack_f64(32)  # [0:8] mu_E, [8:16] mu_DE of layer I; [16:32] the same, layer II
    st = _stack_f64(16)  # [0:8] term strengths of layer I, [8:16] of layer II
    agg = _stack_f64(256)  # 2 * _GRID_CHUNK: aggregated MF of one grid chunk, per layer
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

    Both GL sums use :func:`gl_dot`; both fuzzy layers are evaluated together by
    :func:`_fuzzy_pair` (bit-identical to :func:`mamdani_eval` per layer). ``work`` is not
    used (the scratch is on the stack); it stays in the signature for the :class:`Packed`
    layout, except for :data:`FLAG_GL_BLOCKED`, whose GL tails live in ``work[:, 21:]``
    (``ValueError`` if it is narrower than ``21 + 2 GL_BLOCK``). Compiled with
    ``error_model='numpy'`` (every division is guarded, so the
    ``ZeroDivisionError`` checks are dead code) and without the numba runtime (:data:`_HOT`:
    no reference counting; an allocation here would fail to compile). Raises ``ValueError``
    for fuzzy tables that are not 7-term.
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
    u_f, alpha = _fuzzy_pair(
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
