"""Numba kernels for the three-link manipulator plant (Section 3, eqs. 1-19).

Numba is an accelerator, not a requirement: when it cannot be imported, :func:`njit` returns
the decorated function unchanged and every kernel below runs as plain Python with the same
results. The kernels are scalar loops that allocate nothing, so that a fused ``@njit`` episode
loop elsewhere can call them directly.

Parameters are passed as a float64 array ``prm = [m1, m2, m3, l1, l2, l3, g]``
(kg, m, m/s^2), see :meth:`arm_sim.dynamics.ArmParams.as_array`. The state is
``x = [theta1, theta2, theta3, dtheta1, dtheta2, dtheta3]`` (rad, rad/s), with relative joint
angles measured from the horizontal; torques are in N·m.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

try:
    from numba import njit as _numba_njit

    HAVE_NUMBA = True
except ImportError:  # pragma: no cover - exercised only where numba is absent
    _numba_njit = None
    HAVE_NUMBA = False

__all__ = ['HAVE_NUMBA', 'accel', 'first_order_lag', 'njit', 'rk4_step', 'rk4_step_batch']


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


@njit(cache=True, nogil=True)
def _accel3(
    q0: float, q1: float, q2: float,
    qd0: float, qd1: float, qd2: float,
    t0: float, t1: float, t2: float,
    prm: np.ndarray,
) -> tuple[float, float, float]:
    """Joint accelerations (rad/s^2) from eq. 1, returned as a tuple (no allocation).

    Solves ``D(q) qdd = tau - P - R - g`` with D (eqs. 2-10) symmetric positive definite, by a
    written-out 3x3 Cholesky factorisation ``D = L L^T``. ``q0`` (theta1) enters only the
    gravity terms (eqs. 17-19).
    """
    m1 = prm[0]
    m2 = prm[1]
    m3 = prm[2]
    l1 = prm[3]
    l2 = prm[4]
    l3 = prm[5]
    g = prm[6]

    c2 = math.cos(q1)
    s2 = math.sin(q1)
    c3 = math.cos(q2)
    s3 = math.sin(q2)
    c23 = math.cos(q1 + q2)
    s23 = math.sin(q1 + q2)
    c1 = math.cos(q0)
    c12 = math.cos(q0 + q1)
    c123 = math.cos(q0 + q1 + q2)

    m23 = m2 + m3
    # Common products.
    a12 = m23 * l1 * l2  # (m2 + m3) l1 l2
    a13 = m3 * l1 * l3  # m3 l1 l3
    a23 = m3 * l2 * l3  # m3 l2 l3
    i3 = m3 * l3 * l3
    i23 = m23 * l2 * l2 + i3

    # Mass matrix, lower triangle (eqs. 2, 5, 6, 8, 9, 10; D12 = D21, D13 = D31, D23 = D32).
    d11 = (m1 + m23) * l1 * l1 + i23 + 2.0 * a13 * c23 + 2.0 * a12 * c2 + 2.0 * a23 * c3
    d21 = i23 + a13 * c23 + a12 * c2 + 2.0 * a23 * c3
    d22 = i23 + 2.0 * a23 * c3
    d31 = i3 + a13 * c23 + a23 * c3
    d32 = i3 + a23 * c3
    d33 = i3

    # Centrifugal (eqs. 11-13) and Coriolis (eqs. 14-16) terms.
    b2 = a13 * s23 + a12 * s2  # l1 (m3 l3 s23 + (m2 + m3) l2 s2)
    b3 = a13 * s23 + a23 * s3  # m3 l3 (l1 s23 + l2 s3)
    b33 = a23 * s3  # m3 l2 l3 s3
    w11 = qd0 * qd0
    w22 = qd1 * qd1
    w33 = qd2 * qd2
    p1 = -b2 * w22 - b3 * w33
    p2 = b2 * w11 - b33 * w33
    p3 = b3 * w11 + b33 * w22
    r1 = -2.0 * b2 * qd0 * qd1 - 2.0 * b3 * qd1 * qd2 - 2.0 * b3 * qd0 * qd2
    r2 = -2.0 * b33 * qd0 * qd2 - 2.0 * b33 * qd2 * qd1
    r3 = 2.0 * b33 * qd0 * qd1

    # Gravity terms (eqs. 17-19).
    gg3 = m3 * g * l3 * c123
    gg2 = m23 * g * l2 * c12 + gg3
    gg1 = (m1 + m23) * g * l1 * c1 + gg2

    f1 = t0 - p1 - r1 - gg1
    f2 = t1 - p2 - r2 - gg2
    f3 = t2 - p3 - r3 - gg3

    # Cholesky D = L L^T.
    l11 = math.sqrt(d11)
    l21 = d21 / l11
    l31 = d31 / l11
    l22 = math.sqrt(d22 - l21 * l21)
    l32 = (d32 - l31 * l21) / l22
    l33 = math.sqrt(d33 - l31 * l31 - l32 * l32)
    # Forward substitution L y = f.
    y1 = f1 / l11
    y2 = (f2 - l21 * y1) / l22
    y3 = (f3 - l31 * y1 - l32 * y2) / l33
    # Back substitution L^T a = y.
    a3 = y3 / l33
    a2 = (y2 - l32 * a3) / l22
    a1 = (y1 - l21 * a2 - l31 * a3) / l11
    return a1, a2, a3


@njit(cache=True, nogil=True)
def accel(
    q0: float, q1: float, q2: float,
    qd0: float, qd1: float, qd2: float,
    t0: float, t1: float, t2: float,
    prm: np.ndarray, out3: np.ndarray,
) -> None:
    """Forward dynamics of eq. 1: write ``qdd = D(q)^-1 (tau - P - R - g)`` into ``out3``.

    Parameters
    ----------
    q0, q1, q2 : float
        Relative joint angles theta1..theta3 (rad, from the horizontal).
    qd0, qd1, qd2 : float
        Joint velocities (rad/s).
    t0, t1, t2 : float
        Joint torques (N·m).
    prm : ndarray, shape (7,)
        ``[m1, m2, m3, l1, l2, l3, g]``.
    out3 : ndarray, shape (3,)
        Output: joint accelerations (rad/s^2).

    """
    a1, a2, a3 = _accel3(q0, q1, q2, qd0, qd1, qd2, t0, t1, t2, prm)
    out3[0] = a1
    out3[1] = a2
    out3[2] = a3


@njit(cache=True, nogil=True)
def _rk4(
    x0: float, x1: float, x2: float, x3: float, x4: float, x5: float,
    t0: float, t1: float, t2: float, h: float, prm: np.ndarray,
) -> tuple[float, float, float, float, float, float]:
    """One classic RK4 step of ``xdot = [qd, qdd(q, qd, tau)]`` with tau held; scalar tuple."""
    hh = 0.5 * h
    # Stage 1.
    k1a, k1b, k1c = _accel3(x0, x1, x2, x3, x4, x5, t0, t1, t2, prm)
    # Stage 2.
    v0 = x3 + hh * k1a
    v1 = x4 + hh * k1b
    v2 = x5 + hh * k1c
    k2a, k2b, k2c = _accel3(
        x0 + hh * x3, x1 + hh * x4, x2 + hh * x5, v0, v1, v2, t0, t1, t2, prm
    )
    # Stage 3.
    u0 = x3 + hh * k2a
    u1 = x4 + hh * k2b
    u2 = x5 + hh * k2c
    k3a, k3b, k3c = _accel3(
        x0 + hh * v0, x1 + hh * v1, x2 + hh * v2, u0, u1, u2, t0, t1, t2, prm
    )
    # Stage 4.
    w0 = x3 + h * k3a
    w1 = x4 + h * k3b
    w2 = x5 + h * k3c
    k4a, k4b, k4c = _accel3(
        x0 + h * u0, x1 + h * u1, x2 + h * u2, w0, w1, w2, t0, t1, t2, prm
    )
    h6 = h / 6.0
    # Position stages: k1 = x[3:], k2 = v, k3 = u, k4 = w.
    y0 = x0 + h6 * (x3 + 2.0 * v0 + 2.0 * u0 + w0)
    y1 = x1 + h6 * (x4 + 2.0 * v1 + 2.0 * u1 + w1)
    y2 = x2 + h6 * (x5 + 2.0 * v2 + 2.0 * u2 + w2)
    y3 = x3 + h6 * (k1a + 2.0 * k2a + 2.0 * k3a + k4a)
    y4 = x4 + h6 * (k1b + 2.0 * k2b + 2.0 * k3b + k4b)
    y5 = x5 + h6 * (k1c + 2.0 * k2c + 2.0 * k3c + k4c)
    return y0, y1, y2, y3, y4, y5


@njit(cache=True, nogil=True)
def rk4_step(x: np.ndarray, tau: np.ndarray, h: float, prm: np.ndarray, out: np.ndarray) -> None:
    """Advance the state by one classic RK4 step of length ``h`` (s), torque held over the step.

    Parameters
    ----------
    x : ndarray, shape (6,)
        ``[theta1, theta2, theta3, dtheta1, dtheta2, dtheta3]`` (rad, rad/s).
    tau : ndarray, shape (3,)
        Joint torques (N·m), constant over the step (zero-order hold).
    h : float
        Step length (s).
    prm : ndarray, shape (7,)
        ``[m1, m2, m3, l1, l2, l3, g]``.
    out : ndarray, shape (6,)
        Output: the state at ``t + h``. May be the same array as ``x``.

    """
    y0, y1, y2, y3, y4, y5 = _rk4(
        x[0], x[1], x[2], x[3], x[4], x[5], tau[0], tau[1], tau[2], h, prm
    )
    out[0] = y0
    out[1] = y1
    out[2] = y2
    out[3] = y3
    out[4] = y4
    out[5] = y5


@njit(cache=True, nogil=True)
def rk4_step_batch(
    X: np.ndarray, TAU: np.ndarray, h: float, prm: np.ndarray, OUT: np.ndarray
) -> None:
    """:func:`rk4_step` for ``P`` independent arms sharing ``prm`` and ``h``.

    Parameters
    ----------
    X : ndarray, shape (P, 6)
        States (rad, rad/s).
    TAU : ndarray, shape (P, 3)
        Torques (N·m).
    h : float
        Step length (s).
    prm : ndarray, shape (7,)
        ``[m1, m2, m3, l1, l2, l3, g]``.
    OUT : ndarray, shape (P, 6)
        Output states at ``t + h``. May be the same array as ``X``.

    """
    for i in range(X.shape[0]):
        y0, y1, y2, y3, y4, y5 = _rk4(
            X[i, 0], X[i, 1], X[i, 2], X[i, 3], X[i, 4], X[i, 5],
            TAU[i, 0], TAU[i, 1], TAU[i, 2], h, prm,
        )
        OUT[i, 0] = y0
        OUT[i, 1] = y1
        OUT[i, 2] = y2
        OUT[i, 3] = y3
        OUT[i, 4] = y4
        OUT[i, 5] = y5


@njit(cache=True, nogil=True)
def first_order_lag(p: np.ndarray, a: float, b: float, out: np.ndarray) -> None:
    """Discrete first-order lag ``out[0] = 0``, ``out[k+1] = a out[k] + b p[k]``.

    With ``a = exp(-h / tau)`` and ``b = 1 - a`` this is the exact zero-order-hold discretisation
    of ``1 / (tau s + 1)`` used for the output disturbance (eq. 49).

    Parameters
    ----------
    p : ndarray, shape (n,)
        Input samples.
    a, b : float
        Filter coefficients.
    out : ndarray, shape (n,)
        Output samples (may not alias ``p``).

    """
    x = 0.0
    for k in range(p.shape[0]):
        out[k] = x
        x = a * x + b * p[k]
