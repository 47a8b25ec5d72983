"""Which controller is better, as far as the data say: a ranking per study and its verdict.

:func:`order_verdict` orders controllers by the mean of ``log10 OBF`` over their runs (a run:
one tuned gain set, e.g. one tuning seed) and claims ``A < B`` only when the seeded
percentile-bootstrap interval (runs resampled with replacement, each controller on its own)
of ``mean log10 OBF_B - mean log10 OBF_A`` at ``level`` lies above zero. Before any interval
it refuses a claim that the runs cannot carry:

* a controller whose tuning did not converge (or has no tuning record):
  ``'not converged: no ranking claimed (...)'``;
* a controller with fewer than two runs: ``'only one run: no ranking claimed'``;
* a non-finite OBF (a diverged run): ``'diverged runs (...): no ranking claimed'``.

Otherwise the verdict names the controllers best first, ``<`` where the interval of the
adjacent pair excludes zero and ``~`` where it does not: ``'A < B < C at 95 %'``,
``'A < B ~ C at 95 %'``. Only adjacent pairs are compared.

:func:`rank_study` gathers, per study, each controller's OBF over the cases (median and
range), the paper's OBF where it survives and the median ours/paper ratio, and attaches the
verdict (:class:`StudyRanking`).
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from fost_controller import registry

from .style import label as _label

__all__ = ['RankEntry', 'StudyRanking', 'Verdict', 'cell_obf', 'order_verdict', 'rank_study',
           'rank_studies']


@dataclass(frozen=True)
class Verdict:
    """What the runs support about the controllers' order.

    Attributes
    ----------
    text : str
        One line, e.g. ``'FOSTFPID < FOFPID at 95 %'``.
    order : tuple of str
        Controllers by increasing mean ``log10 OBF`` over runs (empty when refused early).
    intervals : tuple of (str, str, float, float)
        Per adjacent pair ``(A, B, lo, hi)``: bootstrap interval of
        ``mean log10 OBF_B - mean log10 OBF_A`` (dimensionless, decades).
    claimed : bool
        Whether at least one ``<`` is claimed.

    """

    text: str
    order: tuple[str, ...] = ()
    intervals: tuple[tuple[str, str, float, float], ...] = ()
    claimed: bool = False


def order_verdict(runs: Mapping[str, Sequence[float]], *,
                  converged: Mapping[str, bool | None] | None = None, level: float = 0.95,
                  n_boot: int = 4000, seed: int = 0,
                  name: Callable[[str], str] = _label) -> Verdict:
    """Return the verdict on the order of the controllers of ``runs`` (see the module doc).

    Parameters
    ----------
    runs : mapping
        Controller -> OBF of each of its runs (> 0; ``inf`` for a diverged run).
    converged : mapping, optional
        Controller -> whether its tuning converged (None: no record). A controller missing
        from a given mapping counts as None. Without the mapping no convergence is required.
    level : float
        Two-sided confidence level of the intervals, in (0, 1).
    n_boot : int
        Bootstrap resamples per controller, >= 100.
    seed : int
        Seed of the ``numpy.random.Generator`` of the resampling.
    name : callable
        Display name of a controller in the text.

    Raises
    ------
    ValueError
        ``level`` outside (0, 1), ``n_boot`` < 100, or an OBF <= 0.

    """
    if not 0.0 < level < 1.0:
        raise ValueError(f'level = {level!r} is out of range; valid range: 0 < level < 1')
    if n_boot < 100:
        raise ValueError(f'n_boot = {n_boot!r} is out of range; valid range: >= 100')
    known = {c: i for i, c in enumerate(registry.names())}
    ctrls = sorted(runs, key=lambda c: (known.get(c, len(known)), c))  # the project's order
    if len(ctrls) < 2:
        return Verdict('fewer than two controllers: nothing to rank')
    if converged is not None:
        bad = [c for c in ctrls if converged.get(c) is not True]
        if bad:
            unknown = [name(c) for c in bad if converged.get(c) is None]
            failed = [name(c) for c in bad if converged.get(c) is not None]
            why = '; '.join(([f'tuning not converged: {", ".join(failed)}'] if failed else [])
                            + ([f'no tuning record: {", ".join(unknown)}'] if unknown else []))
            return Verdict(f'not converged: no ranking claimed ({why})')
    values = {c: np.asarray(runs[c], dtype=np.float64) for c in ctrls}
    if any(np.any(v <= 0.0) for v in values.values()):
        raise ValueError('every OBF must be > 0 (inf for a diverged run)')
    few = [c for c in ctrls if values[c].size < 2]
    if few:
        return Verdict('only one run: no ranking claimed (' + ', '.join(map(name, few))
                       + ' with < 2 runs)')
    diverged = [c for c in ctrls if not np.all(np.isfinite(values[c]))]
    if diverged:
        return Verdict('diverged runs (' + ', '.join(map(name, diverged))
                       + '): no ranking claimed')
    logs = {c: np.log10(values[c]) for c in ctrls}
    order = sorted(ctrls, key=lambda c: (float(np.mean(logs[c])), ctrls.index(c)))
    rng = np.random.default_rng(seed)
    boot = {}
    for c in order:  # the resampling order is fixed by the sorted order: reproducible
        v = logs[c]
        boot[c] = v[rng.integers(0, v.size, size=(n_boot, v.size))].mean(axis=1)
    tail = (1.0 - level) / 2.0
    intervals = []
    text = name(order[0])
    claimed = False
    for a, b in zip(order[:-1], order[1:], strict=True):
        diff = boot[b] - boot[a]
        lo, hi = (float(q) for q in np.quantile(diff, [tail, 1.0 - tail]))
        intervals.append((a, b, lo, hi))
        sep = lo > 0.0
        claimed |= sep
        text += (' < ' if sep else ' ~ ') + name(b)
    pct = f'{100 * level:g} %'
    if not claimed:
        text = f'no order supported at {pct} ({text})'
    else:
        text += f' at {pct}'
    return Verdict(text, tuple(order), tuple(intervals), claimed)


@dataclass(frozen=True)
class RankEntry:
    """One controller in one study.

    Attributes
    ----------
    controller : str
    obf_median, obf_min, obf_max : float
        OBF over the study's cases (dimensionless; ``inf`` for a diverged case).
    cases : int
        Cases with an OBF.
    runs : tuple of float
        OBF of each run behind the verdict (e.g. per tuning seed); one value when the study
        has one gain set per controller.
    runs_what : str
        What a run is (``'tuning seed (tracking)'``, ``'gain set'``).
    paper_obf : float or None
        Median over cases of the paper's OBF, where it survives.
    obf_ratio : float or None
        Median over cases of ``OBF_ours / OBF_paper``.
    iae_ratio : float or None
        Median over cases of ``IAE_ours / IAE_paper`` (``IAE = IAE_1 + IAE_2 + IAE_3``).
    converged : bool or None
        Whether its tuning converged (None: unknown).
    chaotic_cases : int
        Cases whose OBF is chaotic (:func:`cell_obf`: counted by their ensemble median).

    """

    controller: str
    obf_median: float
    obf_min: float
    obf_max: float
    cases: int
    runs: tuple[float, ...] = ()
    runs_what: str = 'gain set'
    paper_obf: float | None = None
    obf_ratio: float | None = None
    iae_ratio: float | None = None
    converged: bool | None = None
    chaotic_cases: int = 0


@dataclass(frozen=True)
class StudyRanking:
    """The controllers of one study, best median OBF first, and the verdict on their order."""

    study: str
    entries: tuple[RankEntry, ...]
    verdict: Verdict
    reading: str | None = None
    extra: dict[str, Any] = field(default_factory=dict)


def _num(v: Any) -> float:
    if v is None or v == '':
        return math.nan
    return float(v)


def _chaotic(row: Mapping[str, Any]) -> bool:
    v = row.get('chaotic')
    return v is True or (isinstance(v, str) and v.strip().lower() == 'true')


def cell_obf(row: Mapping[str, Any]) -> float:
    """OBF of a row for the ranking: the ensemble median ``obf_median`` of a chaotic row.

    A row flagged ``chaotic`` (``True``, or ``'True'`` read back from a CSV) with an
    ``obf_median`` counts by that median; any other row by its ``obf`` (NaN when empty).
    """
    if _chaotic(row) and row.get('obf_median') not in (None, ''):
        return _num(row['obf_median'])
    return _num(row['obf'])


def _median(values: Iterable[float]) -> float | None:
    vals = [v for v in values if not math.isnan(v)]
    return statistics.median(vals) if vals else None


def _iae(row: Mapping[str, Any], prefix: str) -> float:
    if f'{prefix}iae' in row and row[f'{prefix}iae'] not in (None, ''):
        return _num(row[f'{prefix}iae'])
    keys = ([f'{prefix}iae_link{i}' for i in (1, 2, 3)] if f'{prefix}iae_link1' in row
            else [f'{prefix}iae{i}' for i in (1, 2, 3)])
    return sum(_num(row.get(k)) for k in keys)


def rank_study(rows: Sequence[Mapping[str, Any]], *,
               runs: Mapping[str, Sequence[float]] | None = None, runs_what: str = 'gain set',
               converged: Mapping[str, bool | None] | None = None,
               seed: int = 0) -> StudyRanking:
    """Rank the controllers of one study's ``rows``.

    The rows have the keys ``study, controller, obf, paper_obf`` (a chaotic row counts by its
    ``obf_median``, :func:`cell_obf`) and the per-link IAEs of
    ours and the paper's (``iae_link1..3`` / ``paper_iae_link1..3`` or ``iae1..3`` /
    ``paper_iae1..3``).
    ``runs`` (controller -> OBF per run) feeds the verdict; by default each controller has
    the one run of its gain set, its median OBF over the cases. ``converged`` as in
    :func:`order_verdict`.
    """
    study = str(rows[0]['study']) if rows else ''
    by: dict[str, list[Mapping[str, Any]]] = {}
    for r in rows:
        by.setdefault(str(r['controller']), []).append(r)
    entries = []
    for c, rs in by.items():
        obf = [cell_obf(r) for r in rs]
        obf = [math.inf if math.isnan(v) else v for v in obf]
        paper = [_num(r.get('paper_obf')) for r in rs]
        ratios = [o / p for o, p in zip(obf, paper, strict=True)
                  if math.isfinite(p) and p > 0]
        iae_ratios = []
        for r in rs:
            pi = _iae(r, 'paper_')
            if math.isfinite(pi) and pi > 0:
                iae_ratios.append(_iae(r, '') / pi)
        med = statistics.median(obf)
        entries.append(RankEntry(
            controller=c, obf_median=med, obf_min=min(obf), obf_max=max(obf), cases=len(obf),
            runs=tuple(runs[c]) if runs and c in runs else (med,),
            runs_what=runs_what if runs and c in runs else 'gain set',
            paper_obf=_median(paper), obf_ratio=_median(ratios),
            iae_ratio=_median(iae_ratios),
            converged=None if converged is None else converged.get(c),
            chaotic_cases=sum(_chaotic(r) for r in rs)))
    entries.sort(key=lambda e: (e.obf_median, e.controller))
    verdict = order_verdict({e.controller: e.runs for e in entries}, converged=converged,
                            seed=seed)
    return StudyRanking(study, tuple(entries), verdict)


def rank_studies(rows: Sequence[Mapping[str, Any]], *,
                 runs: Mapping[str, Mapping[str, Sequence[float]]] | None = None,
                 runs_what: str = 'gain set',
                 converged: Mapping[str, bool | None] | None = None) -> list[StudyRanking]:
    """:func:`rank_study` of every study in ``rows`` (in the order met); ``runs`` per study."""
    studies: dict[str, list[Mapping[str, Any]]] = {}
    for r in rows:
        studies.setdefault(str(r['study']), []).append(r)
    return [rank_study(rs, runs=(runs or {}).get(s), runs_what=runs_what, converged=converged)
            for s, rs in studies.items()]
