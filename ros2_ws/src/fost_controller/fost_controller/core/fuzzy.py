"""Two-input Mamdani fuzzy layers of the FOSTFPID controller (Section 5.4, Tables 1-3).

Both layers take ``E = sat(kp e)`` and ``DE = sat(kd D^mu e)`` on the input universe
``[-1, 1]`` with seven Gaussian MFs each (:data:`TERMS_IN`). Layer I (Table 2) outputs
``U`` on ``[-1, 1]`` with the seven terms of :data:`TERMS_IN`; layer II (Table 3, the
self-tuning block) outputs ``alpha`` on ``[0, 1]`` with the seven terms of :data:`TERMS_OUT`.

Inference (the project's reading of the paper, ``design/paper-notes.md``):

* MFs: Gaussian ``mu_k(x) = exp(-(x - c_k)^2 / (2 sigma^2))`` with ``n_terms`` centres evenly
  spaced over the universe and ``sigma = spacing / (2 sqrt(2 ln 2))``, so neighbours cross at
  membership 0.5 (the MF figures are lost; this is the conventional layout);
* rule strength ``w_r = min(mu_E, mu_DE)`` (AND = min), implication ``min(w_r, mu_k(y))``,
  aggregation ``max`` over rules, centroid defuzzification
  ``y* = sum_j y_j m(y_j) / sum_j m(y_j)`` over ``n_points`` (101, MATLAB's default) evenly
  spaced points of the output universe (a discrete sum, not an integral);
* for speed, ``max_r min(w_r, mu_{k(r)}(y)) = max_k min(s_k, mu_k(y))`` with
  ``s_k = max_{r -> k} w_r``: the 49 rules are reduced to 7 term strengths first;
* inputs outside the universe are saturated to it; if every strength is 0 (impossible with
  Gaussians, guarded anyway) the output is the centre of the output universe.

Every number is the same on every CPU (:mod:`.exact`): the output-MF tables come from
:func:`~.exact.exp_exact` (correctly rounded, cached per configuration), input memberships from
:func:`~.exact.exp_fast` (the bits of the kernels' scalar ``exp``), and the centroid sums use
numpy's element-wise products and fixed-order pairwise ``sum``, not BLAS (``@``).

Rule tables are given as printed (rows DE, columns E, order VN NM NS ZE PS PM VP), with the
extraction's look-alike Greek/Cyrillic letters written in ASCII. Table 3 spells its output
terms two ways; :data:`OUTPUT_ALIASES` maps Mudi-Pal's spelling onto Table 1's ordered set
``ZE < VS < SM = S < MD = SB < BM = MB < BG = B < VB``.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from numbers import Integral
from types import MappingProxyType
from typing import Any, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .exact import LN2, exp_exact, exp_fast

__all__ = [
    'LAYER1_CONFIG',
    'LAYER2_CONFIG',
    'OUTPUT_ALIASES',
    'RULES_LAYER1',
    'RULES_LAYER2',
    'RULE_INDEX_LAYER1',
    'RULE_INDEX_LAYER2',
    'TERMS_IN',
    'TERMS_OUT',
    'MamdaniConfig',
    'MamdaniLayer',
    'make_layer1',
    'make_layer2',
    'parse_rules',
]

#: Input terms (and layer-I output terms), Table 1, in order of their centres.
TERMS_IN: tuple[str, ...] = ('VN', 'NM', 'NS', 'ZE', 'PS', 'PM', 'VP')
#: Layer-II output terms, Table 1, in order of their centres.
TERMS_OUT: tuple[str, ...] = ('ZE', 'VS', 'SM', 'MD', 'BM', 'BG', 'VB')
#: Mudi-Pal spellings used in Table 3 -> Table 1 terms (paper-notes).
OUTPUT_ALIASES: Mapping[str, str] = MappingProxyType(
    {'S': 'SM', 'SB': 'MD', 'MB': 'BM', 'B': 'BG'}
)

#: Table 2 (layer I), rows DE = VN..VP, columns E = VN..VP, output U terms.
RULES_LAYER1: tuple[tuple[str, ...], ...] = (
    ('VN', 'VN', 'VN', 'NM', 'NS', 'NS', 'ZE'),  # DE = VN
    ('VN', 'NM', 'NM', 'NM', 'NS', 'ZE', 'PS'),  # DE = NM
    ('VN', 'NM', 'NS', 'NS', 'ZE', 'PS', 'PM'),  # DE = NS
    ('VN', 'NM', 'NS', 'ZE', 'PS', 'PM', 'VP'),  # DE = ZE
    ('NM', 'NS', 'ZE', 'PS', 'PS', 'PM', 'VP'),  # DE = PS
    ('NS', 'ZE', 'PS', 'PM', 'PM', 'PM', 'VP'),  # DE = PM
    ('ZE', 'PS', 'PS', 'PM', 'VP', 'VP', 'VP'),  # DE = VP
)

#: Table 3 (layer II, self-tuning), rows DE = VN..VP, columns E = VN..VP, output alpha terms,
#: spelled as printed (mixing Table 1 and Mudi-Pal names, see :data:`OUTPUT_ALIASES`).
RULES_LAYER2: tuple[tuple[str, ...], ...] = (
    ('VB', 'BG', 'MB', 'SB', 'VS', 'ZE', 'ZE'),  # DE = VN
    ('BG', 'BG', 'BM', 'SM', 'S', 'VS', 'ZE'),  # DE = NM
    ('BM', 'BM', 'MD', 'VS', 'SB', 'S', 'VS'),  # DE = NS
    ('SB', 'SM', 'VS', 'ZE', 'VS', 'S', 'SB'),  # DE = ZE
    ('VS', 'SM', 'SB', 'VS', 'SB', 'MB', 'MB'),  # DE = PS
    ('ZE', 'VS', 'S', 'SB', 'MB', 'B', 'B'),  # DE = PM
    ('ZE', 'ZE', 'VS', 'S', 'MB', 'B', 'VB'),  # DE = VP
)


def parse_rules(
    table: Sequence[Sequence[str]],
    terms: Sequence[str],
    aliases: Mapping[str, str] | None = None,
) -> NDArray[np.int64]:
    """Turn a square table of term names into output-term indices, shape (T, T).

    ``table[b][a]`` is the output term for ``DE`` term ``b`` and ``E`` term ``a``; the result
    holds its index into ``terms`` (after mapping through ``aliases``). Raises ``ValueError`` on
    a wrong shape or an unknown term.
    """
    aliases = {} if aliases is None else dict(aliases)
    n = len(terms)
    index = {t: k for k, t in enumerate(terms)}
    rows = list(table)
    if len(rows) != n or any(len(row) != n for row in rows):
        raise ValueError(
            f'rule table must be {n}x{n} (rows DE, columns E), got {[len(row) for row in rows]}'
        )
    out = np.empty((n, n), dtype=np.int64)
    for b, row in enumerate(rows):
        for a, name in enumerate(row):
            key = aliases.get(str(name).strip().upper(), str(name).strip().upper())
            if key not in index:
                raise ValueError(
                    f'unknown output term {name!r} at rule (DE={b}, E={a}); '
                    f'valid terms: {tuple(terms)} and aliases {tuple(aliases)}'
                )
            out[b, a] = index[key]
    out.setflags(write=False)
    return out


#: Table 2 as indices into :data:`TERMS_IN` ``[DE term, E term]``.
RULE_INDEX_LAYER1: NDArray[np.int64] = parse_rules(RULES_LAYER1, TERMS_IN)
#: Table 3 as indices into :data:`TERMS_OUT` ``[DE term, E term]``.
RULE_INDEX_LAYER2: NDArray[np.int64] = parse_rules(RULES_LAYER2, TERMS_OUT, OUTPUT_ALIASES)

_CHOICES = {
    'mf': ('gaussian',),
    'and_op': ('min',),
    'implication': ('min',),
    'aggregation': ('max',),
    'defuzzification': ('centroid',),
}


def _universe(value: object, name: str) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in cast('Iterable[Any]', value))  # not iterable: TypeError
    except (TypeError, ValueError):
        raise ValueError(
            f'{name} must be a pair (lo, hi) of finite floats with lo < hi, got {value!r}'
        ) from None
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise ValueError(
            f'{name} must be a pair (lo, hi) of finite floats with lo < hi, got {value!r}'
        )
    return lo, hi


def _crossing_sigma(lo: float, hi: float, n_terms: int) -> float:
    """Sigma such that neighbouring Gaussians (centre spacing ``(hi-lo)/(n-1)``) cross at 0.5.

    ``ln 2`` is the correctly rounded constant :data:`~.exact.LN2` (what ``math.log(2.0)``
    returns, without depending on the libm build); ``sqrt`` is correctly rounded everywhere.
    """
    spacing = (hi - lo) / (n_terms - 1)
    return spacing / (2.0 * math.sqrt(2.0 * LN2))


@dataclass(frozen=True)
class MamdaniConfig:
    """Configuration of one two-input Mamdani layer.

    Parameters
    ----------
    universe_in : (float, float)
        Universe ``(lo, hi)`` of both inputs ``E`` and ``DE`` (dimensionless); inputs are
        saturated to it. Default ``(-1, 1)``.
    universe_out : (float, float)
        Output universe: ``(-1, 1)`` for layer I (default), ``(0, 1)`` for layer II.
    n_terms : int
        Gaussian MFs per variable, centres evenly spaced including both ends; must match the
        rule table (7). At least 2.
    n_points : int
        Output grid points for the discrete centroid (101, MATLAB's default). At least 2.
    mf, and_op, implication, aggregation, defuzzification : str
        Recorded choices; only ``'gaussian'``, ``'min'``, ``'min'``, ``'max'``, ``'centroid'``
        are implemented (the paper's Section 5.4).

    Notes
    -----
    ``sigma = spacing / (2 sqrt(2 ln 2))`` on each universe, so neighbouring MFs cross at 0.5.

    """

    universe_in: tuple[float, float] = (-1.0, 1.0)
    universe_out: tuple[float, float] = (-1.0, 1.0)
    n_terms: int = 7
    n_points: int = 101
    mf: str = 'gaussian'
    and_op: str = 'min'
    implication: str = 'min'
    aggregation: str = 'max'
    defuzzification: str = 'centroid'

    def __post_init__(self) -> None:
        object.__setattr__(self, 'universe_in', _universe(self.universe_in, 'universe_in'))
        object.__setattr__(self, 'universe_out', _universe(self.universe_out, 'universe_out'))
        for name in ('n_terms', 'n_points'):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, Integral) or value < 2:
                raise ValueError(f'{name} must be an integer >= 2, got {value!r}')
            object.__setattr__(self, name, int(value))
        for name, allowed in _CHOICES.items():
            value = getattr(self, name)
            if value not in allowed:
                raise ValueError(f'{name} must be one of {allowed}, got {value!r}')

    @property
    def centres_in(self) -> NDArray[np.float64]:
        """Input MF centres, shape (n_terms,)."""
        return np.linspace(self.universe_in[0], self.universe_in[1], self.n_terms)

    @property
    def centres_out(self) -> NDArray[np.float64]:
        """Output MF centres, shape (n_terms,)."""
        return np.linspace(self.universe_out[0], self.universe_out[1], self.n_terms)

    @property
    def sigma_in(self) -> float:
        """Standard deviation of the Gaussian input MFs."""
        return _crossing_sigma(*self.universe_in, self.n_terms)

    @property
    def sigma_out(self) -> float:
        """Standard deviation of the Gaussian output MFs."""
        return _crossing_sigma(*self.universe_out, self.n_terms)

    @property
    def grid(self) -> NDArray[np.float64]:
        """Output grid, shape (n_points,)."""
        return np.linspace(self.universe_out[0], self.universe_out[1], self.n_points)


#: Default layer-I configuration (output U on [-1, 1]).
LAYER1_CONFIG = MamdaniConfig(universe_out=(-1.0, 1.0))
#: Default layer-II configuration (output alpha on [0, 1]).
LAYER2_CONFIG = MamdaniConfig(universe_out=(0.0, 1.0))


def _gauss_k(sigma: float) -> float:
    """``k = 1 / (2 sigma^2)`` of ``exp(-(x - c)^2 k)``, from IEEE products (no libm ``pow``)."""
    return 1.0 / (2.0 * (sigma * sigma))


def _gauss(x: NDArray[np.float64], c: NDArray[np.float64], k: float) -> NDArray[np.float64]:
    """Per-step Gaussian memberships ``exp(-(x - c)^2 k)`` via :func:`~.exact.exp_fast`."""
    d = x - c
    return exp_fast(-(d * d) * k)


@functools.lru_cache(maxsize=64)
def _output_mfs(universe_out: tuple[float, float], n_terms: int, n_points: int) -> NDArray:
    """Output-MF table ``mu_k(y_j) = exp(-(y_j - c_k)^2 / (2 sigma^2))``, shape (T, M), read-only.

    ``exp`` is :func:`~.exact.exp_exact` (correctly rounded, the same on every CPU; numpy's
    ``np.exp`` rounds differently on AVX-512 and AVX2/SSE machines). It costs ~50 us per entry,
    so the table is cached per ``(universe_out, n_terms, n_points)``; controllers built again
    with the same configuration (the tuner builds thousands) reuse it.
    """
    lo, hi = universe_out
    grid = np.linspace(lo, hi, n_points)
    centres = np.linspace(lo, hi, n_terms)
    k = _gauss_k(_crossing_sigma(lo, hi, n_terms))
    d = grid[None, :] - centres[:, None]
    table = exp_exact(-(d * d) * k)
    table.setflags(write=False)
    return table


class MamdaniLayer:
    """A two-input Mamdani layer as data: its MF tables, its rules and a numpy evaluator.

    Parameters
    ----------
    config : MamdaniConfig
        Universes, MF count and grid size.
    rules : array_like of int, shape (T, T)
        ``rules[b, a]`` = index of the output term fired by DE term ``b`` and E term ``a``
        (see :func:`parse_rules`, :data:`RULE_INDEX_LAYER1`, :data:`RULE_INDEX_LAYER2`).

    Attributes
    ----------
    centres_in : ndarray (T,)
        Input MF centres (shared by E and DE).
    sigma_in : float
        Input MF standard deviation; ``k_in = 1 / (2 sigma_in^2)``.
    grid : ndarray (M,)
        Output grid.
    mf_out : ndarray (T, M)
        Output MFs on the grid.
    rules : ndarray (T, T) int64
        Rule -> output-term index.
    centre_out : float
        Centre of the output universe (fallback output).

    """

    def __init__(self, config: MamdaniConfig, rules: ArrayLike) -> None:
        if not isinstance(config, MamdaniConfig):
            raise ValueError(f'config must be a MamdaniConfig, got {type(config).__name__}')
        t = config.n_terms
        rules_arr = np.asarray(rules)
        if rules_arr.shape != (t, t) or not np.issubdtype(rules_arr.dtype, np.integer):
            raise ValueError(
                f'rules must be an integer array of shape ({t}, {t}), got '
                f'{rules_arr.dtype} {rules_arr.shape}'
            )
        if rules_arr.min() < 0 or rules_arr.max() >= t:
            raise ValueError(f'rules entries must be output-term indices in [0, {t - 1}]')
        self.config = config
        self.rules = np.array(rules_arr, dtype=np.int64)
        self.centres_in = config.centres_in
        self.sigma_in = config.sigma_in
        self.k_in = _gauss_k(self.sigma_in)
        self.grid = config.grid
        self.centres_out = config.centres_out
        self.sigma_out = config.sigma_out
        self.mf_out = _output_mfs(config.universe_out, t, config.n_points)
        self.centre_out = 0.5 * (config.universe_out[0] + config.universe_out[1])
        self._flat_rules = self.rules.ravel()
        self._term_rules = [np.flatnonzero(self._flat_rules == k) for k in range(t)]
        for arr in (self.rules, self.centres_in, self.grid, self.centres_out, self.mf_out):
            arr.setflags(write=False)

    @property
    def universe_in(self) -> tuple[float, float]:
        """Input universe ``(lo, hi)``."""
        return self.config.universe_in

    @property
    def universe_out(self) -> tuple[float, float]:
        """Output universe ``(lo, hi)``."""
        return self.config.universe_out

    def memberships(self, x: ArrayLike) -> NDArray[np.float64]:
        """Input memberships of ``x`` (saturated to the universe), shape ``x.shape + (T,)``."""
        xa = np.clip(np.asarray(x, dtype=np.float64), *self.config.universe_in)
        return _gauss(xa[..., None], self.centres_in, self.k_in)

    def term_strengths(self, e: ArrayLike, de: ArrayLike) -> NDArray[np.float64]:
        """Output-term strengths ``s_k = max_{r -> k} min(mu_E, mu_DE)``, shape ``S + (T,)``."""
        ea, dea = np.broadcast_arrays(
            np.asarray(e, dtype=np.float64), np.asarray(de, dtype=np.float64)
        )
        mu = self.memberships(np.stack([ea, dea]))  # one exp_fast call for both inputs
        mu_e, mu_de = mu[0], mu[1]
        t = self.config.n_terms
        fire = np.minimum(mu_de[..., :, None], mu_e[..., None, :]).reshape(
            mu_e.shape[:-1] + (t * t,)
        )
        strengths = np.zeros(mu_e.shape, dtype=np.float64)
        for k, idx in enumerate(self._term_rules):
            if idx.size:
                strengths[..., k] = fire[..., idx].max(axis=-1)
        return strengths

    def aggregate(self, e: ArrayLike, de: ArrayLike) -> NDArray[np.float64]:
        """Return the aggregated output MF ``max_k min(s_k, mu_k(y))`` on the grid, S + (M,)."""
        s = self.term_strengths(e, de)
        return np.max(np.minimum(s[..., :, None], self.mf_out), axis=-2)

    def evaluate(self, e: ArrayLike, de: ArrayLike) -> NDArray[np.float64] | float:
        """Crisp output for inputs ``E`` and ``DE`` (broadcast together); numpy reference.

        Inputs are saturated to the input universe; NaN raises ``ValueError`` naming the
        argument. Returns a float for scalar inputs, else an array of the broadcast shape.
        """
        ea = np.asarray(e, dtype=np.float64)
        dea = np.asarray(de, dtype=np.float64)
        if np.isnan(ea).any():
            raise ValueError('E must not contain NaN')
        if np.isnan(dea).any():
            raise ValueError('DE must not contain NaN')
        agg = self.aggregate(ea, dea)
        den = agg.sum(axis=-1)
        num = (agg * self.grid).sum(axis=-1)  # not ``agg @ grid``: BLAS sums CPU-dependently
        safe = np.where(den > 0.0, den, 1.0)
        out = np.where(den > 0.0, num / safe, self.centre_out)
        if out.ndim == 0:
            return float(out)
        return out


def make_layer1(config: MamdaniConfig | None = None) -> MamdaniLayer:
    """Layer I (Table 2): output ``U`` on ``config.universe_out`` (default [-1, 1])."""
    return MamdaniLayer(LAYER1_CONFIG if config is None else config, RULE_INDEX_LAYER1)


def make_layer2(config: MamdaniConfig | None = None) -> MamdaniLayer:
    """Layer II (Table 3): output ``alpha`` on ``config.universe_out`` (default [0, 1])."""
    return MamdaniLayer(LAYER2_CONFIG if config is None else config, RULE_INDEX_LAYER2)
