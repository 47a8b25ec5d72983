"""CMA-ES with increasing-population restarts (``cma``) behind the tuner's optimizer interface.

The covariance matrix adaptation evolution strategy (Hansen & Ostermeier 2001) from the
maintained ``cma`` package, restarted with a doubled population each time it stops (IPOP-CMA-ES,
Auger & Hansen 2005) until the episode budget is spent. The search runs in the unit cube: a
point ``z`` in ``[0, 1]^D`` is the box point ``x = lo + z (hi - lo)`` (the tuner's box is log10
gains and linear orders, :mod:`fost_study.tuning.space`), so one ``sigma0`` suits every
coordinate; ``cma``'s ``BoundTransform`` keeps every candidate inside. Each generation is one
batched call of the objective (``objective(X) -> costs``, ``X`` of shape (P, D)), as for the
cuckoo search and differential evolution. Optionally the last ``refine_evaluations`` episodes
run one more CMA-ES from the best point with a small step (a local refinement).

A diverged candidate costs ``inf`` in the record and :data:`DIVERGED_RANK_VALUE` to ``cma``
(which needs finite values; only ranks matter to its update).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from fost_study.cuckoo_search import Bounds, SupportsSubmit
from fost_study.population import (
    SearchResultMixin,
    check_search_args,
    evaluate_population,
    finite_or_none,
)

__all__ = ['DIVERGED_RANK_VALUE', 'CMAES', 'CMAResult', 'CMASettings']

FloatArray = np.ndarray
Objective = Callable[[FloatArray], FloatArray]
#: Value handed to ``cma`` for a diverged (``inf``) candidate: above every finite OBF here.
DIVERGED_RANK_VALUE = 1e12


def _int(name: str, v: object, lo: int) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or v < lo:
        raise ValueError(f'{name} = {v!r} must be an integer >= {lo}')
    return v


@dataclass(frozen=True)
class CMASettings:
    """Settings of :class:`CMAES` (unit-cube coordinates).

    Parameters
    ----------
    popsize : int
        Population of the first run (>= 4); each restart multiplies it by ``incpopsize``.
    sigma0 : float
        Initial step in the unit cube, in (0, 1].
    max_evaluations : int
        Episode budget of a run, restarts and refinement included (>= ``popsize``).
    incpopsize : int
        Population factor per restart (>= 1; 2 is IPOP).
    max_restarts : int
        Restarts after the first run (>= 0).
    tolfun, tolx : float
        ``cma``'s stopping tolerances on the function values and the step (>= 0).
    refine_evaluations : int
        Episodes reserved at the end of the budget for a local CMA-ES from the best point
        (0: none; < ``max_evaluations``).
    refine_sigma : float
        Its initial step in the unit cube, in (0, 1] (0.005: 0.02 decades on a 4-decade gain).

    """

    popsize: int = 24
    sigma0: float = 0.25
    max_evaluations: int = 6000
    incpopsize: int = 2
    max_restarts: int = 9
    tolfun: float = 1e-11
    tolx: float = 1e-11
    refine_evaluations: int = 0
    refine_sigma: float = 0.005

    def __post_init__(self) -> None:
        _int('popsize', self.popsize, 4)
        _int('max_evaluations', self.max_evaluations, self.popsize)
        _int('incpopsize', self.incpopsize, 1)
        _int('max_restarts', self.max_restarts, 0)
        _int('refine_evaluations', self.refine_evaluations, 0)
        if self.refine_evaluations >= self.max_evaluations:
            raise ValueError(f'refine_evaluations = {self.refine_evaluations!r} must be below '
                             f'max_evaluations = {self.max_evaluations!r}')
        for name in ('sigma0', 'refine_sigma'):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and 0.0 < v <= 1.0):
                raise ValueError(f'{name} = {v!r} must be in (0, 1] (unit-cube step)')
        for name in ('tolfun', 'tolx'):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0.0):
                raise ValueError(f'{name} = {v!r} must be finite >= 0')

    def to_dict(self) -> dict[str, Any]:
        """Return the settings as plain values."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> CMASettings:
        """Build from :meth:`to_dict` output."""
        return cls(**dict(data))


