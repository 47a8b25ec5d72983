"""Configuration and result types of the cuckoo search: settings, search box, outcome."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from numbers import Integral, Real
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ['Bounds', 'CuckooResult', 'CuckooSettings', 'FloatArray']

FloatArray = NDArray[np.float64]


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
