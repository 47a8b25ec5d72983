"""Fused numba episode loops of the offline simulator (fuzzy controllers).

One closed-loop step ``k`` per ``docs/design.md`` (see :mod:`fost_study.simulator`), fused into
one ``@njit(cache=True, nogil=True)`` loop over ``k`` that calls :func:`arm_sim._jit.rk4_step`
and :func:`fost_controller.core.kernels_controller.controller_step` on
preallocated arrays (nothing is allocated per step). Arguments are grouped in NamedTuples of
arrays (numba passes them as structs): :class:`~.signals.Signals` (the exogenous signals),
:class:`PlantArgs` (step, limits, plant parameters), the controller's
:class:`~fost_controller.core.controllers.Packed` state, :class:`EpisodeState` (plant state,
sums and log of one episode) and :class:`BatchState` (the same per candidate of a population).

Divergence (a non-finite state or some ``|thetadot_i| > vmax`` after a step) ends an episode;
the kernels return the number of completed steps.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from typing import Any, NamedTuple

import numpy as np
from arm_sim._jit import rk4_step
from fost_controller.core.controllers import Packed
from fost_controller.core.jit import njit
from fost_controller.core.kernels_controller import controller_step, set_loop_gains
from fost_controller.core.metrics import W1, W2
from numpy.typing import NDArray

from .signals import Signals

__all__ = [
    'LOG_CTRL0',
    'LOG_TAU',
    'LOG_THETA',
    'LOG_THETADOT',
    'LOG_U',
    'LOG_Y',
    'N_LOG',
    'BatchState',
    'EpisodeState',
    'PlantArgs',
    'acc_size',
    'advance_plant',
    'fuzzy_batch',
    'fuzzy_episode',
    'over_bound',
    'run_split',
]

# Rows of the (12, N, 3) log array of the kernels.
LOG_THETA, LOG_THETADOT, LOG_Y, LOG_U, LOG_TAU = 0, 1, 2, 3, 4
#: Rows 5..11: e, de, E, DE, U, alpha, integral (= controller ``out`` rows 0..6).
LOG_CTRL0 = 5
N_LOG = 12


class PlantArgs(NamedTuple):
    """Plant side of an episode: step, saturation, divergence threshold, parameters."""

    #: Step (s) of the plant, the controller and the signals.
    h: float
    #: Torque saturation (N·m) of the controller output and the plant input.
    limit: float
    #: Divergence threshold on ``|thetadot_i|`` (rad/s).
    vmax: float
    #: ``[m1, m2, m3, l1, l2, l3, g]`` of the true plant (``ArmParams.as_array``).
    prm: NDArray[np.float64]
    #: IAE on the plant output ``theta + od`` (``output_metric = 'plant_output'``), else on
    #: the true position ``theta``.
    iae_output: bool = False
    #: Loop delay ``d`` (steps): the plant applies at step ``k`` the torque that reached its
    #: input at step ``k - d`` (zero for ``k < d``); kept in ``acc[9:9 + 3 d]``.
    delay: int = 0


class EpisodeState(NamedTuple):
    """Mutable arrays of one episode.

    ``x`` (6,) holds the initial state on entry and the last valid state on exit; ``xn`` (6,)
    (the diverged state after a divergence) and ``tau`` (3,) are scratch. ``acc``
    (:func:`acc_size` of the delay, zero on entry) receives the raw sums ``sum |r - theta|``
    [0:3], ``sum |tau_k - tau_k-1|`` [3:6] and the last applied torque [6:9]
    (``tau_-1 = 0``); with a loop delay ``d`` the torques still on their way are
    ``acc[9 + 3 (k mod d) + j]``. ``log`` (:data:`N_LOG`, N, 3) receives the
    signals of step ``k`` at ``log[:, k, :]`` when recording (else any shape).
    """

    x: NDArray[np.float64]
    xn: NDArray[np.float64]
    tau: NDArray[np.float64]
    acc: NDArray[np.float64]
    log: NDArray[np.float64]


class BatchState(NamedTuple):
    """Per-candidate rows of a population (candidate ``p`` at row ``p``).

    ``XS``, ``XN`` (P, 6), ``TAU`` (P, 3), ``ACC`` (P, :func:`acc_size`) as in
    :class:`EpisodeState`, ``log`` (unused by the batch), ``steps`` (P,) int64: completed
    steps (output; ``-(k + 1)`` when the episode was stopped early after step ``k``),
    ``stop`` (P,): each candidate's early-stopping bound (:func:`over_bound`; ``inf``: none).
    """

    XS: NDArray[np.float64]
    XN: NDArray[np.float64]
    TAU: NDArray[np.float64]
    ACC: NDArray[np.float64]
    log: NDArray[np.float64]
    steps: NDArray[np.int64]
    stop: NDArray[np.float64]


def acc_size(delay: int) -> int:
    """Length of an episode's ``acc`` row for a loop delay of ``delay`` steps."""
    return 9 + 3 * int(delay)


