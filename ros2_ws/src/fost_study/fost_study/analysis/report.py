"""Tables of a set of runs beside the paper's numbers: rows, CSV, Markdown and JSON.

One row per run: per-link IAE (rad·s) and IACCO (N·m·s), their sums, OBF = 0.999 IAE +
0.001 IACCO, and the paper's per-link IAE and OBF for the same study/case/controller where the
paper has them (blank otherwise; see :mod:`.paper`), and the chatter figures
(:mod:`fost_study.chatter`): per-link torque total variation ``tv1..3`` (N·m, ``IACCO_i / h``),
its ratio ``tv_ratio1..3`` to the total variation of the reference's inverse-dynamics torque on
the nominal arm, and ``chatter = mean_i max(0, tv_ratio_i - 1)``.

Chaos: a run whose configuration carries a chaos ensemble (``config['ensemble']``,
``scripts/run_study --offline``: the OBF of its gains and of copies perturbed by 1e-12) gets
``chaotic``, ``obf_median``, ``obf_min``, ``obf_max``, ``obf_spread`` and ``ensemble`` (its
size); ``obf_run`` is always the run's own OBF. A chaotic row's ``obf`` is the ensemble median
(so are its ratios, improvements and ranking), its table cell ``median [min .. max] chaotic``;
its IAE, IACCO and chatter columns stay those of the run. A run without an ensemble (a bag)
leaves these columns empty and flags nothing.

The console (:func:`print_table`) and ``summary.md`` (:func:`write_markdown`) print the same
cells (:func:`table_cells`: 3 significant digits, readable case labels, ours/paper ratios), one
table per study, and the ranking of :mod:`.ranking` with its verdict per study.
"""

from __future__ import annotations

import csv
import json
import math
import statistics
from collections import defaultdict
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from fost_controller import registry

from fost_study.chatter import chatter_figures

from .paper import PAPER_IMPROVEMENTS, PaperRow, load_paper_tables, paper_row
from .ranking import StudyRanking
from .run import RunData
from .style import case_label, label, sig

__all__ = [
    'COLUMNS',
    'STUDY_ORDER',
    'improvements',
    'RANKING_NOTE',
    'TABLE_HEAD',
    'markdown_table',
    'print_table',
    'ranking_tables',
    'render_table',
    'results_tables',
    'run_row',
    'sort_rows',
    'table_cells',
    'write_csv',
    'write_json',
    'write_markdown',
]

STUDY_ORDER = ('tracking', 'input_disturbance', 'output_disturbance', 'noise', 'mass',
               'loop_delay')

#: CSV columns, in order.
COLUMNS = (
    'study', 'case_id', 'magnitude', 'controller',
    'iae_link1', 'iae_link2', 'iae_link3', 'iacco_link1', 'iacco_link2', 'iacco_link3',
    'iae', 'iacco', 'obf',
    'tv1', 'tv2', 'tv3', 'tv_ratio1', 'tv_ratio2', 'tv_ratio3', 'chatter',
    'paper_iae_link1', 'paper_iae_link2', 'paper_iae_link3', 'paper_iae', 'paper_obf',
    'paper_source', 'n_steps', 'duration_s', 'h_s', 'status', 'source', 'notes',
    'reading', 'iae_on',
    'obf_run', 'chaotic', 'obf_median', 'obf_min', 'obf_max', 'obf_spread', 'ensemble',
)

#: The chaos columns of a row, all None for a run without an ensemble.
CHAOS_COLUMNS = ('chaotic', 'obf_median', 'obf_min', 'obf_max', 'obf_spread', 'ensemble')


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
    row.update(chaos_columns(run.config.get('ensemble') if isinstance(run.config, dict)
                             else None))
    row['obf_run'] = float(m.obf)
    if row['chaotic']:
        row['obf'] = row['obf_median']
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


def chaos_columns(ensemble: dict[str, Any] | None) -> dict[str, Any]:
    """Return the :data:`CHAOS_COLUMNS` of a row from a run's chaos ensemble (None: all None)."""
    if not isinstance(ensemble, dict):
        return dict.fromkeys(CHAOS_COLUMNS)
    return {'chaotic': bool(ensemble['chaotic']), 'obf_median': float(ensemble['median']),
            'obf_min': float(ensemble['min']), 'obf_max': float(ensemble['max']),
            'obf_spread': float(ensemble['spread']), 'ensemble': int(ensemble['size'])}


def obf_cell(row: dict[str, Any]) -> str:
    """Return the OBF cell: 3 significant digits; a chaotic row ``median [min .. max] chaotic``."""
    if row.get('chaotic'):
        return (f"{sig(row['obf'])} [{sig(row.get('obf_min'))} .. {sig(row.get('obf_max'))}]"
                ' chaotic')
    return sig(row['obf'])


def _study_key(study: str | None) -> int:
    return STUDY_ORDER.index(study) if study in STUDY_ORDER else len(STUDY_ORDER)


def controller_order() -> tuple[str, ...]:
    """Return the controllers in the registry's order (the paper's, the baselines, plugins)."""
    return registry.names()


