"""Numba kernels of one step of the baselines: discrete PID and computed torque.

Plain Python that :func:`~.jit.njit` compiles when numba is importable (and runs unchanged,
only slower, when it is not), so that a fused ``@njit`` episode loop elsewhere can call them.
They compute what :class:`~.pid.PidController` and
:class:`~.computed_torque.ComputedTorqueController` compute (same equations, same anti-windup
strategies, see those modules), on the packed arrays of :mod:`.baselines_packed`
(:class:`PidPacked`, :class:`CtPacked`, NamedTuples of arrays). Nothing is allocated.

Exactness. The PID kernel performs the class's floating-point operations, elementwise, in the
same order (no ``fastmath``, no contraction to FMA), so it is bit-identical to the class. The
computed-torque kernel evaluates the nominal model's ``M(q)`` and ``b(q, qd)`` (the same
Jacobian and recursive Newton-Euler formulas as :class:`~.arm_model.ArmModel`) and the matrix
products ``M a`` as sequential scalar sums, where the class uses numpy matrix products (BLAS,
whose summation order and FMA use are its own) and ``np.linalg.solve`` (LAPACK) for
back-calculation; the results agree to rounding (the tests hold them to 1e-12 N·m).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from .jit import njit

__all__ = [
    'AW_BACK_CALCULATION',
    'AW_CLAMP',
    'AW_CONDITIONAL',
    'AW_NONE',
    'CT_N_OUT',
    'CT_OUT_E',
    'CT_OUT_ED',
    'CT_OUT_INTEGRAL',
    'CT_OUT_RDD',
    'CT_OUT_U',
    'CT_OUT_V',
    'CT_WORK_PER_JOINT',
    'PID_N_OUT',
    'PID_OUT_D',
    'PID_OUT_E',
    'PID_OUT_INTEGRAL',
    'PID_OUT_U',
    'PID_OUT_V',
    'CtPacked',
    'PidPacked',
    'ct_reset',
    'ct_step',
    'pid_reset',
    'pid_step',
]

# Anti-windup strategy codes (index in ``pid.ANTIWINDUP``).
AW_NONE = 0
AW_CLAMP = 1
AW_CONDITIONAL = 2
AW_BACK_CALCULATION = 3

# Rows of the PID output buffer ``out`` (PID_N_OUT, N).
PID_OUT_E = 0  # e = r - y (rad)
PID_OUT_D = 1  # filtered derivative D (rad/s)
PID_OUT_INTEGRAL = 2  # error integral I after the step (rad s)
PID_OUT_V = 3  # unsaturated output v (N m)
PID_OUT_U = 4  # saturated output u (N m)
PID_N_OUT = 5

# Rows of the computed-torque output buffer ``out`` (CT_N_OUT, P, n).
CT_OUT_E = 0  # e = r - q (rad)
CT_OUT_ED = 1  # ed = rd - qd (rad/s)
CT_OUT_RDD = 2  # reference acceleration fed forward (rad/s^2)
CT_OUT_INTEGRAL = 3  # error integral I after the step (rad s)
CT_OUT_V = 4  # unsaturated torque (N m)
CT_OUT_U = 5  # saturated torque (N m)
CT_N_OUT = 6

#: Scratch per joint of one arm in ``CtPacked.work`` (``work`` has ``n * (this + n)``
#: columns: 16 vectors of length n, then the n x n mass matrix, then an n x n solve copy).
CT_WORK_PER_JOINT = 16


class PidPacked(NamedTuple):
    """Parameters and state of ``N`` independent PID loops (one row per loop ``i``).

    All per-loop arrays are float64 of shape (N,) unless stated.
    """

    #: Anti-windup strategy code (``AW_*``).
    aw: int
    #: Sample time (s).
    h: float
    #: Gains kp (N·m/rad), ki (N·m/(rad·s)), kd (N·m·s/rad).
    kp: NDArray[np.float64]
    ki: NDArray[np.float64]
    kd: NDArray[np.float64]
    #: Derivative filter pole ``a = exp(-h / tf)`` (0 for ``tf = 0``).
    a: NDArray[np.float64]
    #: Output bounds (N·m).
    u_min: NDArray[np.float64]
    u_max: NDArray[np.float64]
    #: Bounds of ``ki I`` for clamp (N·m).
    i_min: NDArray[np.float64]
    i_max: NDArray[np.float64]
    #: Back-calculation tracking time (s); unused by the other strategies.
    tt: NDArray[np.float64]
    #: State: error integral I (rad·s), filtered derivative D (rad/s), previous error (rad).
    integral: NDArray[np.float64]
    deriv: NDArray[np.float64]
    e_prev: NDArray[np.float64]
    #: State: 1 once the loop has a previous error, else 0 (int64).
    has_prev: NDArray[np.int64]
    #: Outputs of the last step, (PID_N_OUT, N), rows ``PID_OUT_*``.
    out: NDArray[np.float64]


class CtPacked(NamedTuple):
    """Parameters and state of ``P`` computed-torque controllers of ``n``-joint arms.

    Gains and state are (P, n) (row ``a`` = arm ``a``); bounds and the nominal model are
    shared by every arm. The model arrays are those of :class:`~.arm_model.ArmModel`.
    """

    #: Anti-windup strategy code (``AW_*``).
    aw: int
    #: Sample time (s).
    h: float
    #: Nominal gravitational acceleration along -y (m/s^2).
    g: float
    #: True: no acceleration feedforward (``rdd_source = 'zero'``); else the backward
    #: difference of the reference velocity (0 on the first step).
    rdd_zero: bool
    #: Gains kp (1/s^2), kd (1/s), ki (1/s^3), (P, n).
    kp: NDArray[np.float64]
    kd: NDArray[np.float64]
    ki: NDArray[np.float64]
    #: Torque bounds (N·m) and clamp bounds of ``ki I`` (rad/s^2), (n,).
    u_min: NDArray[np.float64]
    u_max: NDArray[np.float64]
    i_min: NDArray[np.float64]
    i_max: NDArray[np.float64]
    #: Back-calculation tracking time (s), (n,); unused by the other strategies.
    tt: NDArray[np.float64]
    #: Model: fixed joint yaws (rad), axis signs, joint 1 position (m), (n,), (n,), (2,).
    yaw: NDArray[np.float64]
    axes: NDArray[np.float64]
    base: NDArray[np.float64]
    #: Model: segment to the next joint (the tip for the last body) in each body frame (m),
    #: (n, 2); centres of mass in the body frames (m), (n, 2); masses (kg), (n,).
    offsets: NDArray[np.float64]
    com: NDArray[np.float64]
    masses: NDArray[np.float64]
    #: Model: rotational part of the mass matrix ``sum_i izz_i j_i^T j_i`` (kg·m^2), (n, n).
    rot: NDArray[np.float64]
    #: State: error integral I (rad·s) and previous reference velocity (rad/s), (P, n).
    integral: NDArray[np.float64]
    rd_prev: NDArray[np.float64]
    #: State: 1 once the arm has a previous reference velocity, else 0, (P,) int64.
    has_prev: NDArray[np.int64]
    #: Scratch, (P, n * (CT_WORK_PER_JOINT + 2 n)).
    work: NDArray[np.float64]
    #: Outputs of the last step, (CT_N_OUT, P, n), rows ``CT_OUT_*``.
    out: NDArray[np.float64]


@njit(cache=True, nogil=True, inline='always')
def _clip(x: float, lo: float, hi: float) -> float:
    """``np.clip(x, lo, hi)`` for ``lo <= hi`` (NaN passes through)."""
    if x < lo:
        return lo
    if x > hi:
        return hi
    return x


@njit(cache=True, nogil=True)
def pid_step(i: int, r: float, y: float, pk: PidPacked) -> float:
    """One sample of PID loop ``i``: advance its state, write ``pk.out[:, i]``; return ``u``.

    ``e = r - y``; ``D = a D + (1 - a) (e - e_prev) / h`` (0 on the first step);
    ``v = kp e + ki I + kd D`` with the anti-windup update of ``I`` (see :mod:`.pid`);
    ``u = clip(v, u_min, u_max)`` (N·m). ``r``, ``y`` (rad) must be finite (not checked).
    """
    h = pk.h
    e = r - y
    if pk.has_prev[i] != 0:
        a = pk.a[i]
        deriv = a * pk.deriv[i] + (1.0 - a) * (e - pk.e_prev[i]) / h
    else:
        deriv = 0.0
    v_free = pk.kp[i] * e + pk.kd[i] * deriv
    ki = pk.ki[i]
    lo = pk.u_min[i]
    hi = pk.u_max[i]
    integral = pk.integral[i]
    active = ki > 0.0
    ki_safe = ki if active else 1.0
    cand = integral + e * h if active else 0.0
    aw = pk.aw
    if aw == AW_BACK_CALCULATION:
        v = v_free + ki * cand
        u = _clip(v, lo, hi)
        corr = h * (u - v) / (ki_safe * pk.tt[i]) if active else 0.0
        used = cand + corr
    else:
        if aw == AW_CLAMP:
            used = _clip(cand, pk.i_min[i] / ki_safe, pk.i_max[i] / ki_safe) if active else 0.0
        elif aw == AW_CONDITIONAL:
            v_pre = v_free + ki * integral
            hold = active and ((v_pre >= hi and e > 0.0) or (v_pre <= lo and e < 0.0))
            used = integral if hold else cand
        else:
            used = cand
        v = v_free + ki * used
        u = _clip(v, lo, hi)
    pk.integral[i] = used
    pk.deriv[i] = deriv
    pk.e_prev[i] = e
    pk.has_prev[i] = 1
    out = pk.out
    out[PID_OUT_E, i] = e
    out[PID_OUT_D, i] = deriv
    out[PID_OUT_INTEGRAL, i] = used
    out[PID_OUT_V, i] = v
    out[PID_OUT_U, i] = u
    return u


@njit(cache=True, nogil=True)
def pid_reset(i: int, pk: PidPacked) -> None:
    """Clear loop ``i``'s integral, derivative filter and previous error (as new)."""
    pk.integral[i] = 0.0
    pk.deriv[i] = 0.0
    pk.e_prev[i] = 0.0
    pk.has_prev[i] = 0


