"""Tables of a set of runs beside the paper's numbers: rows, CSV, Markdown and JSON.

One row per run: per-link IAE (rad·s) and IACCO (N·m·s), their sums, OBF = 0.999 IAE +
0.001 IACCO, and the paper's per-link IAE and OBF for the same study/case/controller where the
paper has them (blank otherwise; see :mod:`.paper`), and the chatter figures
(:mod:`fost_study.chatter`): per-link torque total variation ``tv1..3`` (N·m, ``IACCO_i / h``),
its ratio ``tv_ratio1..3`` to the total variation of the reference's inverse-dynamics torque on
the nominal arm, and ``chatter = mean_i max(0, tv_ratio_i - 1)``.
"""

from __future__ import annotations

import csv
import json
import math
from collections import defaultdict
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from fost_study.chatter import chatter_figures

from .paper import PAPER_IMPROVEMENTS, PaperRow, load_paper_tables, paper_row
from .run import RunData

__all__ = [
    'COLUMNS',
    'CONTROLLER_ORDER',
    'STUDY_ORDER',
    'improvements',
    'markdown_table',
    'print_table',
    'run_row',
    'sort_rows',
    'write_csv',
    'write_json',
    'write_markdown',
]

CONTROLLER_ORDER = ('fostfpid', 'fofpid', 'iostfpid', 'pid', 'computed_torque')
STUDY_ORDER = ('tracking', 'input_disturbance', 'output_disturbance', 'noise', 'mass')

#: CSV columns, in order.
COLUMNS = (
    'study', 'case_id', 'magnitude', 'controller',
    'iae_link1', 'iae_link2', 'iae_link3', 'iacco_link1', 'iacco_link2', 'iacco_link3',
    'iae', 'iacco', 'obf',
    'tv1', 'tv2', 'tv3', 'tv_ratio1', 'tv_ratio2', 'tv_ratio3', 'chatter',
    'paper_iae_link1', 'paper_iae_link2', 'paper_iae_link3', 'paper_iae', 'paper_obf',
    'paper_source', 'n_steps', 'duration_s', 'h_s', 'status', 'source', 'notes',
    'reading', 'iae_on',
)


def _f(x: float) -> float | None:
    return float(x) if x is not None and math.isfinite(float(x)) else None


def run_row(run: RunData, paper: Sequence[PaperRow] | None = None) -> dict[str, Any]:
    """Return the table row of one run (None where there is no number)."""
    m = run.metrics()
    pr = paper_row(run.study, run.magnitude, run.controller,
                   tuple(paper) if paper is not None else load_paper_tables())
    row: dict[str, Any] = {
        'study': run.study, 'case_id': run.case_id, 'magnitude': run.magnitude,
        'controller': run.controller,
    }
    for i in range(3):
        row[f'iae_link{i + 1}'] = float(m.iae[i])
    for i in range(3):
        row[f'iacco_link{i + 1}'] = float(m.iacco[i])
    row.update(iae=float(m.iae_total), iacco=float(m.iacco_total), obf=float(m.obf))
    try:
        ch: dict[str, Any] = chatter_figures(run.tau, run.r, run.h)
    except ValueError:  # too short or non-finite signals: no chatter figures
        ch = {'tv': [None] * 3, 'tv_ratio': [None] * 3, 'penalty': None}
    for i in range(3):
        row[f'tv{i + 1}'] = ch['tv'][i]
    for i in range(3):
        row[f'tv_ratio{i + 1}'] = ch['tv_ratio'][i]
    row['chatter'] = ch['penalty']
    for i in range(3):
        row[f'paper_iae_link{i + 1}'] = _f(pr.iae[i]) if pr else None
    row['paper_iae'] = _f(pr.iae_total) if pr else None
    row['paper_obf'] = _f(pr.obf) if pr else None
    row['paper_source'] = pr.source if pr else None
    row.update(n_steps=run.n, duration_s=run.n * run.h, h_s=run.h, status=run.status,
               source=run.source, notes='; '.join(run.notes),
               reading=run.reading.get('name'), iae_on=run.iae_on)
    return row


def _study_key(study: str | None) -> int:
    return STUDY_ORDER.index(study) if study in STUDY_ORDER else len(STUDY_ORDER)


def _ctrl_key(c: str) -> int:
    return CONTROLLER_ORDER.index(c) if c in CONTROLLER_ORDER else len(CONTROLLER_ORDER)


def sort_rows(rows: Iterable[dict[str, Any]]) -> list[dict[str, Any]]:
    """Rows ordered by study, magnitude, controller (the paper's order)."""
    return sorted(rows, key=lambda r: (_study_key(r['study']),
                                       r['magnitude'] if r['magnitude'] is not None else -math.inf,
                                       str(r['case_id']), _ctrl_key(r['controller'])))


def write_csv(rows: Sequence[dict[str, Any]], path: Path) -> None:
    """Write the rows as CSV (:data:`COLUMNS`; empty cells where there is no number)."""
    with path.open('w', newline='', encoding='utf8') as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS, lineterminator='\n')
        w.writeheader()
        for row in rows:
            w.writerow({k: ('' if row.get(k) is None else
                            (f'{row[k]:.10g}' if isinstance(row[k], float) else row[k]))
                        for k in COLUMNS})


def _g(x: Any, digits: int = 4) -> str:
    if x is None:
        return ''
    if isinstance(x, float):
        return f'{x:.{digits}g}'
    return str(x)


