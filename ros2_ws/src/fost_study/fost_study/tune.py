"""Cuckoo-search tuning of one controller's gains (``scripts/tune``).

The search minimises the tracking OBF (eqs. 46-47, ``OBF = 0.999 IAE + 0.001 IACCO``) of
``fost_study.simulator.make_objective(controller, case)`` with
``fost_study.cuckoo_search.CuckooSearch`` (Yang & Deb 2009; defaults: the paper's Table 4,
25 nests, pa 0.25, beta 1.5, 100 iterations, tol 1e-9; two population evaluations per
iteration, ``25 * (1 + 2 * 100) = 5025`` episodes). Populations are split over ``--workers``
(default ``os.cpu_count()``) through a ``concurrent.futures.ThreadPoolExecutor``: the fused
episode kernel is ``@njit(nogil=True)``, so threads run the episodes in parallel
(``--executor process`` uses a ``ProcessPoolExecutor`` instead). The result does not depend on
the executor or the worker count (the cost of a candidate does not depend on its batch).

Search space
------------
Decision variables are the 18 per-joint gains ``kp1, kd1, kupd1, kupi1, mu1, lam1, kp2, ...``
(:func:`~fost_study.simulator.parameter_names`). The four gains ``kp, kd, kupd, kupi``
are searched as ``log10(gain)`` (``--gain-scale log10``, the default): they act as scale
factors and their useful values span decades, so a uniform initial population and the Lévy
steps cover every decade alike. ``mu`` and ``lam`` are searched linearly. The bounds are always
given and reported in natural units; the checkpoint holds the search-space (log10) box.
IOSTFPID has ``mu = lam = 1`` fixed (its controller forces them), so its search has 12
dimensions; FOSTFPID and FOFPID have 18.

Default bounds (the same for every joint), from the physics of the loop
(``E = sat(kp e)``, ``DE = sat(kd D^mu e)``, ``u = alpha (kupd U + kupi I^lam U)``, U in [-1, 1],
applied torque clipped to 200 N·m, joint-1 gravity torque <= m g (3 l1 + 2 l2 + l3)
= 3.3 N·m, paper IAE ~1e-3 rad·s per link, i.e. a mean |e| ~1e-4 rad over 10 s):

* ``kp`` in [10, 1e5] 1/rad: E saturates for |e| > 1/kp; 1/kp from 0.1 rad (a soft loop) down
  to 1e-5 rad, a decade below the paper's mean error (a nearly relay-like loop).
* ``kd`` in [1e-3, 1e3] s^mu/rad: for error content at angular frequencies 1/(L h) = 10 rad/s
  to 1/h = 1000 rad/s, ``D^mu e ~ omega^mu e``, so DE is graded on the same scale as E for
  kd ~ kp / omega^mu; six decades around that, with kd << kp allowed (derivative term off).
* ``kupd`` in [0.1, 200] N·m: ``kupd`` is the largest torque of the proportional path
  (|U| <= 1); more than the 200 N·m limit only steepens the slope, which kp already does.
  0.1 N·m lets the integral path carry the load alone.
* ``kupi`` in [1, 2000] N·m/s^lam: the short-memory integral of a constant U is
  ``U (L h)^lam / Gamma(1 + lam)``, 0.1 U to U, so ``kupi`` up to 2000 can reach the 200 N·m
  limit even with lam = 1. The lower end, 1, leaves the integral path nearly off (the
  proportional path alone can carry joint 1's <= 3.3 N·m gravity torque).

Layer II's ``alpha`` (0.151 at E = DE = 0, range 0.076-0.924) scales the output of FOSTFPID
and IOSTFPID, so near zero error they command ~1/6 of ``kupd U + kupi I``. Widening kupd and
kupi tenfold for FOSTFPID was tried and did worse at the paper's budget (``docs/results.md``).
* ``mu``, ``lam`` in [0.01, 0.99] (fractional controllers only): the open interval (0, 1) of
  the paper, kept clear of 0 (no derivative / no integral) and 1 (the integer-order
  IOSTFPID).

``--bounds FILE.yaml`` (a mapping ``name: [lo, hi]``, optionally under a top-level ``bounds``
key) and repeated ``--bound name=lo:hi`` override them, the file first. A name is a field for
all joints (``kp``, ``lam`` or ``lambda``) or one joint's parameter (``kp1``, ``lambda3``).

Outputs
-------
* ``--out FILE.yaml``: a ``controller_node`` parameters file
  (``fost_controller: ros__parameters: controller_type, h, memory, effort_limit,
  joint1: {kp, kd, kupd, kupi, mu, lambda}, ...``; doubles always with a decimal point).
* ``--record FILE.json`` (default: ``FILE.json`` beside the YAML): bounds (natural units and
  scale), search space, seed, settings, case, convergence history (best OBF after each
  iteration), the best gains with their per-link IAE / IACCO / OBF re-simulated with
  ``simulate(engine='kernel')``, wall time, evaluations, evaluations/s, executor and workers,
  machine (cpu count, load), project revision (``git describe``) and the command line.
* ``--checkpoint FILE.npz`` is rewritten after every iteration (``FILE.npz.tune.json`` beside it
  records the controller and case); ``--resume`` continues it bit-identically.
  ``--stop-after K`` stops after iteration K, leaving the checkpoint (exit status 3).
* ``--apply NODE`` pushes the tuned gains to a running controller node with
  ``AsyncParameterClient.set_parameters_atomically`` and reports, per parameter, whether it
  was set (value read back) or why not.

Exit status: 0 done, 1 ``--apply`` failed, 2 bad arguments or input files, 3 stopped by
``--stop-after``, 130 interrupted (Ctrl-C; resumable when checkpointing).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shlex
import sys
import textwrap
import time
from collections.abc import Mapping, Sequence
from concurrent.futures import Executor, ProcessPoolExecutor, ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from fost_study.provenance import machine, revision

CONTROLLERS = ('fostfpid', 'fofpid', 'iostfpid')
#: Per-joint fields, in the order of the 18-vector (simulator.GAIN_FIELDS).
FIELDS = ('kp', 'kd', 'kupd', 'kupi', 'mu', 'lam')
GAIN_FIELDS = FIELDS[:4]
ORDER_FIELDS = FIELDS[4:]
#: ROS parameter suffix of each field.
ROS_NAMES = {'kp': 'kp', 'kd': 'kd', 'kupd': 'kupd', 'kupi': 'kupi', 'mu': 'mu', 'lam': 'lambda'}
JOINTS = ('joint1', 'joint2', 'joint3')

#: Default search bounds in natural units, the same for every joint (see the module docstring).
DEFAULT_BOUNDS: dict[str, tuple[float, float]] = {
    'kp': (10.0, 1e5),
    'kd': (1e-3, 1e3),
    'kupd': (0.1, 200.0),
    'kupi': (1.0, 2000.0),
    'mu': (0.01, 0.99),
    'lam': (0.01, 0.99),
}
BOUND_UNITS = {'kp': '1/rad', 'kd': 's^mu/rad', 'kupd': 'N*m', 'kupi': 'N*m/s^lambda',
               'mu': '1', 'lam': '1'}
BOUNDS_RATIONALE = {
    'kp': 'E = sat(kp e) saturates for |e| > 1/kp: 1/kp from 0.1 rad down to 1e-5 rad, a decade '
          'below the paper-level mean error ~1e-4 rad (IAE ~1e-3 rad*s per link over 10 s)',
    'kd': 'D^mu e ~ omega^mu e for error content at 10 (1/(L h)) to 1000 (1/h) rad/s; six '
          'decades around kd ~ kp / omega^mu',
    'kupd': '|U| <= 1, so kupd is the largest proportional torque; above the 200 N*m limit it '
            'only steepens the slope (kp does that); 0.1 lets the integral carry the load',
    'kupi': 'I^lam of a constant U is U (L h)^lam / Gamma(1 + lam) in [0.1 U, U]: up to 2000 '
            'reaches the 200 N*m limit at lam = 1; the joint-1 gravity torque is <= 3.3 N*m',
    'mu': 'fractional order in (0, 1), clear of 0 (no derivative) and 1 (integer order)',
    'lam': 'fractional order in (0, 1), clear of 0 (no integral) and 1 (integer order)',
}
#: Fixed orders of IOSTFPID (its controller forces mu = lam = 1).
IOSTFPID_FIXED = {'mu': 1.0, 'lam': 1.0}

EXIT_APPLY_FAILED = 1
EXIT_USAGE = 2
EXIT_STOPPED = 3
EXIT_INTERRUPTED = 130


class TuneError(Exception):
    """A failure the user must see as one message on stderr (exit status 2), no traceback."""


class StopRequestedError(Exception):
    """Raised by the progress callback after ``--stop-after`` iterations."""


# ---------------------------------------------------------------------------------------------
# Search space
# ---------------------------------------------------------------------------------------------
def param_names() -> tuple[str, ...]:
    """Return the 18 names ``kp1, kd1, kupd1, kupi1, mu1, lam1, kp2, ...`` (simulator layout)."""
    from fost_study.simulator import parameter_names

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
        return tuple(n for n in param_names() if n in self.bounds)

    def is_log(self, name: str) -> bool:
        """Whether ``name`` (an 18-vector name) is searched as log10."""
        return self.gain_scale == 'log10' and name.rstrip('123') in GAIN_FIELDS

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
        names = param_names()
        cols = tuple(names.index(n) for n in self.searched)
        logs = tuple(self.is_log(n) for n in self.searched)
        base = tuple(self.fixed.get(n, 0.0) for n in names)
        return cols, logs, base

    def to_vector(self, z: Sequence[float]) -> np.ndarray:
        """18-vector (natural units) of a CSA point."""
        return SpaceObjective.expand(np.asarray(z, dtype=np.float64)[None, :],
                                     *self.transform())[0]

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly description (natural units, scale, units, rationale)."""
        entries = {}
        for n in param_names():
            field = n.rstrip('123')
            if n in self.fixed:
                entries[n] = {'scale': 'fixed', 'value': self.fixed[n], 'unit': BOUND_UNITS[field],
                              'reason': 'iostfpid forces mu = lambda = 1'}
            else:
                lo, hi = self.bounds[n]
                entries[n] = {'lower': lo, 'upper': hi,
                              'scale': 'log10' if self.is_log(n) else 'linear',
                              'unit': BOUND_UNITS[field]}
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

    if controller not in CONTROLLERS:
        raise TuneError(f'unknown controller {controller!r}; choose one of {CONTROLLERS}')
    if gain_scale not in ('log10', 'linear'):
        raise TuneError(f"--gain-scale {gain_scale!r}: choose 'log10' or 'linear'")
    fixed: dict[str, float] = {}
    bounds: dict[str, tuple[float, float]] = {}
    for n in param_names():
        field = n.rstrip('123')
        if controller == 'iostfpid' and field in IOSTFPID_FIXED:
            fixed[n] = IOSTFPID_FIXED[field]
        else:
            bounds[n] = DEFAULT_BOUNDS[field]
    for name, lo, hi in overrides:
        targets = _canonical(name)
        for n in targets:
            if n in fixed:
                raise TuneError(
                    f'bound {name!r}: {n} is fixed to {fixed[n]:g} for iostfpid (mu = lambda = '
                    '1) and is not searched'
                )
        field = targets[0].rstrip('123')
        if not lo < hi:
            raise TuneError(f'bound {name!r}: lower {lo!r} must be < upper {hi!r}')
        if field in GAIN_FIELDS:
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


