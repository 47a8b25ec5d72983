"""Tuning over several seeds and the convergence verdict (the function API of the tuner).

A tuning result is *converged* when the best objective values of at least
:data:`MIN_SEEDS` seeds agree within :data:`CONVERGENCE_TOL`:

    spread = max_s f_s / min_s f_s - 1 <= 0.05,   |seeds| >= 3,

every ``f_s`` finite and > 0 (a diverged seed never converges). Only converged results
support a claim that one controller beats another; the paper-budget cuckoo search is
reported instead as mean +- sd over >= 5 seeds, labelled so (:func:`convergence` gives both).

:func:`tune_converged` is what the reproduction campaign calls: one controller, one case,
one reading, one optimizer (the paper's cuckoo search or differential evolution), several
seeds, the population evaluations through an executor (:mod:`fost_study.executors`); the
result does not depend on the executor.
"""

from __future__ import annotations

import dataclasses
import math
import statistics
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from fost_study.readings import DEFAULT, Reading, simulation_config
from fost_study.tuning.objective import (
    CHATTER_WEIGHT,
    make_chatter_objective,
    make_space_objective,
)
from fost_study.tuning.space import SearchSpace, build_space, natural_vector

__all__ = [
    'CONVERGENCE_TOL',
    'DEFAULT_OPTIMIZER',
    'MIN_SEEDS',
    'OPTIMIZERS',
    'ConvergedResult',
    'OptimizerSpec',
    'SeedRun',
    'StoredResult',
    'convergence',
    'parse_seeds',
    'run_optimizer',
    'tune_converged',
]

#: ``--optimizer`` choices: IPOP-CMA-ES (``cma``, the default), the paper's cuckoo search,
#: scipy's differential evolution.
OPTIMIZERS = ('cma', 'cuckoo', 'de')
#: The tuner's and the campaigns' default optimizer.
DEFAULT_OPTIMIZER = 'cma'
#: Relative agreement of the seeds' best values required for convergence.
CONVERGENCE_TOL = 0.05
#: Seeds required for a convergence verdict.
MIN_SEEDS = 3
#: Seeds of a paper-budget cuckoo-search result reported as mean +- sd.
PAPER_BUDGET_SEEDS = 5


def parse_seeds(text: str) -> tuple[int, ...]:
    """Parse ``'0,1,2'`` or ``'0-4'`` into distinct seeds >= 0, in order; ValueError if bad."""
    seeds: list[int] = []
    for part in str(text).split(','):
        part = part.strip()
        lo, sep, hi = part.partition('-')
        try:
            items = range(int(lo), int(hi) + 1) if sep else [int(part)]
        except ValueError:
            raise ValueError(f'seeds {text!r}: expected integers like 0,1,2 or 0-4') from None
        seeds.extend(items)
    if not seeds or any(s < 0 for s in seeds) or len(set(seeds)) != len(seeds):
        raise ValueError(f'seeds {text!r}: need distinct integers >= 0')
    return tuple(seeds)


def convergence(best: Sequence[float], seeds: Sequence[int], tol: float = CONVERGENCE_TOL,
                min_seeds: int = MIN_SEEDS) -> dict[str, Any]:
    """Return the convergence block of a record from each seed's best value.

    Returns
    -------
    dict
        ``seeds``, ``best`` (per seed; ``None`` if not finite), ``min``, ``max``, ``mean``,
        ``sd`` (sample standard deviation, ``None`` for < 2 seeds), ``spread``
        (``max / min - 1``), ``tol``, ``min_seeds``, ``converged`` and ``best_seed``.

    """
    if len(best) != len(seeds) or not seeds:
        raise ValueError(f'need one best value per seed, got {len(best)} for {len(seeds)} seeds')
    vals = [float(v) for v in best]
    ok = all(math.isfinite(v) and v > 0.0 for v in vals)
    lo, hi = min(vals), max(vals)
    spread = hi / lo - 1.0 if ok else None
    return {
        'seeds': [int(s) for s in seeds],
        'best': [v if math.isfinite(v) else None for v in vals],
        'min': lo if math.isfinite(lo) else None,
        'max': hi if math.isfinite(hi) else None,
        'mean': statistics.fmean(vals) if ok else None,
        'sd': statistics.stdev(vals) if ok and len(vals) > 1 else None,
        'spread': spread,
        'tol': tol,
        'min_seeds': min_seeds,
        # max <= (1 + tol) min: the spread test without the rounding of max / min - 1
        'converged': bool(ok and len(vals) >= min_seeds and hi <= lo * (1.0 + tol)),
        'best_seed': int(seeds[int(np.argmin(vals))]),
        'rule': f'converged = at least {min_seeds} seeds, every best finite > 0, '
                f'max/min - 1 <= {tol:g}',
    }


