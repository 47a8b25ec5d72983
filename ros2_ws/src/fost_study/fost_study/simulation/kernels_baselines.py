"""Fused numba episode loops of the offline simulator for the baselines (PID, computed torque).

The closed-loop step of :mod:`.kernels` with the controller step replaced by
:func:`fost_controller.core.kernels_baselines.pid_step` (one SISO loop per joint, on the measured
position ``y``) or :func:`~fost_controller.core.kernels_baselines.ct_step` (all joints of one
arm, on ``y``, the plant's true velocity ``thetadot`` -- the disturbance and noise nodes change
positions only --, the reference ``r`` and its velocity ``rd``). Log rows as in
:mod:`.kernels`; the controller rows hold ``e`` (rad), ``de`` (PID: the filtered derivative,
computed torque: ``rd - thetadot``, rad/s) and ``integral`` (the error integral ``I``, rad·s),
the fuzzy-only rows ``E``, ``DE``, ``U``, ``alpha`` are NaN.
"""

from __future__ import annotations

import math

import numpy as np
from fost_controller.core.jit import njit
from fost_controller.core.kernels_baselines import (
    CT_OUT_E,
    CT_OUT_ED,
    CT_OUT_INTEGRAL,
    CT_OUT_U,
    PID_OUT_D,
    PID_OUT_E,
    PID_OUT_INTEGRAL,
    CtPacked,
    PidPacked,
    ct_reset,
    ct_step,
    pid_reset,
    pid_step,
)

from .kernels import (
    LOG_CTRL0,
    STOP_EVERY,
    BatchState,
    EpisodeState,
    PlantArgs,
    advance_plant,
    apply_torque,
    over_bound,
)
from .signals import Signals

__all__ = ['ct_batch', 'ct_episode', 'pid_batch', 'pid_episode']

# Offsets of the controller rows e, de, integral in the log (rows E, DE, U, alpha are NaN).
_LOG_E = LOG_CTRL0
_LOG_DE = LOG_CTRL0 + 1
_LOG_INTEGRAL = LOG_CTRL0 + 6


@njit(cache=True, nogil=True, inline='always')
def _log_plant(log: np.ndarray, k: int, j: int, th: float, thd: float, y: float, u: float,
               ta: float) -> None:
    """Write the plant rows of step ``k``, joint ``j`` and NaN to the fuzzy-only rows."""
    log[0, k, j] = th
    log[1, k, j] = thd
    log[2, k, j] = y
    log[3, k, j] = u
    log[4, k, j] = ta
    for m in range(2, 6):
        log[LOG_CTRL0 + m, k, j] = np.nan


@njit(cache=True, nogil=True)
def pid_episode(
    i0: int, sig: Signals, plant: PlantArgs, pk: PidPacked, st: EpisodeState, record: bool,
    stop: float = math.inf,
) -> int:
    """Run one episode driven by PID loops ``i0 .. i0+2`` of ``pk``; return the steps done.

    As :func:`~.kernels.fuzzy_episode` (same :class:`EpisodeState` contract), with
    :func:`pid_step` on ``(r_k, y_k)`` per joint. Allocates nothing.
    """
    R = sig.r
    OD = sig.od
    NZ = sig.noise
    x = st.x
    tau = st.tau
    acc = st.acc
    log = st.log
    limit = plant.limit
    iae_output = plant.iae_output
    out = pk.out
    n = R.shape[0]
    for k in range(n):
        for j in range(3):
            th = x[j]
            yp = th + OD[k, j]  # step 3
            y = yp + NZ[k, j]  # step 4
            u = pid_step(i0 + j, R[k, j], y, pk)  # step 5
            u = apply_torque(k, j, u, sig, limit, th, tau, acc, iae_output, plant.delay)
            if record:
                _log_plant(log, k, j, th, x[3 + j], y, u, tau[j])
                log[_LOG_E, k, j] = out[PID_OUT_E, i0 + j]
                log[_LOG_DE, k, j] = out[PID_OUT_D, i0 + j]
                log[_LOG_INTEGRAL, k, j] = out[PID_OUT_INTEGRAL, i0 + j]
        if (k & (STOP_EVERY - 1)) == STOP_EVERY - 1 and over_bound(acc, plant.h, stop):
            return -(k + 1)
        if not advance_plant(plant, st):  # step 7
            return k
    return n