@njit(cache=True, nogil=True)
def ct_reset(a: int, pk: CtPacked) -> None:
    """Clear arm ``a``'s integral and previous reference velocity (as new)."""
    for j in range(pk.integral.shape[1]):
        pk.integral[a, j] = 0.0
        pk.rd_prev[a, j] = 0.0
    pk.has_prev[a] = 0


@njit(cache=True, nogil=True, inline='always')
def _model(a: int, q: np.ndarray, qd: np.ndarray, pk: CtPacked) -> None:
    """Nominal ``M(q)`` into ``work[a, 16 n:]`` (row-major) and ``b(q, qd)`` into ``work[a, 0:n]``.

    The formulas of :class:`~.arm_model.ArmModel`: kinematics ``phi_i = sum_{k<=i} (yaw_k +
    s_k q_k)``, segments ``seg_i = R(phi_i) o_i``, joints ``p_i = p_1 + sum_{k<i} seg_k``,
    centres ``c_i = p_i + R(phi_i) com_i``; ``M = sum_i m_i J_i^T J_i + rot`` with
    ``J_i[:, k] = s_k perp(c_i - p_k)`` (``k <= i``); ``b`` = RNEA at ``qdd = 0``.
    """
    n = q.shape[0]
    w = pk.work
    # Scratch vectors (length n each): 0 b, 1 phi, 2 sx, 3 sy, 4 px, 5 py, 6 rx, 7 ry,
    # 8 omega^2, 9 fx, 10 fy, 11 terms.
    ob, ophi, osx, osy, opx, opy, orx, ory = 0, n, 2 * n, 3 * n, 4 * n, 5 * n, 6 * n, 7 * n
    ow2, ofx, ofy, oterm = 8 * n, 9 * n, 10 * n, 11 * n
    om = CT_WORK_PER_JOINT * n
    acc = 0.0
    for i in range(n):
        acc += pk.yaw[i] + pk.axes[i] * q[i]
        w[a, ophi + i] = acc
    for i in range(n):
        c = math.cos(w[a, ophi + i])
        s = math.sin(w[a, ophi + i])
        ox = pk.offsets[i, 0]
        oy = pk.offsets[i, 1]
        w[a, osx + i] = c * ox - s * oy
        w[a, osy + i] = s * ox + c * oy
        cx = pk.com[i, 0]
        cy = pk.com[i, 1]
        w[a, orx + i] = c * cx - s * cy
        w[a, ory + i] = s * cx + c * cy
    sx_acc = 0.0
    sy_acc = 0.0
    for i in range(n):
        w[a, opx + i] = pk.base[0] + sx_acc
        w[a, opy + i] = pk.base[1] + sy_acc
        sx_acc += w[a, osx + i]
        sy_acc += w[a, osy + i]
    # Mass matrix: sum_i Jx[i, r] (m_i Jx[i, c]) + sum_i Jy[i, r] (m_i Jy[i, c]) + rot.
    for r in range(n):
        for c in range(n):
            sxx = 0.0
            syy = 0.0
            for i in range(max(r, c), n):
                ccx = w[a, opx + i] + w[a, orx + i]
                ccy = w[a, opy + i] + w[a, ory + i]
                jx_r = -(ccy - w[a, opy + r]) * pk.axes[r]
                jx_c = -(ccy - w[a, opy + c]) * pk.axes[c]
                jy_r = (ccx - w[a, opx + r]) * pk.axes[r]
                jy_c = (ccx - w[a, opx + c]) * pk.axes[c]
                m = pk.masses[i]
                sxx += jx_r * (m * jx_c)
                syy += jy_r * (m * jy_c)
            w[a, om + r * n + c] = sxx + syy + pk.rot[r, c]
    # Bias: RNEA at qdd = 0, gravity as an upward base acceleration (0, g).
    om_acc = 0.0
    for i in range(n):
        om_acc += pk.axes[i] * qd[i]
        w[a, ow2 + i] = om_acc * om_acc
    tx_acc = 0.0
    ty_acc = 0.0
    for i in range(n):
        w2 = w[a, ow2 + i]
        ax = tx_acc - w2 * w[a, orx + i]
        ay = pk.g + ty_acc - w2 * w[a, ory + i]
        w[a, ofx + i] = pk.masses[i] * ax
        w[a, ofy + i] = pk.masses[i] * ay
        tx_acc += -w2 * w[a, osx + i]
        ty_acc += -w2 * w[a, osy + i]
    gx = 0.0
    gy = 0.0
    for i in range(n - 1, -1, -1):
        fx = w[a, ofx + i]
        fy = w[a, ofy + i]
        w[a, oterm + i] = (
            0.0
            + (w[a, orx + i] * fy - w[a, ory + i] * fx)
            + (w[a, osx + i] * gy - w[a, osy + i] * gx)
        )
        gx += fx
        gy += fy
    t_acc = 0.0
    for i in range(n - 1, -1, -1):
        t_acc += w[a, oterm + i]
        w[a, ob + i] = pk.axes[i] * t_acc