@dataclass(frozen=True)
class SpaceObjective:
    """Picklable objective on the CSA box: ``Z (P, d) -> inner(X (P, 18))``.

    ``X[:, columns[i]] = 10**Z[:, i]`` where ``log_mask[i]``, else ``Z[:, i]``; the other
    entries of X are ``base`` (IOSTFPID's fixed orders). Log values are clipped into the
    natural-unit bounds, so rounding of ``10**log10(b)`` never leaves them.
    """

    inner: Any
    columns: tuple[int, ...]
    log_mask: tuple[bool, ...]
    base: tuple[float, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]

    @staticmethod
    def expand(Z: np.ndarray, columns: Sequence[int], log_mask: Sequence[bool],
               base: Sequence[float]) -> np.ndarray:
        """Return the (P, 18) natural-unit matrix of a (P, d) CSA population."""
        Z = np.atleast_2d(np.asarray(Z, dtype=np.float64))
        X = np.tile(np.asarray(base, dtype=np.float64), (Z.shape[0], 1))
        mask = np.asarray(log_mask, dtype=bool)
        vals = np.where(mask, 10.0 ** np.where(mask, Z, 0.0), Z)
        X[:, list(columns)] = vals
        return X

    def __call__(self, Z: np.ndarray) -> np.ndarray:
        """OBF of every row of ``Z``."""
        X = self.expand(Z, self.columns, self.log_mask, self.base)
        cols = list(self.columns)
        X[:, cols] = np.clip(X[:, cols], self.lower, self.upper)
        return self.inner(X)