@dataclass(frozen=True)
class CMAResult(SearchResultMixin):
    """Outcome of :meth:`CMAES.run` (the fields of the other optimizers' results).

    ``history[k]`` is the best cost after generation ``k + 1`` (non-increasing) and
    ``anytime[k]`` the pair ``(episodes so far, that best)``; ``runs`` describes each restart
    (and the refinement): population, episodes, best, ``cma``'s stop reason.
    ``stopped_by`` is ``'budget'`` or ``'restarts'``.
    """

    best_x: tuple[float, ...]
    best_f: float
    history: tuple[float, ...]
    anytime: tuple[tuple[int, float], ...]
    runs: tuple[dict[str, Any], ...]
    n_evaluations: int
    iterations: int
    stopped_by: str
    wall_time_s: float
    settings: CMASettings
    bounds: Bounds

    def to_dict(self) -> dict[str, Any]:
        """Return a JSON-friendly dict (non-finite floats become None)."""
        d = self.base_dict('cma_es')
        d['anytime'] = [[n, finite_or_none(f)] for n, f in self.anytime]
        d['restarts'] = [dict(r) for r in self.runs]
        return d


class CMAES:
    """Minimise a batched objective over a box with IPOP-CMA-ES (``cma``).

    Parameters
    ----------
    objective : callable
        ``objective(X) -> costs``, ``X`` float64 of shape (P, D) in box coordinates;
        non-finite costs count as ``+inf``.
    bounds : Bounds
        The search box (the cuckoo search's type).
    settings : CMASettings
    executor : object with ``submit``, optional
        Evaluates ``chunks`` blocks of a generation concurrently; the result does not depend
        on it (blocks are re-joined in order).
    chunks : int
        Number of blocks a generation is split into for ``executor``.

    """

    def __init__(self, objective: Objective, bounds: Bounds,
                 settings: CMASettings | None = None, *,
                 executor: SupportsSubmit | None = None, chunks: int = 1) -> None:
        check_search_args(objective, bounds, chunks)
        self.objective = objective
        self.bounds = bounds
        self.settings = settings or CMASettings()
        self.executor = executor
        self.chunks = chunks
        self.n_evaluations = 0
        self._lo = bounds.lower_array()
        self._width = bounds.upper_array() - self._lo

    def to_box(self, Z: FloatArray) -> FloatArray:
        """Return the box points ``lo + z (hi - lo)`` of unit-cube rows ``Z`` (clipped)."""
        return self._lo + np.clip(np.asarray(Z, dtype=np.float64), 0.0, 1.0) * self._width

    def evaluate(self, X: FloatArray) -> FloatArray:
        """Return the costs of the box rows of ``X`` (non-finite -> inf), in order."""
        f = evaluate_population(self.objective, X, self.executor, self.chunks)
        self.n_evaluations += X.shape[0]
        return f

    def run(self, seed: int = 0,
            callback: Callable[[int, float, FloatArray], None] | None = None, *,
            x0: FloatArray | None = None) -> CMAResult:
        """Run to the budget or the last restart; ``callback(episodes, best_f, best_x)``.

        The callback is called after every generation with the episodes spent so far.
        ``x0`` (box coordinates, inside the box): the first run starts there instead of at a
        random point, and ``x0`` itself is scored first (one episode), so the result is never
        worse than the start; restarts start at random points as without it.
        """
        import cma

        s = self.settings
        dim = self.bounds.dim
        rng = np.random.default_rng(seed)
        t0 = time.perf_counter()
        self.n_evaluations = 0
        best_f, best_z = math.inf, rng.random(dim)
        history: list[float] = []
        anytime: list[tuple[int, float]] = []
        runs: list[dict[str, Any]] = []
        main_budget = s.max_evaluations - s.refine_evaluations
        z_start = None
        if x0 is not None:
            z_start = (np.asarray(x0, dtype=np.float64) - self._lo) / self._width
            if z_start.shape != (dim,) or not np.all((z_start >= 0.0) & (z_start <= 1.0)):
                raise ValueError(f'x0 = {list(map(float, np.ravel(x0)))} is not a point of the '
                                 f'{dim}-dimensional box')

        def one_run(x0: FloatArray, sigma: float, popsize: int, budget: int,
                    kind: str) -> None:
            nonlocal best_f, best_z
            opts = {'bounds': [0.0, 1.0], 'popsize': popsize, 'verbose': -9,
                    'seed': int(rng.integers(1, 2**31 - 1)), 'maxfevals': budget,
                    'tolfun': s.tolfun, 'tolx': s.tolx, 'tolfunhist': 0.0,
                    'verb_filenameprefix': '', 'verb_log': 0, 'verb_disp': 0}
            es = cma.CMAEvolutionStrategy(list(map(float, x0)), float(sigma), opts)
            start, run_best = self.n_evaluations, math.inf
            while not es.stop() and self.n_evaluations - start + popsize <= budget:
                Z = es.ask()
                f = self.evaluate(self.to_box(np.array(Z)))
                es.tell(Z, [float(v) if math.isfinite(v) else DIVERGED_RANK_VALUE for v in f])
                k = int(np.argmin(f))
                if f[k] < run_best:
                    run_best = float(f[k])
                if f[k] < best_f:
                    best_f, best_z = float(f[k]), np.clip(np.array(Z[k], dtype=float), 0, 1)
                history.append(best_f)
                anytime.append((self.n_evaluations, best_f))
                if callback is not None:
                    callback(self.n_evaluations, best_f, self.to_box(best_z))
            stop = {str(k): (v if isinstance(v, (int, float, str)) else str(v))
                    for k, v in es.stop().items()} or {'budget': budget}
            runs.append({'kind': kind, 'popsize': popsize, 'sigma0': sigma,
                         'evaluations': self.n_evaluations - start,
                         'best_f': run_best if math.isfinite(run_best) else None,
                         'stop': stop})

        if z_start is not None:
            f0 = self.evaluate(self.to_box(z_start[None, :]))
            if math.isfinite(f0[0]):
                best_f, best_z = float(f0[0]), z_start.copy()
            history.append(best_f)
            anytime.append((self.n_evaluations, best_f))
            runs.append({'kind': 'start', 'popsize': 1, 'sigma0': 0.0, 'evaluations': 1,
                         'best_f': best_f if math.isfinite(best_f) else None,
                         'stop': {'start point': 1}})
            if callback is not None:
                callback(self.n_evaluations, best_f, self.to_box(best_z))
        popsize = s.popsize
        restart = 0
        while self.n_evaluations + popsize <= main_budget and restart <= s.max_restarts:
            z0 = rng.random(dim)
            if restart == 0 and z_start is not None:
                z0 = z_start
            one_run(z0, s.sigma0, popsize, main_budget - self.n_evaluations,
                    'first' if restart == 0 else 'restart')
            restart += 1
            popsize *= s.incpopsize
        stopped_by = 'budget' if restart <= s.max_restarts else 'restarts'
        if s.refine_evaluations > 0 and math.isfinite(best_f):
            one_run(best_z, s.refine_sigma, max(4, s.popsize // 2),
                    s.max_evaluations - self.n_evaluations, 'refine')
        return CMAResult(
            best_x=tuple(float(v) for v in self.to_box(best_z)), best_f=best_f,
            history=tuple(history), anytime=tuple(anytime), runs=tuple(runs),
            n_evaluations=self.n_evaluations, iterations=len(history), stopped_by=stopped_by,
            wall_time_s=time.perf_counter() - t0, settings=s, bounds=self.bounds)