@njit(cache=True, nogil=True, inline='always')
def _output(a: int, iv: int, vf: int, dst: int, pk: CtPacked) -> None:
    """``work[dst + j] = v_free_j + sum_c M[j, c] (ki_c I_c)`` with ``I`` at ``work[iv:]``."""
    n = pk.kp.shape[1]
    w = pk.work
    om = CT_WORK_PER_JOINT * n
    for j in range(n):
        acc = 0.0
        for c in range(n):
            acc += w[a, om + j * n + c] * (pk.ki[a, c] * w[a, iv + c])
        w[a, dst + j] = w[a, vf + j] + acc


@njit(cache=True, nogil=True, inline='always')
def _solve_in_place(a: int, rhs: int, pk: CtPacked) -> None:
    """Replace ``work[a, rhs:rhs+n]`` by ``M^-1`` of it (Gaussian elimination, partial pivots).

    ``M`` (symmetric positive definite) is copied to the second n x n block of ``work``.
    """
    n = pk.kp.shape[1]
    w = pk.work
    om = CT_WORK_PER_JOINT * n
    oa = om + n * n
    for k in range(n * n):
        w[a, oa + k] = w[a, om + k]
    for col in range(n):
        piv = col
        big = abs(w[a, oa + col * n + col])
        for r in range(col + 1, n):
            v = abs(w[a, oa + r * n + col])
            if v > big:
                big = v
                piv = r
        if piv != col:
            for c in range(n):
                t = w[a, oa + col * n + c]
                w[a, oa + col * n + c] = w[a, oa + piv * n + c]
                w[a, oa + piv * n + c] = t
            t = w[a, rhs + col]
            w[a, rhs + col] = w[a, rhs + piv]
            w[a, rhs + piv] = t
        d = w[a, oa + col * n + col]
        for r in range(col + 1, n):
            f = w[a, oa + r * n + col] / d
            for c in range(col, n):
                w[a, oa + r * n + c] -= f * w[a, oa + col * n + c]
            w[a, rhs + r] -= f * w[a, rhs + col]
    for r in range(n - 1, -1, -1):
        s = w[a, rhs + r]
        for c in range(r + 1, n):
            s -= w[a, oa + r * n + c] * w[a, rhs + c]
        w[a, rhs + r] = s / w[a, oa + r * n + r]