@njit(cache=True, nogil=True)
def ct_episode(
    a: int,
    sig: Signals,
    plant: PlantArgs,
    pk: CtPacked,
    ym: np.ndarray,
    st: EpisodeState,
    record: bool,
    stop: float = math.inf,
) -> int:
    """Run one episode driven by computed-torque arm ``a`` of ``pk``; return the steps done.

    As :func:`~.kernels.fuzzy_episode`, with :func:`ct_step` on ``(r_k, rd_k, y_k,
    thetadot_k)``; ``ym`` (3,) is scratch for the measured position ``y_k``. Allocates
    nothing.
    """
    R = sig.r
    RD = sig.rd
    OD = sig.od
    NZ = sig.noise
    x = st.x
    tau = st.tau
    acc = st.acc
    log = st.log
    limit = plant.limit
    iae_output = plant.iae_output
    out = pk.out
    n = R.shape[0]
    qd = x[3:6]
    for k in range(n):
        for j in range(3):
            ym[j] = (x[j] + OD[k, j]) + NZ[k, j]  # steps 3, 4
        ct_step(a, R[k], RD[k], ym, qd, pk)  # step 5
        for j in range(3):
            th = x[j]
            u = apply_torque(k, j, out[CT_OUT_U, a, j], sig, limit, th, tau, acc, iae_output,
                             plant.delay)
            if record:
                _log_plant(log, k, j, th, x[3 + j], ym[j], u, tau[j])
                log[_LOG_E, k, j] = out[CT_OUT_E, a, j]
                log[_LOG_DE, k, j] = out[CT_OUT_ED, a, j]
                log[_LOG_INTEGRAL, k, j] = out[CT_OUT_INTEGRAL, a, j]
        if (k & (STOP_EVERY - 1)) == STOP_EVERY - 1 and over_bound(acc, plant.h, stop):
            return -(k + 1)
        if not advance_plant(plant, st):  # step 7
            return k
    return n


@njit(cache=True, nogil=True, inline='always')
def _start(p: int, X0: np.ndarray, bst: BatchState) -> EpisodeState:
    """Reset candidate ``p``'s plant rows to ``X0`` and its sums to 0; return its state."""
    for m in range(6):
        bst.XS[p, m] = X0[m]
    for m in range(bst.ACC.shape[1]):
        bst.ACC[p, m] = 0.0
    return EpisodeState(bst.XS[p], bst.XN[p], bst.TAU[p], bst.ACC[p], bst.log)


@njit(cache=True, nogil=True)
def pid_batch(
    p0: int, p1: int, X0: np.ndarray, sig: Signals, plant: PlantArgs, pk: PidPacked,
    bst: BatchState,
) -> None:
    """Episodes of candidates ``p0 .. p1-1`` (PID loops ``3p .. 3p+2``, gains already packed).

    Each candidate's loops are reset (:func:`pid_reset`) and its plant starts at ``X0``;
    ``bst.steps[p]`` receives the completed step count. Threads may split ``p``.
    """
    for p in range(p0, p1):
        for j in range(3):
            pid_reset(3 * p + j, pk)
        st = _start(p, X0, bst)
        bst.steps[p] = pid_episode(3 * p, sig, plant, pk, st, False, bst.stop[p])


@njit(cache=True, nogil=True)
def ct_batch(
    p0: int, p1: int, X0: np.ndarray, sig: Signals, plant: PlantArgs, pk: CtPacked,
    YM: np.ndarray, bst: BatchState,
) -> None:
    """Episodes of candidates ``p0 .. p1-1`` (computed-torque arm ``p``, gains packed).

    Each candidate's controller is reset (:func:`ct_reset`) and its plant starts at ``X0``;
    ``YM`` (P, 3) is scratch; ``bst.steps[p]`` receives the completed step count. Threads may
    split ``p``.
    """
    for p in range(p0, p1):
        ct_reset(p, pk)
        st = _start(p, X0, bst)
        bst.steps[p] = ct_episode(p, sig, plant, pk, YM[p], st, False, bst.stop[p])