@dataclass(frozen=True)
class OptimizerSpec:
    """An optimizer and its settings (the seed is given per run).

    Parameters
    ----------
    name : {'cma', 'cuckoo', 'de'}
    settings : CMASettings, CuckooSettings or DESettings
        Of the matching type (default: :class:`CMASettings` defaults, the paper's Table 4,
        :class:`DESettings` defaults).

    """

    name: str
    settings: Any = None

    def __post_init__(self) -> None:
        from fost_study.cma_es import CMASettings
        from fost_study.cuckoo_search import CuckooSettings
        from fost_study.differential_evolution import DESettings

        if self.name not in OPTIMIZERS:
            raise ValueError(f'optimizer = {self.name!r} is not one of {OPTIMIZERS}')
        cls = {'cma': CMASettings, 'cuckoo': CuckooSettings, 'de': DESettings}[self.name]
        s = cls() if self.settings is None else self.settings
        if not isinstance(s, cls):
            raise ValueError(f'settings of {self.name!r} must be a {cls.__name__}, got '
                             f'{type(s).__name__}')
        object.__setattr__(self, 'settings', s)

    def evaluations_per_seed(self, dim: int) -> int:
        """Upper bound of the episodes one seed costs in ``dim`` dimensions."""
        s = self.settings
        if self.name == 'cma':
            return s.max_evaluations
        if self.name == 'cuckoo':
            return s.n_nests * (1 + 2 * s.max_iter)
        return s.popsize * dim * (s.maxiter + 1)

    def to_dict(self) -> dict[str, Any]:
        """Return ``{'name', 'settings'}`` as plain values (without the cuckoo seed)."""
        d = dict(self.settings.to_dict()) if hasattr(self.settings, 'to_dict') \
            else dataclasses.asdict(self.settings)
        d.pop('seed', None)
        d = {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
             for k, v in d.items()}
        return {'name': self.name, 'settings': d}


def run_optimizer(spec: OptimizerSpec, objective: Any, bounds: Any, seed: int, *,
                  executor: Any = None, chunks: int = 1,
                  callback: Callable[[int, float, np.ndarray], None] | None = None,
                  checkpoint: Any = None, resume: bool = False, x0: Any = None) -> Any:
    """Run one seed of ``spec`` on ``objective`` over ``bounds``; return its result.

    ``executor`` (``submit``) and ``chunks`` split each population; ``checkpoint``/``resume``
    are the cuckoo search's (differential evolution has none: ValueError); ``x0`` (box
    coordinates) is CMA-ES's start point (the others: ValueError).
    """
    if x0 is not None and spec.name != 'cma':
        raise ValueError(f'a start point is for CMA-ES, not {spec.name}')
    if spec.name == 'cuckoo':
        from fost_study.cuckoo_search import CuckooSearch

        settings = dataclasses.replace(spec.settings, seed=int(seed))
        search = CuckooSearch(objective, bounds, settings, executor=executor,
                              chunks=chunks if executor is not None else None)
        return search.run(checkpoint=checkpoint, resume=resume, callback=callback)
    if checkpoint is not None:
        raise ValueError(f'{spec.name} has no checkpoint (use --optimizer cuckoo)')
    if spec.name == 'cma':
        from fost_study.cma_es import CMAES

        es = CMAES(objective, bounds, spec.settings, executor=executor,
                   chunks=chunks if executor is not None else 1)
        return es.run(int(seed), callback, x0=x0)
    from fost_study.differential_evolution import DifferentialEvolution

    de = DifferentialEvolution(objective, bounds, spec.settings, executor=executor,
                               chunks=chunks if executor is not None else 1)
    return de.run(int(seed), callback)


@dataclass(frozen=True)
class StoredResult:
    """The part of an optimizer's result a finished seed keeps on disk (to resume a tuning)."""

    best_f: float
    best_x: tuple[float, ...]
    n_evaluations: int
    iterations: int
    stopped_by: str
    wall_time_s: float

    @classmethod
    def of(cls, result: Any) -> StoredResult:
        """Copy the stored fields of a cuckoo-search or DE result."""
        return cls(float(result.best_f), tuple(float(v) for v in result.best_x),
                   int(result.n_evaluations), int(result.iterations), str(result.stopped_by),
                   float(result.wall_time_s))

    def to_dict(self) -> dict[str, Any]:
        """Plain values (``best_f`` ``None`` if not finite)."""
        d = dataclasses.asdict(self)
        d['best_f'] = self.best_f if math.isfinite(self.best_f) else None
        d['best_x'] = list(self.best_x)
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> StoredResult:
        """Inverse of :meth:`to_dict`."""
        f = d['best_f']
        return cls(math.inf if f is None else float(f), tuple(float(v) for v in d['best_x']),
                   int(d['n_evaluations']), int(d['iterations']), str(d['stopped_by']),
                   float(d['wall_time_s']))


@dataclass(frozen=True)
class SeedRun:
    """One seed of a tuning: the optimizer's result and the best gains (natural units)."""

    seed: int
    result: Any
    x18: tuple[float, ...]

    @property
    def best_f(self) -> float:
        """The optimizer's best objective value."""
        return float(self.result.best_f)