def make_space_objective(space: SearchSpace, inner: Any) -> SpaceObjective:
    """Wrap the simulator's objective ``inner`` for the CSA box of ``space``."""
    cols, logs, base = space.transform()
    lo = tuple(space.bounds[n][0] for n in space.searched)
    hi = tuple(space.bounds[n][1] for n in space.searched)
    return SpaceObjective(inner, cols, logs, base, lo, hi)


def natural_vector(space: SearchSpace, z: Sequence[float]) -> np.ndarray:
    """18-vector of a CSA point, clipped into the natural-unit bounds (as the objective does)."""
    x = space.to_vector(z)
    for i, n in enumerate(param_names()):
        if n in space.bounds:
            lo, hi = space.bounds[n]
            x[i] = min(max(x[i], lo), hi)
    return x


# ---------------------------------------------------------------------------------------------
# Progress, machine, revision
# ---------------------------------------------------------------------------------------------
def _fmt_s(s: float) -> str:
    if not math.isfinite(s):
        return '?'
    s = int(round(s))
    return f'{s // 60}m{s % 60:02d}s' if s >= 60 else f'{s}s'


class Progress:
    r"""Progress bar on stderr: iteration, best OBF, evaluations/s, elapsed, ETA.

    On a terminal one line is redrawn (``\r``); otherwise (a log file) one line is printed
    per iteration.
    """

    def __init__(self, label: str, max_iter: int, n_nests: int, stop_after: int | None,
                 quiet: bool = False) -> None:
        self.label, self.max_iter, self.n_nests, self.quiet = label, max_iter, n_nests, quiet
        self.target = max_iter if stop_after is None else min(stop_after, max_iter)
        self.t0 = time.perf_counter()
        self.start_evals: int | None = None
        self.tty = sys.stderr.isatty()

    def evaluations(self, iteration: int) -> int:
        """Return the evaluations after ``iteration`` (initial population included)."""
        return self.n_nests * (1 + 2 * iteration)

    def __call__(self, iteration: int, best_f: float, best_x: np.ndarray) -> None:
        """Report one iteration (the CSA callback); raise StopRequestedError at the stop."""
        now = time.perf_counter()
        if self.start_evals is None:  # fresh run: from 0; resumed: from the loaded iteration
            self.start_evals = 0 if iteration == 0 else self.evaluations(iteration - 1)
        el = now - self.t0
        done = self.evaluations(iteration) - self.start_evals
        rate = done / el if el > 0 else math.nan
        left = self.evaluations(self.target) - self.evaluations(iteration)
        eta = left / rate if math.isfinite(rate) and rate > 0 else math.nan
        if not self.quiet:
            width = 24
            fill = int(width * iteration / max(self.target, 1))
            bar = '#' * fill + '.' * (width - fill)
            msg = (f'[tune {self.label}] [{bar}] iter {iteration}/{self.max_iter}  best OBF '
                   f'{best_f:.6g}  {rate:.1f} evals/s  elapsed {_fmt_s(el)}  ETA {_fmt_s(eta)}')
            if self.tty:
                print('\r' + msg.ljust(118), end='', file=sys.stderr, flush=True)
            else:
                print(msg, file=sys.stderr, flush=True)
        if iteration >= self.target and self.target < self.max_iter:
            raise StopRequestedError(iteration)

    def close(self) -> None:
        """End the redrawn line."""
        if self.tty and not self.quiet:
            print(file=sys.stderr, flush=True)