def markdown_table(rows: Sequence[dict[str, Any]]) -> str:
    """Return a Markdown table: ours (per-link IAE, IACCO, OBF, TV ratio), the paper's beside."""
    head = ('| study | case | controller | IAE1 | IAE2 | IAE3 | IACCO | OBF '
            '| TV ratio 1 | TV ratio 2 | TV ratio 3 '
            '| paper IAE1 | paper IAE2 | paper IAE3 | paper OBF |')
    lines = [head, '|' + '---|' * 15]
    for r in rows:
        case = r['case_id'] if r['case_id'] is not None else _g(r['magnitude'])
        lines.append('| ' + ' | '.join([
            str(r['study'] or ''), str(case or ''), r['controller'],
            *(_g(r[f'iae_link{i}']) for i in (1, 2, 3)), _g(r['iacco']), _g(r['obf']),
            *(_g(r.get(f'tv_ratio{i}')) for i in (1, 2, 3)),
            *(_g(r[f'paper_iae_link{i}']) for i in (1, 2, 3)), _g(r['paper_obf']),
        ]) + ' |')
    return '\n'.join(lines)


def improvements(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """OBF improvement (%) of FOSTFPID over FOFPID and IOSTFPID per case, ours and paper's.

    ``100 (OBF_other - OBF_fostfpid) / OBF_other``; the paper's reported percentages where it
    gives them (:data:`.paper.PAPER_IMPROVEMENTS`), else from its OBFs when both survive.
    """
    groups: dict[tuple[Any, Any, Any], dict[str, dict[str, Any]]] = defaultdict(dict)
    for r in rows:
        groups[(r['study'], r['case_id'], r['magnitude'])][r['controller']] = r
    out = []
    for (study, case_id, mag), by in groups.items():
        if 'fostfpid' not in by:
            continue
        rep = PAPER_IMPROVEMENTS.get((study, None if study == 'tracking' else mag))
        for j, other in enumerate(('fofpid', 'iostfpid')):
            if other not in by:
                continue
            ours = 100.0 * (by[other]['obf'] - by['fostfpid']['obf']) / by[other]['obf']
            paper = rep[j] if rep else None
            po, pf = by[other]['paper_obf'], by['fostfpid']['paper_obf']
            if paper is None and po and pf is not None:
                paper = 100.0 * (po - pf) / po
            out.append({'study': study, 'case_id': case_id, 'magnitude': mag, 'over': other,
                        'ours_percent': ours, 'paper_percent': paper})
    return out


def write_markdown(rows: Sequence[dict[str, Any]], path: Path, *, title: str = 'Results',
                   figures: Sequence[Path] = (), preamble: str = '') -> None:
    """Write ``summary.md``: the table, the improvements, the figures."""
    parts = [f'# {title}', '']
    if preamble:
        parts += [preamble, '']
    parts += ['IAE in rad·s on the true joint positions, IACCO in N·m·s on the applied torque, '
              'OBF = 0.999 IAE + 0.001 IACCO. TV ratio: total variation of the applied torque '
              '(IACCO / h, N·m) over that of the reference\'s inverse-dynamics torque on the '
              'nominal arm (1 = as smooth as the task needs; summary.csv has tv1..3 and '
              'chatter = mean max(0, ratio - 1)). Paper columns are blank where the paper gives '
              'no number (its OBF tables 6, 8, 10, 12, 14 are lost).', '',
              markdown_table(rows), '']
    imp = improvements(rows)
    if imp:
        parts += ['## OBF improvement of FOSTFPID', '',
                  '| study | case | over | ours (%) | paper (%) |', '|---|---|---|---|---|']
        for i in imp:
            case = i['case_id'] if i['case_id'] is not None else _g(i['magnitude'])
            parts.append(f"| {i['study']} | {case or ''} | {i['over']} | "
                         f"{i['ours_percent']:.2f} | {_g(i['paper_percent'], 4)} |")
        parts.append('')
    notes = [(r['controller'], r['case_id'], r['notes']) for r in rows if r.get('notes')]
    if notes:
        parts += ['## Notes', ''] + [f'- {c} {k or ""}: {n}' for c, k, n in notes] + ['']
    if figures:
        parts += ['## Figures', '']
        parts += [f'![{f.stem}]({f.relative_to(path.parent).as_posix()})'
                  if f.is_relative_to(path.parent) else f'![{f.stem}]({f})' for f in figures]
        parts.append('')
    path.write_text('\n'.join(parts), encoding='utf8')


def write_json(rows: Sequence[dict[str, Any]], path: Path, **extra: Any) -> None:
    """Write ``summary.json``: rows, improvements and anything in ``extra``."""
    doc = {'rows': list(rows), 'improvements': improvements(rows), **extra}
    path.write_text(json.dumps(doc, indent=2, default=str) + '\n', encoding='utf8')


def print_table(rows: Sequence[dict[str, Any]]) -> str:
    """Return a fixed-width text table: per-link IAE, IACCO, OBF, TV ratios, paper OBF."""
    hdr = (f'{"study":<19}{"case":<26}{"controller":<10}{"IAE1":>11}{"IAE2":>11}{"IAE3":>11}'
           f'{"IACCO":>11}{"OBF":>11}{"TVr1":>9}{"TVr2":>9}{"TVr3":>9}{"paper OBF":>11}')
    lines = [hdr, '-' * len(hdr)]
    for r in rows:
        case = r['case_id'] if r['case_id'] is not None else _g(r['magnitude'])
        lines.append(
            f'{str(r["study"] or ""):<19}{str(case or ""):<26}{r["controller"]:<10}'
            + ''.join(f'{r[f"iae_link{i}"]:>11.4g}' for i in (1, 2, 3))
            + f'{r["iacco"]:>11.4g}{r["obf"]:>11.4g}'
            + ''.join(f'{_g(r.get(f"tv_ratio{i}")):>9}' for i in (1, 2, 3))
            + (f'{r["paper_obf"]:>11.4g}' if r['paper_obf'] is not None else f'{"-":>11}'))
    return '\n'.join(lines)