@njit(cache=True, nogil=True, inline='always')
def apply_torque(k: int, j: int, u: float, sig: Signals, limit: float, th: float,
                 tau: np.ndarray, acc: np.ndarray, iae_output: bool, delay: int) -> float:
    """Apply steps 5-7 to joint ``j``'s command: clip ``u``, add ``d``, clip; add the metrics.

    Returns the clipped command ``u``; writes the applied torque to ``tau[j]`` (with a loop
    ``delay`` of ``d`` steps the torque that reached the plant's input at step ``k - d``, zero
    before) and adds ``|r - theta|`` (``iae_output``: ``|r - (theta + od)|``) and
    ``|tau_k - tau_k-1|`` of the applied torque to ``acc``.
    """
    if u < -limit:
        u = -limit
    elif u > limit:
        u = limit
    c = u + sig.d[k, j]  # step 6
    ta = c
    if ta < -limit:
        ta = -limit
    elif ta > limit:
        ta = limit
    if delay > 0:  # the ring acc[9:9 + 3 d] holds the torques of steps k-d .. k-1
        slot = 9 + 3 * (k % delay) + j
        late = acc[slot]
        acc[slot] = ta
        ta = late
    tau[j] = ta
    pm = th + sig.od[k, j] if iae_output else th
    acc[j] += abs(sig.r[k, j] - pm)
    acc[3 + j] += abs(ta - acc[6 + j])
    acc[6 + j] = ta
    return u


#: Relative margin of :func:`over_bound`: far above the rounding by which two evaluation
#: orders of the same sums can differ, so a stopped episode's final OBF exceeds the bound.
STOP_MARGIN = 1e-12
#: Steps between two checks of the bound (a power of two).
STOP_EVERY = 16


@njit(cache=True, nogil=True, inline='always')
def over_bound(acc: np.ndarray, h: float, stop: float) -> bool:
    """Whether the running OBF of ``acc`` already exceeds ``stop (1 + STOP_MARGIN)``.

    ``OBF_k = W1 h sum_i sum_{m<=k} |e_i,m| + W2 h sum_i sum_{m<=k} |tau_i,m - tau_i,m-1|``
    only grows with ``k`` (sums of non-negative terms, in floating point too), so an episode
    whose running OBF exceeds a bound ends above it: a search that only asks "is it below the
    bound?" (differential evolution's one-to-one selection, the cuckoo search's replacement)
    gets the same answer without the rest of the episode.
    """
    iae = (h * acc[0] + h * acc[1]) + h * acc[2]
    iacco = (h * acc[3] + h * acc[4]) + h * acc[5]
    return W1 * iae + W2 * iacco > stop * (1.0 + STOP_MARGIN)


@njit(cache=True, nogil=True, inline='always')
def advance_plant(plant: PlantArgs, st: EpisodeState) -> bool:
    """Step 7: RK4 from ``st.x`` with ``st.tau`` into ``st.xn``; on success copy it to ``x``.

    Returns False (``x`` unchanged, ``xn`` the diverged state) if the new state is not finite
    or some ``|thetadot_i| > vmax``.
    """
    x = st.x
    xn = st.xn
    rk4_step(x, st.tau, plant.h, plant.prm, xn)
    ok = True
    for m in range(6):
        if not math.isfinite(xn[m]):
            ok = False
    for m in range(3, 6):
        if not abs(xn[m]) <= plant.vmax:
            ok = False
    if ok:
        for m in range(6):
            x[m] = xn[m]
    return ok