# ---------------------------------------------------------------------------------------------
# Output files
# ---------------------------------------------------------------------------------------------
def yaml_float(v: float) -> str:
    """``repr(v)`` with a decimal point always present (ROS reads ``1e-05`` as a string)."""
    text = repr(float(v))
    if not math.isfinite(v):
        raise ValueError(f'cannot write non-finite gain {v!r}')
    mantissa, _, exponent = text.partition('e')
    if '.' not in mantissa:
        mantissa += '.0'
    return mantissa + ('e' + exponent if exponent else '')


def gains_block(x18: Sequence[float]) -> dict[str, dict[str, float]]:
    """``{'joint1': {'kp': ..., 'lambda': ...}, ...}`` of an 18-vector."""
    return {j: {ROS_NAMES[f]: float(x18[6 * i + m]) for m, f in enumerate(FIELDS)}
            for i, j in enumerate(JOINTS)}


def write_params_yaml(path: Path, controller: str, x18: Sequence[float], config: Any,
                      header: Sequence[str]) -> None:
    """Write the ``controller_node`` params file (node ``fost_controller``)."""
    lines = [f'# {h}' if h else '#' for h in header]
    lines += ['fost_controller:', '  ros__parameters:', f'    controller_type: {controller}',
              f'    h: {yaml_float(config.controller.h)}',
              f'    memory: {int(config.controller.memory)}',
              f'    effort_limit: {yaml_float(config.effort_limit)}']
    for joint, block in gains_block(x18).items():
        lines.append(f'    {joint}:')
        for key, value in block.items():
            lines.append(f'      {key}: {yaml_float(value)}')
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + '.tmp')
    tmp.write_text('\n'.join(lines) + '\n', encoding='utf8')
    os.replace(tmp, path)


