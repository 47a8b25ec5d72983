"""Cuckoo search (Yang & Deb 2009) for gain tuning: batched, parallelisable and resumable.

The optimiser minimises a *batched* objective ``f(X) -> costs`` over a box. It follows Yang's
reference implementation (``cuckoo_search.m``, Yang & Deb, "Cuckoo search via Lévy flights",
NaBIC 2009, pp. 210-214) step for step, vectorised over the nests:

1. Initial nests uniform in the box, ``x_i = lb + (ub - lb) * U(0, 1)``, evaluated once.
2. Each iteration (two population evaluations):

   a. Lévy flights around every nest (Mantegna's algorithm for the Lévy step ``L``)::

          L_ij  = u_ij / |v_ij|^(1/beta),   u_ij ~ N(0, sigma^2),  v_ij ~ N(0, 1)
          x'_ij = clip(x_ij + alpha0 * L_ij * (x_ij - x_best,j) * r_ij),  r_ij ~ N(0, 1)

      evaluated, and each nest replaced greedily where ``f(x'_i) <= f(x_i)``.
   b. Discovery of alien eggs (biased random walk)::

          K_ij   = 1[U_ij > pa],  U_ij ~ U(0, 1)
          x''_i  = clip(x_i + eps * (x_perm1(i) - x_perm2(i)) * K_i),  eps ~ U(0, 1) (one scalar)

      evaluated, with the same greedy replacement.
   c. The best nest so far is updated when the population's best cost is strictly lower.

3. Stop after ``max_iter`` iterations, or early when the best cost is ``<= tol`` (Yang's
   ``while fmin > Tol`` loop, checked before every iteration).

``clip`` is Yang's ``simplebounds``: components are clamped to ``[lb, ub]``.

Notes on fidelity to the reference code
---------------------------------------
* ``K = rand > pa`` (reference code) *moves* each component with probability ``1 - pa``; the
  paper's prose says "a fraction pa of the worse nests is abandoned". The reference code is what
  Yang published and what the tuning literature runs, so it is used here unchanged.
* ``eps`` in the discovery step is one scalar per iteration (MATLAB's bare ``rand``), not a
  matrix, exactly as in the reference.
* Replacement uses ``<=`` as in the reference (ties move the nest).
* Non-finite costs (NaN, +-inf) are mapped to ``+inf``, so they never become the best while any
  finite cost exists.
* ``n_evaluations`` counts the initial population as well (the reference's ``N_iter`` does not).

Parallelism
-----------
With an ``executor`` (anything with ``submit(fn, *args) -> future`` whose futures have
``result()``: ``concurrent.futures`` pools, Dask and Ray executors), each population is split into
``chunks`` contiguous blocks, ``executor.submit(objective, block)`` is called for each, and the
results are concatenated in submission order. All random numbers are drawn in the calling
process in a fixed order, so the run is bit-identical with or without an executor, provided the
objective's cost for a row does not depend on the other rows of its batch. For process pools
the objective must be picklable: a module-level function, a ``functools.partial`` of one, or an
instance of a module-level class (no lambdas or closures).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from numbers import Integral, Real
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

__all__ = [
    'Bounds',
    'CheckpointMismatchError',
    'CuckooResult',
    'CuckooSearch',
    'CuckooSettings',
    'levy_steps',
    'mantegna_sigma',
]

FloatArray = NDArray[np.float64]
Objective = Callable[[FloatArray], Any]
Callback = Callable[[int, float, FloatArray], Any]

_CHECKPOINT_FORMAT = 'fost-cuckoo-checkpoint'
_CHECKPOINT_VERSION = 1


class _Future(Protocol):
    def result(self) -> Any: ...


class SupportsSubmit(Protocol):
    """Minimal executor interface: ``concurrent.futures.Executor.submit``-compatible."""

    def submit(self, fn: Callable[..., Any], /, *args: Any) -> _Future:
        """Schedule ``fn(*args)`` and return a future whose ``result()`` is its value."""
        ...


class CheckpointMismatchError(ValueError):
    """A checkpoint's settings or bounds differ from those of the run trying to resume it."""