def controller_key(c: str) -> int:
    """Return the place of ``c`` in :func:`controller_order` (after them if not registered)."""
    order = controller_order()
    return order.index(c) if c in order else len(order)


_ctrl_key = controller_key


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


def _g(x: Any, digits: int = 3) -> str:
    return sig(x, digits) if isinstance(x, float) else ('' if x is None else str(x))


def _ratio(ours: Any, paper: Any) -> float | None:
    if ours is None or paper is None or not paper > 0:
        return None
    return float(ours) / float(paper)


#: Columns of the results table (console and ``summary.md`` alike), after the study heading.
TABLE_HEAD = ('case', 'controller', 'IAE1', 'IAE2', 'IAE3', 'IACCO', 'OBF', 'paper OBF',
              'OBF/paper', 'paper IAE', 'IAE/paper', 'TVr max')


def table_cells(row: dict[str, Any]) -> list[str]:
    """Return the cells of one run's line of the results table (:data:`TABLE_HEAD`).

    Numbers with 3 significant digits (:func:`.style.sig`), the case as
    :func:`.style.case_label`, IAE = IAE1 + IAE2 + IAE3 (rad·s), ``TVr max`` the largest
    of the three links' torque total-variation ratios; ``-`` where there is no number. The
    OBF of a chaotic row is :func:`obf_cell` (the ensemble median and range, flagged).
    """
    tv = [row.get(f'tv_ratio{i}') for i in (1, 2, 3)]
    tv_max = max((v for v in tv if v is not None), default=None)
    cells = [case_label(row['study'], row['magnitude'], row['case_id']),
             label(row['controller']),
             *(sig(row[f'iae_link{i}']) for i in (1, 2, 3)), sig(row['iacco']), obf_cell(row),
             sig(row['paper_obf']), sig(_ratio(row['obf'], row['paper_obf'])),
             sig(row['paper_iae']), sig(_ratio(row['iae'], row['paper_iae'])), sig(tv_max)]
    return [c if c else '-' for c in cells]


def render_table(head: Sequence[str], body: Sequence[Sequence[str]], *,
                 markdown: bool, left: int = 2) -> str:
    """Return ``head`` and ``body`` as a Markdown table or as fixed-width text.

    Text: every column as wide as its widest cell, separated by two spaces (a number can never
    run into its neighbour), the first ``left`` columns left-aligned, the others
    right-aligned (in Markdown too).
    """
    if markdown:
        lines = ['| ' + ' | '.join(head) + ' |',
                 '|' + '|'.join('---' if i < left else '---:' for i in range(len(head))) + '|']
        return '\n'.join(lines + ['| ' + ' | '.join(r) + ' |' for r in body])
    widths = [max(len(str(x)) for x in col) for col in zip(head, *body, strict=True)]

    def line(cells: Sequence[str]) -> str:
        return '  '.join(c.ljust(w) if i < left else c.rjust(w)
                         for i, (c, w) in enumerate(zip(cells, widths, strict=True))).rstrip()

    out = [line(head), '  '.join('-' * w for w in widths)]
    return '\n'.join(out + [line(r) for r in body])


def _by_study(rows: Sequence[dict[str, Any]]) -> dict[str, list[dict[str, Any]]]:
    groups: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for r in rows:
        groups[str(r['study'] or 'runs')].append(r)
    return groups


def results_tables(rows: Sequence[dict[str, Any]], *, markdown: bool) -> str:
    """One results table per study (heading: the study), Markdown or text, same cells."""
    parts = []
    for study, rs in _by_study(rows).items():
        title = study.replace('_', ' ')
        parts.append(f'### {title}\n' if markdown else f'{title}\n{"=" * len(title)}')
        parts.append(render_table(TABLE_HEAD, [table_cells(r) for r in rs], markdown=markdown))
        parts.append('')
    return '\n'.join(parts).rstrip() + '\n'


def markdown_table(rows: Sequence[dict[str, Any]]) -> str:
    """Return the results tables in Markdown (:func:`results_tables`)."""
    return results_tables(rows, markdown=True)


RANK_HEAD = ('#', 'controller', 'OBF median', 'OBF range (cases)', 'cases', 'runs',
             'paper OBF', 'OBF/paper', 'IAE/paper')