@dataclass(frozen=True)
class ConvergedResult:
    """Outcome of :func:`tune_converged`: every seed, the best one and the verdict."""

    controller: str
    case: Any
    reading: Reading
    optimizer: OptimizerSpec
    objective: str
    space: SearchSpace
    config: Any
    runs: tuple[SeedRun, ...]

    @property
    def convergence(self) -> dict[str, Any]:
        """The convergence block (:func:`convergence`) of the seeds' best values."""
        return convergence([r.best_f for r in self.runs], [r.seed for r in self.runs])

    @property
    def converged(self) -> bool:
        """Whether the seeds agree (see the module docstring)."""
        return bool(self.convergence['converged'])

    @property
    def best(self) -> SeedRun:
        """The seed with the lowest best value (the first of equals)."""
        return min(self.runs, key=lambda r: (r.best_f if math.isfinite(r.best_f) else math.inf))

    @property
    def evaluations(self) -> int:
        """Episodes run over all seeds."""
        return int(sum(r.result.n_evaluations for r in self.runs))

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly summary: per-seed best, gains, evaluations; the verdict."""
        return {
            'controller': self.controller,
            'case_id': self.case.case_id,
            'reading': self.reading.to_dict(),
            'optimizer': self.optimizer.to_dict(),
            'objective_kind': self.objective,
            'convergence': self.convergence,
            'best_vector': list(self.best.x18),
            'runs': [{'seed': r.seed, 'best_f': r.best_f if math.isfinite(r.best_f) else None,
                      'iterations': r.result.iterations, 'evaluations': r.result.n_evaluations,
                      'stopped_by': r.result.stopped_by, 'x18': list(r.x18)}
                     for r in self.runs],
            'evaluations': self.evaluations,
        }


def tune_converged(controller: str, case: Any, reading: Reading = DEFAULT,
                   optimizer: OptimizerSpec | None = None, seeds: Sequence[int] = (0, 1, 2), *,
                   executor: Any = None, chunks: int = 1, space: SearchSpace | None = None,
                   objective: str = 'paper', chatter_weight: float = CHATTER_WEIGHT,
                   callback_for: Callable[[int], Any] | None = None,
                   seed_store: Any = None) -> ConvergedResult:
    """Tune ``controller`` on ``case`` under ``reading`` once per seed.

    Parameters
    ----------
    controller : str
        A fuzzy controller (``fostfpid``, ``fofpid``, ``iostfpid``).
    case : StudyCase
        The tuning case (the paper: tracking, 10 s).
    reading : Reading
        Mapped with :func:`fost_study.readings.simulation_config` (``ReadingError`` if the
        simulator cannot compute it).
    optimizer : OptimizerSpec, optional
        Default differential evolution with :class:`DESettings` defaults.
    seeds : sequence of int
        One run per seed (>= 3 for a convergence verdict).
    executor, chunks
        Where the population blocks run (``None``: in the caller).
    space : SearchSpace, optional
        Default :func:`build_space` of ``controller``.
    objective : {'paper', 'deployable'}
        The paper's OBF, or OBF plus ``chatter_weight`` times the chatter penalty.
    chatter_weight : float
        Weight of the chatter penalty (``'deployable'`` only).
    callback_for : callable, optional
        ``callback_for(seed)`` returns the per-iteration callback of that seed's run.
    seed_store : object, optional
        ``load(seed) -> dict | None`` and ``save(seed, dict)``: a finished seed is saved as
        :meth:`StoredResult.to_dict` and a stored seed is not run again (a killed tuning
        resumes at the seed it was in; the seeds are independent, so the result is the same).

    Returns
    -------
    ConvergedResult

    """
    from fost_study.simulator import make_objective

    if not seeds:
        raise ValueError('seeds must name at least one seed')
    spec = OptimizerSpec('de') if optimizer is None else optimizer
    sp = build_space(controller) if space is None else space
    config = simulation_config(reading, study=case.study, duration=case.duration, h=case.h,
                               controller=controller)
    if objective == 'paper':
        inner = make_objective(controller, case, config)
    elif objective == 'deployable':
        inner = make_chatter_objective(controller, case, config, chatter_weight)
    else:
        raise ValueError(f"objective = {objective!r} is not 'paper' or 'deployable'")
    obj = make_space_objective(sp, inner)
    bounds = sp.csa_bounds()
    runs = []
    for seed in seeds:
        stored = seed_store.load(int(seed)) if seed_store is not None else None
        if stored is not None:
            res: Any = StoredResult.from_dict(stored)
        else:
            cb = callback_for(int(seed)) if callback_for is not None else None
            res = run_optimizer(spec, obj, bounds, int(seed), executor=executor, chunks=chunks,
                                callback=cb)
            if seed_store is not None:
                seed_store.save(int(seed), StoredResult.of(res).to_dict())
        x18 = tuple(float(v) for v in natural_vector(sp, res.best_x))
        runs.append(SeedRun(int(seed), res, x18))
    return ConvergedResult(controller, case, reading, spec, objective, sp, config, tuple(runs))
