"""Search space of ``scripts/tune``: default bounds, bound overrides and the CSA box.

The tuned controllers are the paper's fuzzy family
(:func:`fost_controller.registry.fuzzy_names`); their 18 decision variables are the
per-joint gains ``kp1, kd1, kupd1, kupi1, mu1, lam1, kp2, ...``
(:func:`fost_study.simulator.parameter_names`; fields
:data:`~fost_controller.core.gains.GAIN_FIELDS`).
``kp, kd, kupd, kupi`` (:data:`SCALE_FIELDS`) are searched as ``log10`` by default, the orders
``mu, lam`` linearly; IOSTFPID fixes ``mu = lam = 1`` (12 searched gains). The rationale of the
default bounds is in :mod:`fost_study.tuning` and :data:`BOUNDS_RATIONALE`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from fost_controller import registry
from fost_controller.core.gains import GAIN_FIELDS as FIELDS

from fost_study.tuning.errors import TuneError

__all__ = [
    'BASELINE_BOUNDS',
    'BASELINE_RATIONALE',
    'BOUNDS_RATIONALE',
    'BOUND_UNITS',
    'DEFAULT_BOUNDS',
    'FIELDS',
    'IOSTFPID_FIXED',
    'SCALE_FIELDS',
    'SEARCH_MAPPING',
    'SearchSpace',
    'baseline_box',
    'baseline_rationale',
    'build_space',
    'expand_population',
    'load_bounds_file',
    'natural_vector',
    'param_names',
    'parse_bound',
    'pow10',
]

#: The gains searched as log10 with ``gain_scale='log10'`` (scale factors spanning decades).
SCALE_FIELDS: tuple[str, ...] = FIELDS[:4]
#: The fractional orders (searched linearly).
ORDER_FIELDS: tuple[str, ...] = FIELDS[4:]

_FUZZY = registry.get(registry.fuzzy_names()[0])  # the family shares one gain schema
#: Default search bounds in natural units, the same for every joint (the fuzzy family's
#: registry spec; the rationale of each in :data:`BOUNDS_RATIONALE`).
DEFAULT_BOUNDS: dict[str, tuple[float, float]] = {
    g.name: g.search for g in _FUZZY.gains if g.search is not None}
BOUND_UNITS = {g.name: g.unit for g in _FUZZY.gains}
BOUNDS_RATIONALE = {g.name: g.rationale for g in _FUZZY.gains}
#: Fixed orders of IOSTFPID (its controller forces mu = lam = 1; its spec's ``fixed``).
IOSTFPID_FIXED = dict(registry.get('iostfpid').fixed)


def _baseline_table(attr: str) -> dict[str, dict[str, Any]]:
    return {s.name: {g.name: getattr(g, attr) for g in s.gains}
            for s in registry.specs() if s.family == 'baseline'}


#: The baselines' search box per field, natural units, log10-searched, the same for every
#: joint (their registry specs'): the one box of ``scripts/tune`` (:mod:`.baselines`, the
#: shipped records) and the campaign. A baseline registered later is read from the registry
#: (:func:`baseline_box`).
BASELINE_BOUNDS: dict[str, dict[str, tuple[float, float]]] = _baseline_table('search')
#: Why each baseline bound is where it is (per controller and field).
BASELINE_RATIONALE: dict[str, dict[str, str]] = _baseline_table('rationale')


def baseline_box(controller: str) -> dict[str, tuple[float, float]]:
    """Search box of baseline ``controller`` (:data:`BASELINE_BOUNDS`, else its spec's)."""
    if controller in BASELINE_BOUNDS:
        return BASELINE_BOUNDS[controller]
    spec = registry.get(controller)
    return {g.name: g.search for g in spec.gains if g.search is not None}


def baseline_rationale(controller: str) -> dict[str, str]:
    """Why each bound of :func:`baseline_box` is where it is."""
    if controller in BASELINE_RATIONALE:
        return BASELINE_RATIONALE[controller]
    return {g.name: g.rationale for g in registry.get(controller).gains}


def _is_baseline(controller: str) -> bool:
    return controller in registry.baseline_names()


def param_names(controller: str = 'fostfpid') -> tuple[str, ...]:
    """Return the flat-vector names (fuzzy: the 18 ``kp1, kd1, kupd1, kupi1, mu1, lam1, ...``).

    A baseline's are ``<field><joint>`` over its spec's fields (pid ``kp1, ki1, kd1, tf1, kp2,
    ...``), the simulator's layout.
    """
    from fost_study.simulator import parameter_names

    if _is_baseline(controller):
        names = tuple(parameter_names(controller))
        fields = registry.get(controller).fields
        expected = tuple(f'{f}{j + 1}' for j in range(3) for f in fields)
        if names != expected:
            raise RuntimeError(f'unexpected simulator.parameter_names({controller!r}): {names}')
        return names
    names = tuple(parameter_names())
    expected = tuple(f'{f}{j + 1}' for j in range(3) for f in FIELDS)
    if names != expected:  # the layout this script's YAML writer assumes
        raise RuntimeError(f'unexpected simulator.parameter_names(): {names}')
    return names


def _canonical(name: str) -> list[str]:
    """Names of the 18-vector a bound name refers to (``kp`` -> kp1..kp3, ``lambda2`` -> lam2)."""
    raw = name.strip()
    base, joint = raw.rstrip('0123456789'), raw[len(raw.rstrip('0123456789')):]
    if base == 'lambda':
        base = 'lam'
    if base not in FIELDS or (joint and joint not in ('1', '2', '3')):
        valid = ', '.join(FIELDS + ('lambda',))
        raise TuneError(
            f'unknown bound name {name!r}: use a field for all joints ({valid}) or a joint '
            'parameter such as kp1, kd2, lambda3 (joints 1-3)'
        )
    return [f'{base}{joint}'] if joint else [f'{base}{j}' for j in (1, 2, 3)]


def _as_float(text: Any, what: str) -> float:
    if isinstance(text, bool):
        raise TuneError(f'{what}: {text!r} is not a number')
    try:
        v = float(text)
    except (TypeError, ValueError):
        raise TuneError(f'{what}: {text!r} is not a number') from None
    if not math.isfinite(v):
        raise TuneError(f'{what}: {text!r} is not a finite number')
    return v


def parse_bound(spec: str) -> tuple[str, float, float]:
    """Parse ``name=lo:hi`` (natural units) into ``(name, lo, hi)``; TuneError if malformed."""
    if '=' not in spec or ':' not in spec.split('=', 1)[1]:
        raise TuneError(f'--bound {spec!r}: expected NAME=LO:HI, e.g. kp=10:1e5 or kd2=0.01:100')
    name, rng = spec.split('=', 1)
    lo_text, hi_text = rng.split(':', 1)
    lo = _as_float(lo_text, f'--bound {spec!r} lower bound')
    hi = _as_float(hi_text, f'--bound {spec!r} upper bound')
    return name.strip(), lo, hi


def load_bounds_file(path: Path) -> list[tuple[str, float, float]]:
    """Read ``name: [lo, hi]`` entries (optionally under ``bounds:``) from a YAML/JSON file."""
    import yaml

    try:
        doc = yaml.safe_load(path.read_text(encoding='utf8'))
    except OSError as exc:
        raise TuneError(f'--bounds {str(path)!r}: cannot read the file ({exc.strerror})') from None
    except yaml.YAMLError as exc:
        raise TuneError(f'--bounds {str(path)!r}: not valid YAML ({exc})') from None
    if isinstance(doc, dict) and isinstance(doc.get('bounds'), dict):
        doc = doc['bounds']
    if not isinstance(doc, dict) or not doc:
        raise TuneError(
            f'--bounds {str(path)!r}: expected a mapping name: [lo, hi], e.g. "kp: [10.0, 1e5]"'
        )
    out = []
    for name, value in doc.items():
        if isinstance(value, dict) and {'lower', 'upper'} <= set(value):
            value = [value['lower'], value['upper']]
        if not isinstance(value, (list, tuple)) or len(value) != 2:
            raise TuneError(f'--bounds {str(path)!r}: {name!r} must be [lo, hi], got {value!r}')
        what = f'--bounds {str(path)!r} entry {name!r}'
        out.append((str(name), _as_float(value[0], what), _as_float(value[1], what)))
    return out


@dataclass(frozen=True)
class SearchSpace:
    """Mapping between the CSA's box and the simulator's 18-vector.

    Attributes
    ----------
    controller : str
    gain_scale : {'log10', 'linear'}
        How kp, kd, kupd, kupi are searched.
    bounds : dict
        ``{name18: (lo, hi)}`` in natural units for the searched entries.
    fixed : dict
        ``{name18: value}`` for entries not searched (IOSTFPID's mu, lam = 1).

    """

    controller: str
    gain_scale: str
    bounds: dict[str, tuple[float, float]]
    fixed: dict[str, float]

    @property
    def searched(self) -> tuple[str, ...]:
        """Searched 18-vector names, in vector order."""
        return tuple(n for n in param_names(self.controller) if n in self.bounds)

    def is_log(self, name: str) -> bool:
        """Whether ``name`` (a flat-vector name) is searched as log10 (baselines: all)."""
        if _is_baseline(self.controller):
            return self.gain_scale == 'log10'
        return self.gain_scale == 'log10' and name.rstrip('123') in SCALE_FIELDS

    def csa_bounds(self) -> Any:
        """Return the CSA :class:`Bounds` (log10 of the gains when ``gain_scale='log10'``)."""
        from fost_study.cuckoo_search import Bounds

        names, lo, hi = [], [], []
        for n in self.searched:
            a, b = self.bounds[n]
            if self.is_log(n):
                names.append(f'log10_{n}')
                lo.append(math.log10(a))
                hi.append(math.log10(b))
            else:
                names.append(n)
                lo.append(a)
                hi.append(b)
        return Bounds(tuple(names), tuple(lo), tuple(hi))

    def transform(self) -> tuple[tuple[int, ...], tuple[bool, ...], tuple[float, ...]]:
        """``(columns, log_mask, base)``: 18-vector index and log flag per CSA column, base x."""
        names = param_names(self.controller)
        cols = tuple(names.index(n) for n in self.searched)
        logs = tuple(self.is_log(n) for n in self.searched)
        base = tuple(self.fixed.get(n, 0.0) for n in names)
        return cols, logs, base

    def coordinates(self, x18: Sequence[float]) -> np.ndarray:
        """Search-box point of the 18-vector ``x18`` (log10 where searched so).

        Raises ValueError when a searched entry is outside its bounds.
        """
        names = param_names(self.controller)
        z = []
        for n in self.searched:
            v = float(x18[names.index(n)])
            lo, hi = self.bounds[n]
            if not lo <= v <= hi:
                raise ValueError(f'start gain {n} = {v!r} is outside the box [{lo!r}, {hi!r}] '
                                 '(widen it with --bound)')
            z.append(math.log10(v) if self.is_log(n) else v)
        return np.array(z)

    def to_vector(self, z: Sequence[float]) -> np.ndarray:
        """18-vector (natural units) of a CSA point."""
        return expand_population(np.asarray(z, dtype=np.float64)[None, :],
                                 *self.transform())[0]

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly description (natural units, scale, units, rationale)."""
        entries = {}
        baseline = _is_baseline(self.controller)
        units = {g.name: g.unit for g in registry.get(self.controller).gains}
        for n in param_names(self.controller):
            field = n.rstrip('123')
            if n in self.fixed:
                entries[n] = {'scale': 'fixed', 'value': self.fixed[n], 'unit': units[field],
                              'reason': registry.get(self.controller).fixed_reason}
            else:
                lo, hi = self.bounds[n]
                entries[n] = {'lower': lo, 'upper': hi,
                              'scale': 'log10' if self.is_log(n) else 'linear',
                              'unit': units[field]}
                if baseline:
                    entries[n]['reason'] = baseline_rationale(self.controller)[field]
        return entries


def build_space(controller: str, overrides: Sequence[tuple[str, float, float]] = (),
                gain_scale: str = 'log10') -> SearchSpace:
    """Default bounds of ``controller`` with ``overrides`` (``(name, lo, hi)``) applied in order.

    Raises
    ------
    TuneError
        Unknown name, ``lo >= hi``, a range outside the gain's valid range (``[0, GAIN_MAX]``,
        ``> 0`` on the log10 scale; orders in ``[0, 1]``) or a fixed IOSTFPID order.

    """
    from fost_controller.core.controllers import GAIN_MAX

    if _is_baseline(controller):
        if overrides:
            raise TuneError(f'bound overrides are not supported for the baseline {controller!r}')
        if gain_scale not in ('log10', 'linear'):
            raise TuneError(f"--gain-scale {gain_scale!r}: choose 'log10' or 'linear'")
        bb = baseline_box(controller)
        return SearchSpace(controller, gain_scale,
                           {n: bb[n.rstrip('123')] for n in param_names(controller)}, {})
    if controller not in registry.fuzzy_names():
        raise TuneError(f'unknown controller {controller!r}; choose one of '
                        f'{registry.names()}')
    if gain_scale not in ('log10', 'linear'):
        raise TuneError(f"--gain-scale {gain_scale!r}: choose 'log10' or 'linear'")
    fixed: dict[str, float] = {}
    bounds: dict[str, tuple[float, float]] = {}
    spec_fixed = registry.get(controller).fixed
    for n in param_names():
        field = n.rstrip('123')
        if field in spec_fixed:
            fixed[n] = spec_fixed[field]
        else:
            bounds[n] = DEFAULT_BOUNDS[field]
    for name, lo, hi in overrides:
        targets = _canonical(name)
        for n in targets:
            if n in fixed:
                raise TuneError(
                    f'bound {name!r}: {n} is fixed to {fixed[n]:g} for {controller} and is not '
                    'searched'
                )
        field = targets[0].rstrip('123')
        if not lo < hi:
            raise TuneError(f'bound {name!r}: lower {lo!r} must be < upper {hi!r}')
        if field in SCALE_FIELDS:
            if gain_scale == 'log10' and lo <= 0.0:
                raise TuneError(
                    f'bound {name!r}: lower {lo!r} must be > 0 when gains are searched as log10 '
                    '(or use --gain-scale linear)'
                )
            if lo < 0.0 or hi > GAIN_MAX:
                raise TuneError(
                    f'bound {name!r}: [{lo!r}, {hi!r}] is outside the valid gain range '
                    f'[0, {GAIN_MAX:g}]'
                )
        elif lo < 0.0 or hi > 1.0:
            raise TuneError(
                f'bound {name!r}: [{lo!r}, {hi!r}] is outside the valid order range [0, 1]'
            )
        for n in targets:
            bounds[n] = (lo, hi)
    return SearchSpace(controller, gain_scale, bounds, fixed)



#: How a log10 coordinate becomes a gain (recorded with every tuning): ``pow10``.
SEARCH_MAPPING = 'pow10 = pow_pos(10, z): correctly rounded, the same bits on every CPU'


def pow10(Z: np.ndarray) -> np.ndarray:
    """Return ``10 ** Z`` element-wise, correctly rounded and the same on every CPU.

    numpy's ``power`` rounds differently with its AVX-512 loops than without, and glibc's
    ``pow`` is not correctly rounded everywhere either; on the chaotic tuning objective one
    ulp of one gain sends a search elsewhere, so a seed searched on an Intel and on an AMD
    machine ended in different optima.
    :func:`fost_controller.core.kernels_exact.pow_pos` (double-double,
    equal to :func:`fost_controller.core.exact.pow_exact`) gives the same bits everywhere; about
    1 us a value (a generation of 90 x 18 values: 2 ms).
    """
    from fost_controller.core.kernels_exact import pow_pos

    Z = np.asarray(Z, dtype=np.float64)
    flat = [pow_pos(10.0, z) for z in Z.ravel().tolist()]
    return np.array(flat, dtype=np.float64).reshape(Z.shape)


def expand_population(Z: np.ndarray, columns: Sequence[int], log_mask: Sequence[bool],
                      base: Sequence[float]) -> np.ndarray:
    """Return the (P, 18) natural-unit matrix of a (P, d) CSA population.

    ``X[:, columns[i]] = 10**Z[:, i]`` (:func:`pow10`) where ``log_mask[i]``, else ``Z[:, i]``;
    the other entries of X are ``base`` (IOSTFPID's fixed orders).
    """
    Z = np.atleast_2d(np.asarray(Z, dtype=np.float64))
    X = np.tile(np.asarray(base, dtype=np.float64), (Z.shape[0], 1))
    mask = np.asarray(log_mask, dtype=bool)
    vals = np.where(mask, pow10(np.where(mask, Z, 0.0)), Z)
    X[:, list(columns)] = vals
    return X


def natural_vector(space: SearchSpace, z: Sequence[float]) -> np.ndarray:
    """18-vector of a CSA point, clipped into the natural-unit bounds (as the objective does)."""
    x = space.to_vector(z)
    for i, n in enumerate(param_names(space.controller)):
        if n in space.bounds:
            lo, hi = space.bounds[n]
            x[i] = min(max(x[i], lo), hi)
    return x