@njit(cache=True, nogil=True)
def fuzzy_episode(
    i0: int,
    sig: Signals,
    plant: PlantArgs,
    ctrl: Packed,
    out: np.ndarray,
    st: EpisodeState,
    record: bool,
    stop: float = math.inf,
) -> int:
    """Run one episode of the arm driven by fuzzy loops ``i0 .. i0+2``; return steps done.

    ``ctrl`` holds (at least) loops ``i0 .. i0+2``; ``out`` is its (8, N) output buffer. With
    ``record`` the signals of step ``k`` go to ``st.log[:, k, :]`` (rows theta, thetadot, y, u,
    tau, e, de, E, DE, U, alpha, integral). Returns ``N`` or, on divergence after step ``k``'s
    RK4, ``k``; ``-(k + 1)`` if the running OBF exceeded ``stop`` after step ``k``
    (:func:`over_bound`, checked every :data:`STOP_EVERY` steps). Allocates nothing.
    """
    # Unpacked once: reading NamedTuple fields at every call is measurably slower.
    (kind, gains, wd, wi, hd, hi, ebuf, ubuf, pos, work,
     fz_uin, fz_cin, fz_kin, fz_grd, fz_mf, fz_rul, fz_mid) = ctrl
    R = sig.r
    OD = sig.od
    NZ = sig.noise
    x = st.x
    tau = st.tau
    acc = st.acc
    log = st.log
    limit = plant.limit
    iae_output = plant.iae_output
    delay = plant.delay
    n = R.shape[0]
    for k in range(n):
        for j in range(3):
            th = x[j]
            yp = th + OD[k, j]  # step 3
            y = yp + NZ[k, j]  # step 4
            u = controller_step(  # step 5
                i0 + j, R[k, j], y, kind, gains, wd, wi, hd, hi, ebuf, ubuf, pos, work,
                fz_uin, fz_cin, fz_kin, fz_grd, fz_mf, fz_rul, fz_mid, out,
            )
            u = apply_torque(k, j, u, sig, limit, th, tau, acc, iae_output, delay)
            if record:
                log[0, k, j] = th
                log[1, k, j] = x[3 + j]
                log[2, k, j] = y
                log[3, k, j] = u
                log[4, k, j] = tau[j]
                for m in range(7):
                    log[5 + m, k, j] = out[m, i0 + j]
        if (k & (STOP_EVERY - 1)) == STOP_EVERY - 1 and over_bound(acc, plant.h, stop):
            return -(k + 1)
        if not advance_plant(plant, st):  # step 7
            return k
    return n


@njit(cache=True, nogil=True)
def fuzzy_batch(
    p0: int,
    p1: int,
    G: np.ndarray,
    X0: np.ndarray,
    ctrl_h: float,
    sig: Signals,
    plant: PlantArgs,
    ctrl: Packed,
    out: np.ndarray,
    bst: BatchState,
) -> None:
    """Episodes of candidates ``p0 .. p1-1`` (loops ``3p .. 3p+2`` of ``ctrl``), no logging.

    ``G`` (P, 3, 6) gains; their loops are (re)initialised with :func:`set_loop_gains` (the
    same call :class:`~fost_controller.core.controllers.FostController` makes) on zero
    history; ``X0`` (6,) is the initial state. ``bst.steps[p]`` receives the completed step
    count. Candidates touch disjoint rows, so threads may split ``p``.
    """
    kind = ctrl.kind
    for p in range(p0, p1):
        for j in range(3):
            i = 3 * p + j
            set_loop_gains(
                i, kind, ctrl_h, G[p, j, 0], G[p, j, 1], G[p, j, 2], G[p, j, 3], G[p, j, 4],
                G[p, j, 5], ctrl.gains, ctrl.wd, ctrl.wi, ctrl.hd, ctrl.hi,
            )
            for m in range(ctrl.ebuf.shape[1]):
                ctrl.ebuf[i, m] = 0.0
                ctrl.ubuf[i, m] = 0.0
            ctrl.pos[i] = 0
        for m in range(6):
            bst.XS[p, m] = X0[m]
        for m in range(bst.ACC.shape[1]):
            bst.ACC[p, m] = 0.0
        st = EpisodeState(bst.XS[p], bst.XN[p], bst.TAU[p], bst.ACC[p], bst.log)
        bst.steps[p] = fuzzy_episode(3 * p, sig, plant, ctrl, out, st, False, bst.stop[p])


def run_split(kernel: Callable[..., Any], P: int, n_threads: int, args: tuple) -> None:
    """Call ``kernel(p0, p1, *args)`` over ``0 .. P-1`` split into contiguous blocks.

    ``min(n_threads, P)`` blocks, one thread each (the kernels release the GIL); one block is
    run in the calling thread.
    """
    n_thr = min(int(n_threads), P)
    if n_thr == 1:
        kernel(0, P, *args)
        return
    edges = np.linspace(0, P, n_thr + 1).round().astype(int)
    with ThreadPoolExecutor(max_workers=n_thr) as pool:
        futures = [
            pool.submit(kernel, int(a), int(b), *args)
            for a, b in zip(edges[:-1], edges[1:], strict=True)
            if b > a
        ]
        for f in futures:
            f.result()