def _json_dump(path: Path, data: Mapping[str, Any]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + '.tmp')
    tmp.write_text(json.dumps(data, indent=2, allow_nan=False) + '\n', encoding='utf8')
    os.replace(tmp, path)


def _finite(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


def resimulate(controller: str, x18: Sequence[float], case: Any, config: Any) -> dict[str, Any]:
    """Per-link IAE, IACCO, OBF of the gains, re-simulated with ``simulate(engine='kernel')``."""
    from arm_sim.dynamics import PlantDivergedError

    from fost_study.simulator import gains_from_vector, simulate

    try:
        ep = simulate(gains_from_vector(x18), case, config, engine='kernel', record=False,
                      controller_type=controller)
    except PlantDivergedError as exc:
        return {'diverged': True, 'message': str(exc)}
    m = ep.metrics
    return {
        'diverged': False,
        'obf': float(m.obf),
        'iae': float(m.iae_total),
        'iacco': float(m.iacco_total),
        'per_link': {
            'iae': [float(v) for v in m.iae],
            'iacco': [float(v) for v in m.iacco],
            'obf': [float(v) for v in m.obf_per_link],
        },
        'units': {'iae': 'rad*s', 'iacco': 'N*m*s', 'obf': '0.999 IAE + 0.001 IACCO'},
    }


# ---------------------------------------------------------------------------------------------
# --apply
# ---------------------------------------------------------------------------------------------
def apply_to_node(node_name: str, controller: str, x18: Sequence[float],
                  timeout: float = 10.0, out: Any = None) -> bool:
    """Set the tuned gains on a running controller node atomically; report per parameter.

    Uses ``rclpy.parameter_client.AsyncParameterClient(set_parameters_atomically)`` from a
    helper node in a private context, then reads every parameter back. Refuses (returns False)
    when the node's read-only ``controller_type`` differs from ``controller``.

    Returns
    -------
    bool
        True if every parameter was set and reads back the tuned value.

    """
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter, parameter_value_to_python
    from rclpy.parameter_client import AsyncParameterClient

    out = sys.stdout if out is None else out
    params = {f'{j}.{k}': v for j, block in gains_block(x18).items() for k, v in block.items()}
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node(f'fost_tune_apply_{os.getpid()}', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)

    def call(fut: Any, what: str) -> Any:
        executor.spin_until_future_complete(fut, timeout_sec=timeout)
        if not fut.done() or fut.result() is None:
            raise TuneError(f'--apply {node_name}: no answer to {what} within {timeout:g} s')
        return fut.result()

    try:
        client = AsyncParameterClient(node, node_name)
        if not client.wait_for_services(timeout_sec=timeout):
            print(f'[tune] --apply {node_name}: parameter services not available within '
                  f'{timeout:g} s (is the node running? name as in `ros2 node list`)',
                  file=sys.stderr)
            return False
        res = call(client.get_parameters(['controller_type']), 'get_parameters')
        remote = parameter_value_to_python(res.values[0]) if res.values else None
        if remote != controller:
            print(f'[tune] --apply {node_name}: the node runs controller_type {remote!r}, the '
                  f'gains are tuned for {controller!r} (read-only; restart the node with the '
                  'params file instead); nothing set', file=sys.stderr)
            return False
        res = call(client.set_parameters_atomically(
            [Parameter(n, value=float(v)) for n, v in params.items()]),
            'set_parameters_atomically')
        ok = bool(res.result.successful)
        reason = res.result.reason
        back = call(client.get_parameters(list(params)), 'get_parameters')
        values = [parameter_value_to_python(v) for v in back.values]
        all_ok = ok
        print(f'[tune] --apply {node_name}: set_parameters_atomically '
              f'{"succeeded" if ok else "was rejected: " + (reason or "(no reason given)")}',
              file=out)
        for (n, v), got in zip(params.items(), values, strict=True):
            if ok and got == v:
                status = 'set'
            elif ok:
                status = f'NOT set: reads back {got!r}'
                all_ok = False
            else:
                status = f'NOT set ({reason or "rejected"}); value stays {got!r}'
            print(f'  {n} = {v!r}: {status}', file=out)
        return all_ok
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=context)


