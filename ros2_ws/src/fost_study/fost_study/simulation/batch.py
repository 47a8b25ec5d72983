"""A population of episodes of one case, metrics only: :func:`simulate_batch`.

The fused kernel of :mod:`.kernels` (baselines: :mod:`.baselines`) runs every candidate's
episode on one shared packed controller state (one row per loop or arm) without logging. The
kernels release the GIL, so ``n_threads > 1`` splits the population over threads; the results
do not depend on it.
"""

from __future__ import annotations

from functools import lru_cache
from numbers import Integral
from typing import Any

import numpy as np
from fost_controller.core.controllers import (
    ControllerConfig,
    ControllerType,
    FostController,
    JointGains,
    Packed,
    pack,
)
from fost_controller.core.kernel_layout import N_OUT
from numpy.typing import ArrayLike

from .baselines import baseline_batch
from .cases import StudyCase
from .config import SimulationConfig, case_signals, initial_state, plant_args, resolve_config
from .gains import check_gain_array
from .kernels import N_LOG, BatchState, acc_size, fuzzy_batch, run_split
from .results import BatchResult, batch_result

__all__ = ['check_n_threads', 'simulate_batch']


def check_n_threads(n_threads: object) -> int:
    """``n_threads`` as an int >= 1, else ValueError naming it."""
    if isinstance(n_threads, bool) or not isinstance(n_threads, Integral) or n_threads < 1:
        raise ValueError(f'n_threads = {n_threads!r} is out of range; valid range: integer >= 1')
    return int(n_threads)


@lru_cache(maxsize=16)
def _fuzzy_template(controller: ControllerConfig) -> tuple[Any, ...]:
    """Return the fuzzy tables ``fz_*`` of ``controller`` (from a packed 1-loop controller)."""
    pk = pack(FostController(controller, [JointGains(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)]))
    return tuple(pk[10:])


def simulate_batch(
    controller_type: ControllerType | str,
    gains: ArrayLike,
    case: StudyCase,
    config: SimulationConfig | None = None,
    *,
    n_threads: int = 1,
    stop_above: ArrayLike | None = None,
) -> BatchResult:
    """Episodes of ``case`` for a population of gain sets, metrics only (fused kernel).

    Parameters
    ----------
    controller_type : ControllerType or str
        Overrides the controller in ``config``: a registered name (a spec without a batch
        kernel runs its episodes one after the other in the Python loop of
        :mod:`.python_loop`; ``stop_above`` is then ignored).
    gains : array_like (P, 3, F)
        Per candidate and joint the controller's fields (``registry.get(name).fields``): fuzzy
        ``[kp, kd, kupd, kupi, mu, lam]`` (IOSTFPID ignores mu, lam), pid
        ``[kp, ki, kd, tf]``, computed_torque ``[kp, ki, kd]``.
    case : StudyCase
        Study case (signals, plant, duration).
    config : SimulationConfig, optional
        Default ``SimulationConfig()``; its controller type is replaced by ``controller_type``.
    n_threads : int
        Threads (>= 1) the population is split over (contiguous blocks); the kernel releases
        the GIL, so threads run in parallel. Results do not depend on ``n_threads``.
    stop_above : array_like (P,), optional
        Per candidate a bound: an episode whose running OBF exceeds it stops early
        (:func:`~.kernels.over_bound`; ``result.stopped``). Its OBF is then only known to be
        above the bound, so give bounds only to a search that asks just that.

    Returns
    -------
    BatchResult
        Per candidate equal to ``simulate(..., engine='kernel').metrics``; diverged candidates
        get ``diverged = True`` and ``inf`` IAE, IACCO and OBF.

    Raises
    ------
    ValueError
        Gains of the wrong shape, or a gain out of range (naming candidate, joint and field).

    """
    cfg = resolve_config(case, config, controller_type)
    n_threads = check_n_threads(n_threads)
    G = check_gain_array(gains, cfg.controller_type)
    stop = stop_bounds(stop_above, G.shape[0])
    if cfg.baseline is not None:
        return baseline_batch(G, case, cfg, n_threads, stop)
    P = G.shape[0]
    n_loops = 3 * P
    ctrl = cfg.controller
    mem = ctrl.memory
    kind = ctrl.kind_code
    fz = _fuzzy_template(ctrl)
    pk = Packed(
        kind,
        np.zeros((n_loops, 6)),  # gains
        np.zeros((n_loops, mem)),  # wd
        np.zeros((n_loops, mem)),  # wi
        np.zeros(n_loops),  # hd
        np.zeros(n_loops),  # hi
        np.zeros((n_loops, mem)),  # ebuf
        np.zeros((n_loops, mem)),  # ubuf
        np.zeros(n_loops, dtype=np.int64),  # pos
        np.zeros((n_loops, ctrl.work_columns)),  # work (+ GL tails if blocked)
        *fz,
    )
    out = np.zeros((N_OUT, n_loops))
    sig = case_signals(case, cfg)
    x0 = initial_state(cfg, case)
    bst = BatchState(
        np.zeros((P, 6)),
        np.zeros((P, 6)),
        np.zeros((P, 3)),
        np.zeros((P, acc_size(case.delay_steps))),
        np.empty((N_LOG, 1, 3)),
        np.zeros(P, dtype=np.int64),
        stop,
    )
    plant = plant_args(case, cfg)
    args = (G, x0, ctrl.h, sig, plant, pk, out, bst)
    run_split(fuzzy_batch, P, n_threads, args)
    return batch_result(cfg.controller.controller_type, case, bst.steps, bst.ACC)


def stop_bounds(stop_above: ArrayLike | None, P: int) -> np.ndarray:
    """Return the (P,) early-stopping bounds (``inf``: none); ValueError if malformed."""
    if stop_above is None:
        return np.full(P, np.inf)
    stop = np.array(stop_above, dtype=np.float64).reshape(-1)
    if stop.shape != (P,) or np.any(np.isnan(stop)):
        raise ValueError(f'stop_above must hold one bound per candidate ({P}), not NaN; got '
                         f'shape {np.shape(stop_above)}')
    return stop
