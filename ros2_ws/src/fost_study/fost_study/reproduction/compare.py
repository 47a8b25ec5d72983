"""Ours against the paper: the table cells, their log ratios, and the controllers' order.

A *cell* is one published number of a case and controller: a per-link IAE of Tables 7, 9,
11, 13, 15 (``paper_iae1..3``) or an OBF (the tracking OBFs of Section 6 and Table 16,
``paper_obf``), paired with ours. Per reading:

* ``median_abs_log10`` = median over cells of ``|log10(ours / paper)|`` (0: equal; 1: a
  factor 10; a diverged or zero value of ours counts as ``inf``);
* ``within_2x`` = share of cells with ``1/2 <= ours / paper <= 2``;
* ``order_matches`` / ``order_cases``: the cases (study, magnitude) in which every compared
  controller has a paper value and ranking them by OBF (where the paper gives OBFs for the
  case, else by ``IAE_1 + IAE_2 + IAE_3``) gives the same order for ours and the paper's.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

__all__ = ['CELL_COLUMNS', 'attach_paper', 'cell_pairs', 'order_agreement', 'reading_stats']

#: ``(ours, paper)`` column pairs that make the table cells.
CELL_COLUMNS: tuple[tuple[str, str], ...] = (
    ('iae1', 'paper_iae1'), ('iae2', 'paper_iae2'), ('iae3', 'paper_iae3'), ('obf', 'paper_obf'))

LOG2 = math.log10(2.0)


def _num(v: Any) -> float:
    if v is None or v == '':
        return math.nan
    return float(v)


def attach_paper(row: dict[str, Any], rows: Any = None) -> dict[str, Any]:
    """Add ``paper_iae1..3`` and ``paper_obf`` (NaN where the paper has none) to ``row``."""
    from fost_study.analysis.paper import paper_row

    mag = None if row['study'] == 'tracking' else float(row['magnitude'])
    p = paper_row(row['study'], mag, row['controller'], rows)
    iae = p.iae if p is not None else (math.nan,) * 3
    row.update(paper_iae1=iae[0], paper_iae2=iae[1], paper_iae3=iae[2],
               paper_obf=p.obf if p is not None else math.nan)
    return row


def _abs_log_ratio(ours: float, paper: float) -> float:
    if not (math.isfinite(ours) and ours > 0.0):
        return math.inf
    return abs(math.log10(ours / paper))


def cell_pairs(rows: Iterable[Mapping[str, Any]]) -> list[tuple[float, float]]:
    """Every ``(ours, paper)`` cell of ``rows`` with a finite, positive paper value."""
    out = []
    for row in rows:
        for ours, paper in CELL_COLUMNS:
            p = _num(row.get(paper))
            if math.isfinite(p) and p > 0.0:
                o = _num(row.get(ours))
                out.append((o if math.isfinite(o) else math.inf, p))
    return out


def _key(row: Mapping[str, Any], prefix: str, by_obf: bool) -> float:
    if by_obf:
        v = _num(row.get(f'{prefix}obf'))
    else:
        v = sum(_num(row.get(f'{prefix}iae{i}')) for i in (1, 2, 3))
    return v if not math.isnan(v) else math.inf


def order_agreement(rows: Iterable[Mapping[str, Any]],
                    controllers: Sequence[str]) -> tuple[int, int]:
    """Return ``(matches, cases)``: cases whose controllers rank alike in ours and the paper's."""
    cases: dict[tuple[str, float], dict[str, Mapping[str, Any]]] = {}
    for row in rows:
        if row['controller'] in controllers:
            cases.setdefault((row['study'], float(row['magnitude'])), {})[row['controller']] = row
    matches = total = 0
    for per in cases.values():
        if len(per) != len(controllers) or len(controllers) < 2:
            continue
        by_obf = all(math.isfinite(_num(r.get('paper_obf'))) for r in per.values())
        paper = {c: _key(r, 'paper_', by_obf) for c, r in per.items()}
        if not all(math.isfinite(v) for v in paper.values()):
            continue
        ours = {c: _key(r, '', by_obf) for c, r in per.items()}
        total += 1
        order_p = sorted(controllers, key=lambda c: paper[c])
        order_o = sorted(controllers, key=lambda c: ours[c])
        matches += order_p == order_o
    return matches, total


def reading_stats(rows: Sequence[Mapping[str, Any]],
                  controllers: Sequence[str]) -> dict[str, Any]:
    """Return the comparison figures of one reading's rows (see the module docstring)."""
    pairs = cell_pairs(rows)
    logs = [_abs_log_ratio(o, p) for o, p in pairs]
    matches, cases = order_agreement(rows, controllers)
    return {
        'cells': len(pairs),
        'median_abs_log10': statistics.median(logs) if logs else math.nan,
        'within_2x': (sum(v <= LOG2 + 1e-12 for v in logs) / len(logs)) if logs else math.nan,
        'order_matches': matches,
        'order_cases': cases,
    }