# ---------------------------------------------------------------------------------------------
# Command line
# ---------------------------------------------------------------------------------------------
def _bounds_help() -> str:
    rows = []
    for f, (lo, hi) in DEFAULT_BOUNDS.items():
        scale = 'log10' if f in GAIN_FIELDS else 'linear'
        text = f'{f:<5} [{lo:g}, {hi:g}] {BOUND_UNITS[f]} ({scale}): {BOUNDS_RATIONALE[f]}'
        rows.append(textwrap.fill(text, 92, initial_indent='  ', subsequent_indent='        '))
    return '\n'.join(rows)


def build_parser() -> argparse.ArgumentParser:
    """Return the command-line parser of ``scripts/tune``."""
    p = argparse.ArgumentParser(
        prog='scripts/tune',
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description='Tune the 18 gains of one controller with the cuckoo search (Yang & Deb '
                    '2009) on the batched offline simulator; write a controller_node params '
                    'YAML and a JSON record.',
        epilog=textwrap.fill(
            'Default search bounds (natural units, every joint; kp, kd, kupd, kupi searched as '
            'log10, mu and lambda linearly; iostfpid fixes mu = lambda = 1 and searches 12 '
            'gains):', 94) + '\n' + _bounds_help() + '\n\n' + textwrap.fill(
            'Override with --bounds FILE.yaml ("kp: [10.0, 1e5]" per line, optionally under '
            '"bounds:") and/or --bound NAME=LO:HI (NAME: kp ... lambda for all joints, or kp1, '
            'lambda3 for one joint).', 94) + '\n\n' + textwrap.fill(
            'Exit status: 0 done, 1 --apply failed, 2 bad arguments, 3 stopped by --stop-after, '
            '130 interrupted.', 94))
    p.add_argument('--controller', required=True, choices=CONTROLLERS)
    p.add_argument('--out', required=True, type=Path, metavar='FILE.yaml',
                   help='params file to write (controller_node --ros-args --params-file)')
    p.add_argument('--record', type=Path, metavar='FILE.json',
                   help='tuning record (default: the --out path with suffix .json)')
    p.add_argument('--seed', type=int, default=0, help='cuckoo-search seed (default 0)')
    p.add_argument('--iterations', type=int, default=100, help='max iterations (default 100)')
    p.add_argument('--nests', type=int, default=25, help='number of nests (default 25)')
    p.add_argument('--pa', type=float, default=0.25, help='discovery probability (default 0.25)')
    p.add_argument('--beta', type=float, default=1.5, help='Levy exponent (default 1.5)')
    p.add_argument('--step-scale', type=float, default=0.01,
                   help="Yang's alpha0 of the Levy step (default 0.01)")
    p.add_argument('--tol', type=float, default=1e-9,
                   help='stop when the best OBF is <= tol (default 1e-9)')
    p.add_argument('--bounds', type=Path, metavar='FILE.yaml', help='bounds file (see below)')
    p.add_argument('--bound', action='append', default=[], metavar='NAME=LO:HI',
                   help='override one bound (natural units); repeatable; after --bounds')
    p.add_argument('--gain-scale', choices=('log10', 'linear'), default='log10',
                   help='search kp, kd, kupd, kupi as log10 (default) or linearly')
    p.add_argument('--workers', type=int, default=None,
                   help='parallel workers (default os.cpu_count()); 1 = serial')
    p.add_argument('--executor', choices=('thread', 'process'), default='thread',
                   help='ThreadPoolExecutor (default; the kernel releases the GIL) or '
                        'ProcessPoolExecutor')
    p.add_argument('--checkpoint', type=Path, metavar='FILE.npz',
                   help='rewrite a resumable checkpoint after every iteration')
    p.add_argument('--resume', action='store_true', help='continue from --checkpoint')
    p.add_argument('--stop-after', type=int, metavar='K',
                   help='stop after iteration K, leaving the checkpoint (exit status 3)')
    p.add_argument('--case', default='tracking',
                   help='study of the tuning case (default tracking, as the paper)')
    p.add_argument('--magnitude', type=float, default=0.0,
                   help='magnitude of a non-tracking --case (see simulator.STUDY_UNITS)')
    p.add_argument('--case-seed', type=int, default=0, help='sensor-noise seed of the case')
    p.add_argument('--duration', type=float, default=10.0, help='episode length, s (default 10)')
    p.add_argument('--apply', metavar='NODE',
                   help='push the result to this running controller node (set atomically)')
    p.add_argument('--apply-timeout', type=float, default=10.0, metavar='S',
                   help='timeout of each --apply service call (default 10 s)')
    p.add_argument('--quiet', action='store_true', help='no progress bar')
    return p