# --------------------------------------------------------------------------------------------
# Validation helpers
# --------------------------------------------------------------------------------------------
def _check_int(name: str, value: object, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, Integral):
        raise ValueError(f'{name} must be an integer >= {minimum}, got {value!r}')
    if int(value) < minimum:
        raise ValueError(f'{name} must be an integer >= {minimum}, got {value!r}')
    return int(value)


def _check_real(name: str, value: object, valid: str, ok: Callable[[float], bool]) -> float:
    if isinstance(value, bool) or not isinstance(value, Real):
        raise ValueError(f'{name} must be a real number in {valid}, got {value!r}')
    v = float(value)
    if math.isnan(v) or not ok(v):
        raise ValueError(f'{name} must be a real number in {valid}, got {value!r}')
    return v


def _json_float(x: float) -> float | None:
    """Map non-finite floats to ``None`` so that ``json.dumps(..., allow_nan=False)`` works."""
    return float(x) if math.isfinite(x) else None


# --------------------------------------------------------------------------------------------
# Configuration
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class CuckooSettings:
    """Cuckoo-search parameters (defaults: the paper's Table 4 and Yang's reference code).

    Parameters
    ----------
    n_nests : int
        Population size ``n`` (number of host nests), ``>= 2``. Default 25.
    pa : float
        Discovery probability ``pa`` in ``[0, 1]``. In the discovery step each component of each
        nest is moved when ``U(0, 1) > pa`` (Yang's reference code). Default 0.25.
    beta : float
        Lévy exponent ``beta`` in ``(0, 2)`` for Mantegna's algorithm (the step's tail decays as
        ``|L|^-beta``). Default 1.5.
    step_scale : float
        Yang's ``alpha0 > 0`` multiplying ``L * (x - x_best)`` in the Lévy-flight step
        (``0.01``: "L/100 is the typical step of the walk"). Default 0.01.
    max_iter : int
        Maximum number of iterations, ``>= 1``; each costs ``2 n`` evaluations. Default 100.
    tol : float
        Early-stop threshold on the best cost: like Yang's reference loop
        (``while fmin > Tol``), the search stops as soon as ``best_f <= tol`` (checked after
        the initial population and after every iteration). It is *not* a convergence tolerance
        on the change of ``best_f``. Any real number except NaN and ``+inf``; ``-inf`` disables
        the early stop. Default 1e-9.
    seed : int
        Seed ``>= 0`` of the ``numpy.random.Generator`` (PCG64) driving every random draw.
        Default 0.

    Raises
    ------
    ValueError
        Naming the field, its valid range and the offending value.

    """

    n_nests: int = 25
    pa: float = 0.25
    beta: float = 1.5
    step_scale: float = 0.01
    max_iter: int = 100
    tol: float = 1e-9
    seed: int = 0

    def __post_init__(self) -> None:
        values = {
            'n_nests': _check_int('n_nests', self.n_nests, 2),
            'pa': _check_real('pa', self.pa, '[0, 1]', lambda v: 0.0 <= v <= 1.0),
            'beta': _check_real('beta', self.beta, '(0, 2)', lambda v: 0.0 < v < 2.0),
            'step_scale': _check_real(
                'step_scale', self.step_scale, '(0, inf)', lambda v: 0.0 < v < math.inf
            ),
            'max_iter': _check_int('max_iter', self.max_iter, 1),
            'tol': _check_real('tol', self.tol, '[-inf, inf)', lambda v: v < math.inf),
            'seed': _check_int('seed', self.seed, 0),
        }
        for key, value in values.items():
            object.__setattr__(self, key, value)

    def to_dict(self) -> dict[str, Any]:
        """Plain ``dict`` of the fields (``tol = -inf`` is kept as a float)."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> CuckooSettings:
        """Inverse of :meth:`to_dict`."""
        return cls(**dict(data))


@dataclass(frozen=True)
class Bounds:
    """Axis-aligned search box ``lower_j <= x_j <= upper_j``.

    Parameters
    ----------
    names : tuple of str
        One unique, non-empty name per decision variable (e.g. gain names).
    lower, upper : tuple of float
        Finite bounds with ``lower_j < upper_j``, in the units of each variable.

    Raises
    ------
    ValueError
        On unequal lengths, an empty box, duplicate or empty names, non-finite bounds or
        ``lower_j >= upper_j``.

    """

    names: tuple[str, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]

    def __post_init__(self) -> None:
        names = tuple(self.names)
        try:
            lower = tuple(float(v) for v in self.lower)
            upper = tuple(float(v) for v in self.upper)
        except (TypeError, ValueError) as exc:
            raise ValueError(f'lower and upper must be sequences of real numbers: {exc}') from exc
        if not names:
            raise ValueError('names must contain at least one variable, got ()')
        if not (len(names) == len(lower) == len(upper)):
            raise ValueError(
                'names, lower and upper must have equal lengths, got '
                f'{len(names)}, {len(lower)} and {len(upper)}'
            )
        for n in names:
            if not isinstance(n, str) or not n:
                raise ValueError(f'names must be non-empty strings, got {n!r}')
        if len(set(names)) != len(names):
            raise ValueError(f'names must be unique, got {names!r}')
        for n, lo, hi in zip(names, lower, upper, strict=True):
            if not (math.isfinite(lo) and math.isfinite(hi)):
                raise ValueError(f'bounds of {n!r} must be finite, got [{lo}, {hi}]')
            if not lo < hi:
                raise ValueError(f'bounds of {n!r} must satisfy lower < upper, got [{lo}, {hi}]')
        object.__setattr__(self, 'names', names)
        object.__setattr__(self, 'lower', lower)
        object.__setattr__(self, 'upper', upper)

    @property
    def dim(self) -> int:
        """Number of decision variables ``D``."""
        return len(self.names)

    def lower_array(self) -> FloatArray:
        """Lower bounds as a float64 array of shape ``(D,)``."""
        return np.asarray(self.lower, dtype=np.float64)

    def upper_array(self) -> FloatArray:
        """Upper bounds as a float64 array of shape ``(D,)``."""
        return np.asarray(self.upper, dtype=np.float64)

    def as_dict(self) -> dict[str, tuple[float, float]]:
        """``{name: (lower, upper)}`` in variable order."""
        return {n: (lo, hi) for n, lo, hi in zip(self.names, self.lower, self.upper, strict=True)}

    def to_dict(self) -> dict[str, list[Any]]:
        """JSON-friendly ``{'names': [...], 'lower': [...], 'upper': [...]}``."""
        return {'names': list(self.names), 'lower': list(self.lower), 'upper': list(self.upper)}

    @classmethod
    def from_dict(cls, data: Mapping[str, Sequence[Any]]) -> Bounds:
        """Inverse of :meth:`to_dict`."""
        return cls(tuple(data['names']), tuple(data['lower']), tuple(data['upper']))

    @classmethod
    def from_mapping(cls, box: Mapping[str, tuple[float, float]]) -> Bounds:
        """Inverse of :meth:`as_dict`."""
        return cls(
            tuple(box), tuple(lo for lo, _ in box.values()), tuple(hi for _, hi in box.values())
        )


@dataclass(frozen=True)
class CuckooResult:
    """Outcome of :meth:`CuckooSearch.run`.

    Attributes
    ----------
    best_x : tuple of float
        Best point found, in the order of ``bounds.names``.
    best_f : float
        Its cost (``+inf`` only if every evaluated cost was non-finite).
    history : tuple of float
        Best cost after iteration ``k`` for ``k = 0 .. iterations`` (``history[0]`` is the
        initial population's best); non-increasing.
    n_evaluations : int
        Objective evaluations, ``n_nests * (1 + 2 * iterations)``.
    iterations : int
        Completed iterations.
    stopped_by : str
        ``'tol'`` if ``best_f <= tol`` ended the run, otherwise ``'max_iter'``.
    wall_time_s : float
        Wall-clock time in s, summed over resumed segments.
    settings : CuckooSettings
    bounds : Bounds

    """

    best_x: tuple[float, ...]
    best_f: float
    history: tuple[float, ...]
    n_evaluations: int
    iterations: int
    stopped_by: str
    wall_time_s: float
    settings: CuckooSettings
    bounds: Bounds

    @property
    def best_params(self) -> dict[str, float]:
        """``{name: value}`` of the best point."""
        return dict(zip(self.bounds.names, self.best_x, strict=True))

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly dict (non-finite floats become ``None``; bounds reported beside x)."""
        settings = self.settings.to_dict()
        settings['tol'] = _json_float(settings['tol'])
        return {
            'best_x': list(self.best_x),
            'best_params': self.best_params,
            'best_f': _json_float(self.best_f),
            'history': [_json_float(h) for h in self.history],
            'n_evaluations': self.n_evaluations,
            'iterations': self.iterations,
            'stopped_by': self.stopped_by,
            'wall_time_s': self.wall_time_s,
            'settings': settings,
            'bounds': self.bounds.to_dict(),
        }


# --------------------------------------------------------------------------------------------
# Lévy flights (Mantegna 1994)
# --------------------------------------------------------------------------------------------
def mantegna_sigma(beta: float) -> float:
    r"""Return the standard deviation ``sigma_u`` of ``u`` in Mantegna's algorithm.

    .. math::

        \sigma_u(\beta) = \left[\frac{\Gamma(1+\beta)\,\sin(\pi\beta/2)}
        {\Gamma\!\left(\frac{1+\beta}{2}\right)\,\beta\,2^{(\beta-1)/2}}\right]^{1/\beta}

    With it, ``u / |v|^(1/beta)`` has the same power-law tail as the unit-scale symmetric
    beta-stable law, ``P(|L| > x) ~ (2/pi) Gamma(beta) sin(pi beta / 2) x^-beta``.

    Parameters
    ----------
    beta : float
        Lévy exponent in ``(0, 2)``.

    Returns
    -------
    float
        ``sigma_u`` (dimensionless); ``0.696574...`` for ``beta = 1.5``.

    """
    b = _check_real('beta', beta, '(0, 2)', lambda v: 0.0 < v < 2.0)
    num = math.gamma(1.0 + b) * math.sin(math.pi * b / 2.0)
    den = math.gamma((1.0 + b) / 2.0) * b * 2.0 ** ((b - 1.0) / 2.0)
    return (num / den) ** (1.0 / b)


def levy_steps(rng: np.random.Generator, shape: tuple[int, ...], beta: float) -> FloatArray:
    """Draw Lévy steps by Mantegna's algorithm, ``L = u / |v|^(1/beta)``.

    Parameters
    ----------
    rng : numpy.random.Generator
        Source of randomness; ``u`` (all of ``shape``) is drawn before ``v``.
    shape : tuple of int
        Output shape.
    beta : float
        Lévy exponent in ``(0, 2)``.

    Returns
    -------
    ndarray
        Steps with ``u ~ N(0, sigma_u(beta)^2)`` and ``v ~ N(0, 1)`` (dimensionless).

    """
    sigma = mantegna_sigma(beta)
    u = rng.standard_normal(shape) * sigma
    v = rng.standard_normal(shape)
    return u / np.abs(v) ** (1.0 / beta)


# --------------------------------------------------------------------------------------------
# Optimiser
# --------------------------------------------------------------------------------------------
@dataclass
class _State:
    nests: FloatArray
    fitness: FloatArray
    best_x: FloatArray
    best_f: float
    iteration: int
    history: list[float]
    n_evaluations: int
    elapsed_s: float
    rng: np.random.Generator


class CuckooSearch:
    """Cuckoo search via Lévy flights (Yang & Deb 2009), minimising a batched objective.

    Parameters
    ----------
    objective : callable
        ``objective(X) -> costs`` with ``X`` a float64 array of shape ``(P, D)`` (one candidate
        per row, columns in ``bounds.names`` order) returning ``P`` costs; lower is better.
        Non-finite costs are treated as ``+inf``. The cost of a row must not depend on the
        other rows (otherwise chunked evaluation changes the result). Must be picklable when
        ``executor`` is a process pool (module-level function, ``functools.partial`` of one,
        or an instance of a module-level class).
    bounds : Bounds
        Search box; new candidates are clamped into it.
    settings : CuckooSettings, optional
        Algorithm parameters; defaults to ``CuckooSettings()``.
    executor : object with ``submit(fn, *args)``, optional
        E.g. ``concurrent.futures.ThreadPoolExecutor``/``ProcessPoolExecutor`` or a Dask/Ray
        executor. Not shut down by this class.
    chunks : int, optional
        Number of contiguous blocks each population is split into for the executor (at most
        ``n_nests``). Default: the executor's worker count if it exposes one
        (``_max_workers``), else 2. Ignored without an executor.

    Raises
    ------
    ValueError
        On a non-callable objective, wrong argument types or ``chunks < 1``.

    """

    def __init__(
        self,
        objective: Objective,
        bounds: Bounds,
        settings: CuckooSettings | None = None,
        executor: SupportsSubmit | None = None,
        chunks: int | None = None,
    ) -> None:
        if not callable(objective):
            raise ValueError(f'objective must be callable, got {objective!r}')
        if not isinstance(bounds, Bounds):
            raise ValueError(f'bounds must be a Bounds instance, got {type(bounds).__name__}')
        settings = CuckooSettings() if settings is None else settings
        if not isinstance(settings, CuckooSettings):
            raise ValueError(
                f'settings must be a CuckooSettings instance, got {type(settings).__name__}'
            )
        if executor is not None and not callable(getattr(executor, 'submit', None)):
            raise ValueError(f'executor must have a submit(fn, *args) method, got {executor!r}')
        if chunks is not None:
            chunks = _check_int('chunks', chunks, 1)
        elif executor is not None:
            workers = getattr(executor, '_max_workers', None)
            ok = isinstance(workers, Integral) and not isinstance(workers, bool) and workers > 0
            chunks = int(workers) if ok else 2
        self.objective = objective
        self.bounds = bounds
        self.settings = settings
        self.executor = executor
        self.chunks = chunks
        self._lb = bounds.lower_array()
        self._ub = bounds.upper_array()

    # ---------------------------------------------------------------- evaluation
    def evaluate(self, X: FloatArray) -> FloatArray:
        """Evaluate a population, serially or chunked through the executor.

        Parameters
        ----------
        X : ndarray, shape (P, D)
            Candidates.

        Returns
        -------
        ndarray, shape (P,)
            Costs, with every non-finite value replaced by ``+inf``.

        Raises
        ------
        ValueError
            If the objective does not return ``P`` costs.

        """
        X = np.ascontiguousarray(X, dtype=np.float64)
        if self.executor is None:
            parts = [np.asarray(self.objective(X.copy()), dtype=np.float64)]
        else:
            blocks = np.array_split(X, min(self.chunks or 2, X.shape[0]), axis=0)
            futures = [self.executor.submit(self.objective, b.copy()) for b in blocks]
            parts = [np.asarray(f.result(), dtype=np.float64) for f in futures]
            for block, part in zip(blocks, parts, strict=True):
                if part.shape != (block.shape[0],):
                    raise ValueError(
                        'objective must return one cost per row: expected shape '
                        f'({block.shape[0]},) for a chunk, got {part.shape}'
                    )
        costs = np.concatenate(parts)
        if costs.shape != (X.shape[0],):
            raise ValueError(
                f'objective must return one cost per row: expected shape ({X.shape[0]},), '
                f'got {costs.shape}'
            )
        return np.where(np.isfinite(costs), costs, np.inf)

    # ---------------------------------------------------------------- algorithm steps
    def _clip(self, X: FloatArray) -> FloatArray:
        """Yang's ``simplebounds``: clamp every component into ``[lb_j, ub_j]``."""
        return np.clip(X, self._lb, self._ub)

    def _initial_state(self) -> _State:
        s = self.settings
        rng = np.random.default_rng(s.seed)
        nests = self._lb + (self._ub - self._lb) * rng.random((s.n_nests, self.bounds.dim))
        fitness = self.evaluate(nests)
        k = int(np.argmin(fitness))
        return _State(
            nests=nests,
            fitness=fitness,
            best_x=nests[k].copy(),
            best_f=float(fitness[k]),
            iteration=0,
            history=[float(fitness[k])],
            n_evaluations=s.n_nests,
            elapsed_s=0.0,
            rng=rng,
        )

    def _replace(self, st: _State, candidates: FloatArray) -> None:
        """Greedy per-nest replacement where ``f(candidate) <= f(nest)`` (reference rule)."""
        f_new = self.evaluate(candidates)
        st.n_evaluations += candidates.shape[0]
        better = f_new <= st.fitness
        st.nests[better] = candidates[better]
        st.fitness[better] = f_new[better]

    def _iterate(self, st: _State) -> None:
        """One cuckoo-search iteration (Lévy flights, then discovery), in place."""
        s = self.settings
        n, d = st.nests.shape
        rng = st.rng
        # (a) Lévy flights: x' = x + alpha0 * L * (x - x_best) * r, r ~ N(0, 1)
        step = levy_steps(rng, (n, d), s.beta)
        r = rng.standard_normal((n, d))
        self._replace(st, self._clip(st.nests + s.step_scale * step * (st.nests - st.best_x) * r))
        # (b) Discovery: x'' = x + eps * (x[perm1] - x[perm2]) * 1[U > pa], eps one scalar
        keep = rng.random((n, d)) > s.pa
        eps = rng.random()
        perm1 = rng.permutation(n)
        perm2 = rng.permutation(n)
        stepsize = eps * (st.nests[perm1] - st.nests[perm2])
        self._replace(st, self._clip(st.nests + stepsize * keep))
        # (c) best so far (strict improvement, as in the reference)
        k = int(np.argmin(st.fitness))
        if st.fitness[k] < st.best_f:
            st.best_f = float(st.fitness[k])
            st.best_x = st.nests[k].copy()
        st.iteration += 1
        st.history.append(st.best_f)

    # ---------------------------------------------------------------- checkpoints
    def _save(self, st: _State, path: Path) -> None:
        meta = {
            'format': _CHECKPOINT_FORMAT,
            'version': _CHECKPOINT_VERSION,
            'iteration': st.iteration,
            'n_evaluations': st.n_evaluations,
            'elapsed_s': st.elapsed_s,
            'rng_state': st.rng.bit_generator.state,
            'settings': self.settings.to_dict(),
            'bounds': self.bounds.to_dict(),
        }
        tmp = path.with_name(path.name + '.tmp')
        with open(tmp, 'wb') as fh:
            np.savez(
                fh,
                nests=st.nests,
                fitness=st.fitness,
                best_x=st.best_x,
                best_f=np.array(st.best_f),
                history=np.asarray(st.history, dtype=np.float64),
                meta=np.array(json.dumps(meta)),
            )
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)

    def _load(self, path: Path) -> _State:
        if not path.is_file():
            raise FileNotFoundError(f'cannot resume: checkpoint {str(path)!r} does not exist')
        try:
            with np.load(path, allow_pickle=False) as z:
                data = {k: z[k] for k in z.files}
            meta = json.loads(str(data['meta']))
        except Exception as exc:  # any parse failure means "not a checkpoint"
            raise ValueError(f'{str(path)!r} is not a readable cuckoo checkpoint: {exc}') from exc
        if meta.get('format') != _CHECKPOINT_FORMAT or meta.get('version') != _CHECKPOINT_VERSION:
            raise ValueError(
                f'{str(path)!r} is not a cuckoo checkpoint of format {_CHECKPOINT_FORMAT} '
                f'v{_CHECKPOINT_VERSION}'
            )
        problems = []
        saved_settings = CuckooSettings.from_dict(meta['settings'])
        if saved_settings != self.settings:
            diff = [
                f'{f.name}: checkpoint {getattr(saved_settings, f.name)!r} != '
                f'run {getattr(self.settings, f.name)!r}'
                for f in dataclasses.fields(CuckooSettings)
                if getattr(saved_settings, f.name) != getattr(self.settings, f.name)
            ]
            problems.append('settings differ (' + '; '.join(diff) + ')')
        saved_bounds = Bounds.from_dict(meta['bounds'])
        if saved_bounds != self.bounds:
            problems.append(
                f'bounds differ (checkpoint {saved_bounds.as_dict()} != run '
                f'{self.bounds.as_dict()})'
            )
        if problems:
            raise CheckpointMismatchError(
                f'cannot resume from {str(path)!r}: ' + '; '.join(problems)
            )
        rng = np.random.Generator(np.random.PCG64())
        rng.bit_generator.state = meta['rng_state']
        return _State(
            nests=np.array(data['nests'], dtype=np.float64),
            fitness=np.array(data['fitness'], dtype=np.float64),
            best_x=np.array(data['best_x'], dtype=np.float64),
            best_f=float(data['best_f']),
            iteration=int(meta['iteration']),
            history=[float(h) for h in data['history']],
            n_evaluations=int(meta['n_evaluations']),
            elapsed_s=float(meta['elapsed_s']),
            rng=rng,
        )

    # ---------------------------------------------------------------- driver
    def run(
        self,
        checkpoint: Path | str | None = None,
        resume: bool = False,
        callback: Callback | None = None,
        progress: bool = False,
    ) -> CuckooResult:
        """Run the search from the seed, or resume it from a checkpoint.

        Parameters
        ----------
        checkpoint : path, optional
            ``.npz`` file rewritten atomically (temporary file + ``os.replace``) after the
            initial population and after every iteration with the full state: nests, costs,
            best, iteration, history, evaluation count, elapsed time, the generator's
            ``bit_generator.state``, settings and bounds.
        resume : bool
            Load ``checkpoint`` and continue from it. Settings and bounds must equal the
            checkpoint's (``CheckpointMismatchError`` otherwise). The resumed run is
            bit-identical to an uninterrupted one (except ``wall_time_s``).
        callback : callable, optional
            ``callback(iteration, best_f, best_x)`` after every completed iteration (and for
            iteration 0, the initial population, unless resuming), after the checkpoint is
            written; an exception it raises aborts the run, leaving a resumable checkpoint.
        progress : bool
            Print a one-line progress indicator (iteration, best cost, evaluations) to stderr.

        Returns
        -------
        CuckooResult

        Raises
        ------
        ValueError
            ``resume=True`` without a checkpoint path, or an unreadable checkpoint.
        FileNotFoundError
            ``resume=True`` and the checkpoint does not exist.
        CheckpointMismatchError
            The checkpoint was written with other settings or bounds.

        """
        s = self.settings
        path = None if checkpoint is None else Path(checkpoint)
        if resume and path is None:
            raise ValueError('resume=True needs a checkpoint path, got checkpoint=None')
        t0 = time.perf_counter()

        def report(st: _State) -> None:
            if progress:
                sys.stderr.write(
                    f'\rcuckoo: iter {st.iteration}/{s.max_iter}  best {st.best_f:.6g}  '
                    f'evals {st.n_evaluations}'
                )
                sys.stderr.flush()
            if callback is not None:
                callback(st.iteration, st.best_f, st.best_x.copy())

        def save(st: _State) -> None:
            st.elapsed_s = base_elapsed + (time.perf_counter() - t0)
            if path is not None:
                self._save(st, path)

        if resume and path is not None:
            st = self._load(path)
            base_elapsed = st.elapsed_s
        else:
            base_elapsed = 0.0
            st = self._initial_state()
            save(st)
            report(st)
        try:
            while st.iteration < s.max_iter and not st.best_f <= s.tol:
                self._iterate(st)
                save(st)
                report(st)
        finally:
            if progress:
                sys.stderr.write('\n')
                sys.stderr.flush()
        st.elapsed_s = base_elapsed + (time.perf_counter() - t0)
        return CuckooResult(
            best_x=tuple(float(v) for v in st.best_x),
            best_f=float(st.best_f),
            history=tuple(st.history),
            n_evaluations=st.n_evaluations,
            iterations=st.iteration,
            stopped_by='tol' if st.best_f <= s.tol else 'max_iter',
            wall_time_s=st.elapsed_s,
            settings=s,
            bounds=self.bounds,
        )