@njit(cache=True, nogil=True)
def ct_step(
    a: int, r: np.ndarray, rd: np.ndarray, q: np.ndarray, qd: np.ndarray, pk: CtPacked
) -> None:
    """One sample of computed-torque arm ``a``: advance its state, write ``pk.out[:, a, :]``.

    ``e = r - q``, ``ed = rd - qd``, ``rdd = (rd - rd_prev) / h`` (0 on the first step or for
    ``rdd_zero``), ``a = rdd + kp e + kd ed``, ``v = M(q) (a + ki I) + b(q, qd)`` with the
    anti-windup update of ``I`` (in acceleration space, see :mod:`.computed_torque`),
    ``tau = clip(v, u_min, u_max)`` in ``out[CT_OUT_U, a]`` (N·m). All inputs (n,), finite
    (not checked): ``r`` (rad), ``rd`` (rad/s), measured ``q`` (rad) and ``qd`` (rad/s).
    """
    n = q.shape[0]
    h = pk.h
    w = pk.work
    out = pk.out
    _model(a, q, qd, pk)
    om = CT_WORK_PER_JOINT * n
    # Scratch vectors after the model's: 12 v_free, 13 I (held), 14 candidate, 15 output.
    ovf, oi, ocand, ov = 12 * n, 13 * n, 14 * n, 15 * n
    first = pk.has_prev[a] == 0
    for j in range(n):
        if pk.rdd_zero or first:
            rdd = 0.0
        else:
            rdd = (rd[j] - pk.rd_prev[a, j]) / h
        out[CT_OUT_RDD, a, j] = rdd
        e = r[j] - q[j]
        out[CT_OUT_E, a, j] = e
        out[CT_OUT_ED, a, j] = rd[j] - qd[j]
    for j in range(n):
        acc = 0.0
        for c in range(n):
            a_free = (
                out[CT_OUT_RDD, a, c]
                + pk.kp[a, c] * out[CT_OUT_E, a, c]
                + pk.kd[a, c] * out[CT_OUT_ED, a, c]
            )
            acc += w[a, om + j * n + c] * a_free
        w[a, ovf + j] = acc + w[a, j]  # + b
    for j in range(n):
        ki = pk.ki[a, j]
        w[a, oi + j] = pk.integral[a, j]
        w[a, ocand + j] = pk.integral[a, j] + out[CT_OUT_E, a, j] * h if ki > 0.0 else 0.0
    aw = pk.aw
    if aw == AW_BACK_CALCULATION:
        _output(a, ocand, ovf, ov, pk)
        for j in range(n):
            out[CT_OUT_V, a, j] = w[a, ov + j]
            u = _clip(w[a, ov + j], pk.u_min[j], pk.u_max[j])
            out[CT_OUT_U, a, j] = u
            w[a, oi + j] = u - w[a, ov + j]  # the excess, solved through M below
        _solve_in_place(a, oi, pk)
        for j in range(n):
            ki = pk.ki[a, j]
            active = ki > 0.0
            ki_safe = ki if active else 1.0
            corr = h * w[a, oi + j] / (ki_safe * pk.tt[j]) if active else 0.0
            pk.integral[a, j] = w[a, ocand + j] + corr
    else:
        if aw == AW_CONDITIONAL:
            _output(a, oi, ovf, ov, pk)  # output with the held integral
            for j in range(n):
                e = out[CT_OUT_E, a, j]
                vp = w[a, ov + j]
                hold = pk.ki[a, j] > 0.0 and (
                    (vp >= pk.u_max[j] and e > 0.0) or (vp <= pk.u_min[j] and e < 0.0)
                )
                if not hold:
                    w[a, oi + j] = w[a, ocand + j]
        elif aw == AW_CLAMP:
            for j in range(n):
                ki = pk.ki[a, j]
                if ki > 0.0:
                    w[a, oi + j] = _clip(w[a, ocand + j], pk.i_min[j] / ki, pk.i_max[j] / ki)
                else:
                    w[a, oi + j] = 0.0
        else:
            for j in range(n):
                w[a, oi + j] = w[a, ocand + j]
        _output(a, oi, ovf, ov, pk)
        for j in range(n):
            out[CT_OUT_V, a, j] = w[a, ov + j]
            out[CT_OUT_U, a, j] = _clip(w[a, ov + j], pk.u_min[j], pk.u_max[j])
            pk.integral[a, j] = w[a, oi + j]
    for j in range(n):
        out[CT_OUT_INTEGRAL, a, j] = pk.integral[a, j]
        pk.rd_prev[a, j] = rd[j]
    pk.has_prev[a] = 1