def _settings(args: argparse.Namespace) -> Any:
    from fost_study.cuckoo_search import CuckooSettings

    try:
        return CuckooSettings(n_nests=args.nests, pa=args.pa, beta=args.beta,
                              step_scale=args.step_scale, max_iter=args.iterations,
                              tol=args.tol, seed=args.seed)
    except ValueError as exc:
        flag = {'n_nests': '--nests', 'max_iter': '--iterations', 'step_scale': '--step-scale'}
        msg = str(exc)
        for k, v in flag.items():
            msg = msg.replace(k, v)
        raise TuneError(msg) from None


def _case(args: argparse.Namespace) -> Any:
    from fost_study.simulator import StudyCase

    try:
        return StudyCase(args.case, args.magnitude, args.case_seed, args.duration)
    except ValueError as exc:
        raise TuneError(f'--case/--magnitude/--duration: {exc}') from None


def _executor(kind: str, workers: int) -> Executor | None:
    if workers == 1:
        return None
    return ThreadPoolExecutor(workers) if kind == 'thread' else ProcessPoolExecutor(workers)


def _check_meta(path: Path, meta: dict[str, Any], resume: bool) -> None:
    """Write (fresh run) or compare (resume) the checkpoint's sidecar description."""
    side = path.with_name(path.name + '.tune.json')
    if not resume:
        _json_dump(side, meta)
        return
    try:
        saved = json.loads(side.read_text(encoding='utf8'))
    except FileNotFoundError:
        return  # a bare CSA checkpoint: its own settings/bounds check still applies
    except (OSError, ValueError) as exc:
        raise TuneError(f'cannot read {str(side)!r}: {exc}') from None
    diff = [f'{k}: checkpoint {saved.get(k)!r} != run {v!r}' for k, v in meta.items()
            if saved.get(k) != v]
    if diff:
        raise TuneError(f'cannot resume {str(path)!r}: ' + '; '.join(diff))