def ranking_tables(rankings: Sequence[StudyRanking], *, markdown: bool) -> str:
    """Per study: the controllers by median OBF beside the paper's, then the verdict line."""
    parts = []
    for rk in rankings:
        title = rk.study.replace('_', ' ') + (f' ({rk.reading})' if rk.reading else '')
        parts.append(f'### {title}\n' if markdown else f'{title}\n{"=" * len(title)}')
        body = []
        for i, e in enumerate(rk.entries, 1):
            if len(e.runs) > 1:
                runs = (f'{len(e.runs)} x {e.runs_what}: median {sig(statistics.median(e.runs))}'
                        f' [{sig(min(e.runs))}, {sig(max(e.runs))}]')
            else:
                runs = f'1 {e.runs_what}'
            rng = (sig(e.obf_min) if e.cases == 1
                   else f'{sig(e.obf_min)} .. {sig(e.obf_max)}')
            cases = str(e.cases) + (f' ({e.chaotic_cases} chaotic)' if e.chaotic_cases else '')
            body.append([str(i), label(e.controller), sig(e.obf_median), rng, cases,
                         runs, sig(e.paper_obf) or '-', sig(e.obf_ratio) or '-',
                         sig(e.iae_ratio) or '-'])
        parts.append(render_table(RANK_HEAD, body, markdown=markdown))
        parts += ['', ('**Verdict:** ' if markdown else 'verdict: ') + rk.verdict.text, '']
    return '\n'.join(parts).rstrip() + '\n'


RANKING_NOTE = ('Controllers by median OBF over the study\'s cases (range: min .. max over '
                'cases; a chaotic case counts by its ensemble median; OBF/paper, IAE/paper: '
                'median over cases of ours over the paper\'s). '
                'The order of the table is no claim. A run is one tuned gain set; the verdict '
                'claims A < B only when the seeded 95 % bootstrap interval over runs of '
                'mean log10 OBF_B - mean log10 OBF_A excludes zero, and claims nothing when a '
                'tuning did not converge or a controller has one run '
                '(fost_study.analysis.ranking).')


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
                   figures: Sequence[Path] = (), preamble: str = '',
                   rankings: Sequence[StudyRanking] = ()) -> None:
    """Write ``summary.md``: ranking and verdicts, tables, improvements, figures."""
    parts = [f'# {title}', '']
    if preamble:
        parts += [preamble, '']
    if rankings:
        parts += ['## Ranking', '', RANKING_NOTE, '', ranking_tables(rankings, markdown=True)]
    parts += ['## Results', '',
              'IAE in rad·s on the true joint positions, IACCO in N·m·s on the applied torque, '
              'OBF = 0.999 IAE + 0.001 IACCO; 3 significant digits (summary.csv has them all). '
              'IAE = IAE1 + IAE2 + IAE3. OBF/paper, IAE/paper: ours over the paper\'s. '
              'TVr max: the largest over the links of the total variation of the applied torque '
              '(IACCO / h, N·m) over that of the reference\'s inverse-dynamics torque on the '
              'nominal arm (1 = as smooth as the task needs; summary.csv has tv1..3, '
              'tv_ratio1..3 and chatter = mean max(0, ratio - 1)). "-" where the paper gives '
              'no number (its OBF tables 6, 8, 10, 12, 14 are lost).', '']
    if any(r.get('ensemble') for r in rows):
        n = sum(bool(r.get('chaotic')) for r in rows)
        parts += [f'Chaos: {n} of {len(rows)} cell(s) chaotic. Each cell was also run with '
                  'copies of its gains perturbed by 1e-12 relative (summary.csv: ensemble, '
                  'obf_spread); where the OBF moved by more than 1e-6 relative the cell is '
                  'flagged chaotic and its OBF (and OBF/paper, the ranking) is the ensemble '
                  'median, [min .. max] its range; its other columns are the run of the gains '
                  'themselves (obf_run its OBF).', '']
    parts += [markdown_table(rows), '']
    imp = improvements(rows)
    if imp:
        parts += ['## OBF improvement of FOSTFPID', '',
                  '| study | case | over | ours (%) | paper (%) |', '|---|---|---|---|---|']
        for i in imp:
            case = case_label(i['study'], i['magnitude'], i['case_id'])
            parts.append(f"| {i['study']} | {case} | {label(i['over'])} | "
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


def ranking_doc(rankings: Sequence[StudyRanking]) -> list[dict[str, Any]]:
    """Return the rankings as JSON-ready dicts (``summary.json``'s ``ranking``)."""
    import dataclasses

    return [{'study': rk.study, 'reading': rk.reading, 'verdict': rk.verdict.text,
             'order': list(rk.verdict.order),
             'intervals': [list(x) for x in rk.verdict.intervals],
             'entries': [dataclasses.asdict(e) for e in rk.entries]} for rk in rankings]


def write_json(rows: Sequence[dict[str, Any]], path: Path,
               rankings: Sequence[StudyRanking] = (), **extra: Any) -> None:
    """Write ``summary.json``: rows, improvements, the ranking and anything in ``extra``."""
    doc = {'rows': list(rows), 'improvements': improvements(rows),
           'ranking': ranking_doc(rankings), **extra}
    path.write_text(json.dumps(doc, indent=2, default=str) + '\n', encoding='utf8')


def print_table(rows: Sequence[dict[str, Any]],
                rankings: Sequence[StudyRanking] = ()) -> str:
    """Return the results tables as fixed-width text (the cells of ``summary.md``).

    Then the ranking with its verdicts when ``rankings`` are given.
    """
    text = results_tables(rows, markdown=False)
    if rankings:
        text += '\nRanking\n-------\n' + ranking_tables(rankings, markdown=False)
    return text.rstrip()
