r"""The local searches: CMA-ES (pycma) and Bayesian optimization (optuna), in step units.

Coordinates. The box is :func:`fost_study.tuning.space.build_space`'s (the user's
``--bound``\\ s over the tuner's defaults): ``z = log10`` of kp, kd, kupd, kupi and the orders
mu, lambda as they are. A search works in step units ``w = (z - z0) / s`` around the start
``z0`` with ``s = sigma`` for the log10 coordinates and ``order_sigma`` for the orders, so a unit
step changes a gain by ``10**sigma`` (4.7 % at 0.02). Every candidate is clipped into the box
(:meth:`LocalSearch.candidate`): none leaves it.

* ``cma``: :class:`cma.CMAEvolutionStrategy` from ``w = 0`` with ``sigma0 = 1`` and the box as
  its bounds (BoundTransform); an aborted candidate is told ``fail_value``, then the step
  ``es.sigma`` is multiplied by ``shrink``.
* ``bayes``: optuna's multivariate TPE (:class:`optuna.samplers.TPESampler`, seeded) over the
  trust region ``w in [-radius, radius]`` (within the box), the start enqueued as its first trial;
  an aborted candidate is told ``fail_value`` and later candidates are pulled towards the best
  one, ``w = w_best + c (w_tpe - w_best)``, with ``c`` multiplied by ``shrink``.

Both are deterministic for a seed and the sequence of told values, which is how a resumed run
replays its record (:meth:`LocalSearch.ask` then :meth:`LocalSearch.tell` per episode).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from fost_study.live_tuning.config import SearchConfig
from fost_study.tuning.space import SearchSpace, natural_vector

__all__ = ['LocalSearch', 'make_search']


class LocalSearch:
    """Base of the searches: the mapping between step units, the box and the gains."""

    def __init__(self, space: SearchSpace, x18: Sequence[float], cfg: SearchConfig,
                 fail_value: float) -> None:
        if not (math.isfinite(fail_value) and fail_value > 0.0):
            raise ValueError(f'fail_value = {fail_value!r} must be finite > 0')
        self.space, self.cfg, self.fail_value = space, cfg, float(fail_value)
        self.z0 = space.coordinates(x18)  # ValueError outside the box
        self.step = np.array([cfg.sigma if space.is_log(n) else cfg.order_sigma
                              for n in space.searched])
        b = space.csa_bounds()
        self.z_lo, self.z_hi = np.array(b.lower, dtype=float), np.array(b.upper, dtype=float)
        self.w_lo = (self.z_lo - self.z0) / self.step
        self.w_hi = (self.z_hi - self.z0) / self.step

    @property
    def dim(self) -> int:
        """Number of searched coordinates."""
        return int(self.z0.size)

    def candidate(self, w: NDArray[np.float64]) -> tuple[NDArray[np.float64],
                                                           NDArray[np.float64]]:
        """Return ``(z, x18)`` of step-unit point ``w``, clipped into the box."""
        z = np.clip(self.z0 + self.step * np.asarray(w, dtype=float), self.z_lo, self.z_hi)
        return z, natural_vector(self.space, z)

    def ask(self) -> NDArray[np.float64]:
        """Next candidate in step units."""
        raise NotImplementedError

    def tell(self, w: NDArray[np.float64], value: float | None) -> None:
        """Take the score of ``w`` (None: aborted, told ``fail_value``; the step shrinks)."""
        raise NotImplementedError

    def scale(self) -> float:
        """Return the current step relative to the first (1 = unshrunk)."""
        raise NotImplementedError


class CmaSearch(LocalSearch):
    """CMA-ES around the start (see the module notes)."""

    def __init__(self, space: SearchSpace, x18: Sequence[float], cfg: SearchConfig,
                 fail_value: float) -> None:
        import cma

        super().__init__(space, x18, cfg, fail_value)
        opts = {'bounds': [self.w_lo.tolist(), self.w_hi.tolist()], 'seed': cfg.seed + 1,
                'verbose': -9, 'verb_log': 0, 'verb_disp': 0, 'tolfun': 0.0, 'tolx': 0.0,
                'tolfunhist': 0.0, 'tolstagnation': 10**9, 'maxiter': 10**9}
        if cfg.popsize:
            opts['popsize'] = cfg.popsize
        self.es = cma.CMAEvolutionStrategy(np.zeros(self.dim), 1.0, opts)
        self._pending: list[NDArray[np.float64]] = []
        self._told: list[tuple[NDArray[np.float64], float]] = []
        self._sigma0 = float(self.es.sigma)

    def ask(self) -> NDArray[np.float64]:
        """Next member of the current generation (a new one is drawn when it is used up)."""
        if not self._pending:
            self._pending = [np.asarray(w, dtype=float) for w in self.es.ask()]
            self._generation = list(self._pending)
            self._told = []
        return self._pending[0].copy()

    def tell(self, w: NDArray[np.float64], value: float | None) -> None:
        """Record the value; a complete generation updates the distribution."""
        if not self._pending or not np.array_equal(self._pending[0], w):
            raise ValueError('tell() must answer the candidate of the last ask()')
        self._pending.pop(0)
        self._told.append((w, self.fail_value if value is None else float(value)))
        if not self._pending:
            self.es.tell([a for a, _ in self._told], [v for _, v in self._told])
        if value is None:
            self.es.sigma *= self.cfg.shrink

    def scale(self) -> float:
        """``es.sigma`` over its start value."""
        return float(self.es.sigma) / self._sigma0


class BayesSearch(LocalSearch):
    """optuna TPE in the trust region around the start (see the module notes)."""

    def __init__(self, space: SearchSpace, x18: Sequence[float], cfg: SearchConfig,
                 fail_value: float) -> None:
        import optuna

        super().__init__(space, x18, cfg, fail_value)
        optuna.logging.set_verbosity(optuna.logging.WARNING)
        with warnings.catch_warnings():  # multivariate TPE is flagged experimental
            warnings.simplefilter('ignore', optuna.exceptions.ExperimentalWarning)
            sampler = optuna.samplers.TPESampler(seed=cfg.seed, multivariate=True,
                                                 n_startup_trials=10)
        self.study = optuna.create_study(direction='minimize', sampler=sampler)
        lo = np.maximum(self.w_lo, -cfg.radius)
        hi = np.minimum(self.w_hi, cfg.radius)
        self._dists = {f'w{i}': optuna.distributions.FloatDistribution(float(a), float(b))
                       for i, (a, b) in enumerate(zip(lo, hi, strict=True))}
        self.study.enqueue_trial({f'w{i}': float(np.clip(0.0, a, b))
                                  for i, (a, b) in enumerate(zip(lo, hi, strict=True))})
        self._c = 1.0
        self._best: tuple[float, NDArray[np.float64]] | None = None
        self._trial = None
        self._w: NDArray[np.float64] | None = None

    def ask(self) -> NDArray[np.float64]:
        """Next TPE point, pulled towards the best one by the shrink factor."""
        if self._trial is None:
            self._trial = self.study.ask(self._dists)
            raw = np.array([self._trial.params[f'w{i}'] for i in range(self.dim)])
            base = self._best[1] if self._best is not None else np.zeros(self.dim)
            self._w = base + self._c * (raw - base)
        return np.array(self._w, dtype=float)

    def tell(self, w: NDArray[np.float64], value: float | None) -> None:
        """Tell optuna the value of its point; keep the best; shrink after an abort."""
        if self._trial is None or self._w is None or not np.array_equal(self._w, w):
            raise ValueError('tell() must answer the candidate of the last ask()')
        v = self.fail_value if value is None else float(value)
        self.study.tell(self._trial, v)
        if value is not None and (self._best is None or v < self._best[0]):
            self._best = (v, self._w.copy())
        if value is None:
            self._c *= self.cfg.shrink
        self._trial = None
        self._w = None

    def scale(self) -> float:
        """Return the pull factor ``c``."""
        return self._c


def make_search(space: SearchSpace, x18: Sequence[float], cfg: SearchConfig,
                fail_value: float) -> LocalSearch:
    """Return the search ``cfg.search`` names, around the gains ``x18``."""
    cls = CmaSearch if cfg.search == 'cma' else BayesSearch
    return cls(space, x18, cfg, fail_value)