def run(args: argparse.Namespace, argv: Sequence[str]) -> int:
    """Tune, write the YAML and JSON, optionally apply; return the exit status."""
    from fost_study.cuckoo_search import CheckpointMismatchError, CuckooSearch
    from fost_study.simulator import SimulationConfig, make_objective

    if args.resume and args.checkpoint is None:
        raise TuneError('--resume needs --checkpoint FILE')
    if args.stop_after is not None and (args.checkpoint is None or args.stop_after < 0):
        raise TuneError('--stop-after K needs --checkpoint FILE and K >= 0')
    if args.out.suffix not in ('.yaml', '.yml'):
        raise TuneError(f'--out {str(args.out)!r}: expected a .yaml file name')
    record = args.record if args.record is not None else args.out.with_suffix('.json')
    workers = (os.cpu_count() or 1) if args.workers is None else args.workers
    if workers < 1:
        raise TuneError(f'--workers {workers}: must be >= 1')
    overrides = load_bounds_file(args.bounds) if args.bounds is not None else []
    overrides += [parse_bound(s) for s in args.bound]
    space = build_space(args.controller, overrides, args.gain_scale)
    settings = _settings(args)
    case = _case(args)
    config = SimulationConfig()
    inner = make_objective(args.controller, case, config)
    objective = make_space_objective(space, inner)
    bounds = space.csa_bounds()
    meta = {'controller': args.controller, 'case': case.case_id,
            'gain_scale': args.gain_scale}
    if args.checkpoint is not None:
        _check_meta(args.checkpoint, meta, args.resume)

    progress = Progress(args.controller, settings.max_iter, settings.n_nests, args.stop_after,
                        quiet=args.quiet)
    executor = _executor(args.executor, workers)
    load_start = machine()['load_average']
    t0 = time.perf_counter()
    c0 = time.process_time()
    try:
        search = CuckooSearch(objective, bounds, settings, executor=executor,
                              chunks=workers if executor is not None else None)
        result = search.run(checkpoint=args.checkpoint, resume=args.resume, callback=progress)
    except StopRequestedError as stop:
        progress.close()
        print(f'[tune] stopped after iteration {stop.args[0]} (--stop-after); checkpoint '
              f'{args.checkpoint}; continue with --resume', file=sys.stderr)
        return EXIT_STOPPED
    except KeyboardInterrupt:
        progress.close()
        hint = (f'; checkpoint {args.checkpoint}, continue with --resume' if args.checkpoint
                else '')
        print(f'[tune] interrupted{hint}', file=sys.stderr)
        return EXIT_INTERRUPTED
    except (CheckpointMismatchError, FileNotFoundError) as exc:
        raise TuneError(str(exc)) from None
    finally:
        if executor is not None:
            executor.shutdown(wait=True, cancel_futures=True)
    progress.close()
    segment_s = time.perf_counter() - t0
    segment_cpu_s = time.process_time() - c0

    x18 = natural_vector(space, result.best_x)
    metrics = resimulate(args.controller, x18, case, config)
    mach = machine()
    mach['load_average_start'] = load_start
    mach['load_average_end'] = mach.pop('load_average')
    csa = result.to_dict()
    data: dict[str, Any] = {
        'format': 'fost-tune-record',
        'version': 1,
        'controller': args.controller,
        'case': {'study': case.study, 'magnitude': case.magnitude, 'seed': case.seed,
                 'duration': case.duration, 'h': case.h, 'case_id': case.case_id},
        'objective': 'OBF = 0.999 IAE + 0.001 IACCO (eqs. 46-47), IAE on the true position, '
                     'IACCO on the applied torque; diverged candidates cost inf',
        'seed': settings.seed,
        'settings': csa['settings'],
        'gain_scale': args.gain_scale,
        'bounds': space.to_dict(),
        'bounds_rationale': {f: BOUNDS_RATIONALE[f] for f in FIELDS},
        'search_space': csa['bounds'],
        'history': csa['history'],
        'best_f': csa['best_f'],
        'best_x_search_space': csa['best_x'],
        'best_vector': {n: float(v) for n, v in zip(param_names(), x18, strict=True)},
        'best_gains': gains_block(x18),
        'best': metrics,
        'iterations': result.iterations,
        'stopped_by': result.stopped_by,
        'evaluations': result.n_evaluations,
        'wall_time_s': result.wall_time_s,
        'evaluations_per_s': result.n_evaluations / result.wall_time_s
        if result.wall_time_s > 0 else None,
        'resumed': bool(args.resume),
        'last_segment_s': segment_s,
        'last_segment_cpu_s': segment_cpu_s,
        'last_segment_parallelism': segment_cpu_s / segment_s if segment_s > 0 else None,
        'executor': args.executor if executor is not None else 'serial',
        'workers': workers,
        'machine': mach,
        'revision': revision(),
        'command': 'scripts/tune ' + shlex.join(list(argv)),
        'params_file': str(args.out),
        'created': time.strftime('%Y-%m-%dT%H:%M:%S%z'),
    }
    if not metrics['diverged'] and math.isfinite(result.best_f):
        data['best_f_minus_resimulated'] = result.best_f - metrics['obf']
    try:
        rec_rel = os.path.relpath(record, args.out.parent)
    except ValueError:
        rec_rel = str(record)
    obf_text = ('diverged' if metrics['diverged'] else
                f'OBF {metrics["obf"]:.6g} (IAE {metrics["iae"]:.6g} rad*s, '
                f'IACCO {metrics["iacco"]:.6g} N*m*s)')
    header = [
        f'Tuned gains of the {args.controller} controller (scripts/tune, cuckoo search), '
        f'case {case.case_id} ({case.duration:g} s):',
        f'{obf_text}.',
        f'Seed {settings.seed}; {settings.n_nests} nests, pa {settings.pa:g}, beta '
        f'{settings.beta:g}, {result.iterations} iterations, {result.n_evaluations} '
        f'evaluations, {result.wall_time_s:.0f} s on {mach["cpu_count"]} CPUs.',
        f'Bounds, history and per-link metrics: {rec_rel}',
        'Load: ros2 run fost_controller controller_node --ros-args --params-file <this file>',
    ]
    write_params_yaml(args.out, args.controller, x18, config, header)
    _json_dump(record, data)
    print(f'[tune] {args.controller}: {obf_text}; {result.n_evaluations} evaluations in '
          f'{result.wall_time_s:.1f} s ({data["evaluations_per_s"] or 0:.1f}/s); wrote '
          f'{args.out} and {record}', file=sys.stderr)
    if args.apply:
        if not apply_to_node(args.apply, args.controller, x18, args.apply_timeout):
            return EXIT_APPLY_FAILED
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point: parse ``argv`` (default ``sys.argv[1:]``), run, return the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    try:
        return run(args, argv)
    except TuneError as exc:
        print(f'scripts/tune: error: {exc}', file=sys.stderr)
        return EXIT_USAGE


if __name__ == '__main__':
    sys.exit(main())
