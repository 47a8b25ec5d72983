"""The campaign's outputs: ``reproduction.csv``, the comparison figures and ``summary.md``."""

from __future__ import annotations

import csv
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

__all__ = ['CSV_COLUMNS', 'write_csv', 'write_figures', 'write_summary']

#: Columns of ``reproduction.csv`` (one row per reading, study, case and controller).
CSV_COLUMNS: tuple[str, ...] = (
    'reading', 'study', 'case', 'magnitude', 'controller', 'iae1', 'iae2', 'iae3', 'iacco',
    'obf', 'diverged', 'paper_iae1', 'paper_iae2', 'paper_iae3', 'paper_obf', 'scored_on',
    'optimizer', 'tuning_converged', 'tuning_spread', 'tuning_seeds')


def _text(v: Any) -> str:
    if v is None:
        return ''
    if isinstance(v, bool):
        return 'true' if v else 'false'
    if isinstance(v, float):
        return '' if math.isnan(v) else repr(v)
    return str(v)


def write_csv(path: Path, rows: Sequence[Mapping[str, Any]]) -> None:
    """Write ``rows`` with :data:`CSV_COLUMNS` (floats as ``repr``, so the bits round-trip)."""
    tmp = path.with_name(path.name + '.tmp')
    with open(tmp, 'w', newline='', encoding='utf8') as f:
        w = csv.writer(f, lineterminator='\n')
        w.writerow(CSV_COLUMNS)
        for row in rows:
            w.writerow([_text(row.get(c)) for c in CSV_COLUMNS])
    tmp.replace(path)


FIGURES = {
    'median_abs_log10': ('fig_median_log_ratio.png', 'median |log10(ours / paper)| over cells',
                         'median |log10 ratio|'),
    'within_2x': ('fig_within_2x.png', 'share of table cells within 2x of the paper',
                  'share of cells'),
    'order_share': ('fig_order_match.png', "cases whose controllers' order matches the paper",
                    'share of cases'),
}


def write_figures(out: Path, stats: Mapping[str, Mapping[str, Any]],
                  cells: Mapping[str, Sequence[tuple[float, float]]]) -> dict[str, str]:
    """Bar charts of the three figures per reading and an ours-vs-paper scatter per reading.

    Returns ``{figure key: file name}`` (relative to ``out``).
    """
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    names = list(stats)
    files: dict[str, str] = {}
    for key, (fname, title, ylabel) in FIGURES.items():
        vals = []
        for n in names:
            s = stats[n]
            if key == 'order_share':
                vals.append(s['order_matches'] / s['order_cases'] if s['order_cases'] else 0.0)
            else:
                v = s[key]
                vals.append(v if math.isfinite(v) else 0.0)
        fig, ax = plt.subplots(figsize=(max(4.0, 1.1 * len(names) + 2), 3.4))
        ax.bar(range(len(names)), vals, color='tab:blue')
        ax.set_xticks(range(len(names)), names, rotation=30, ha='right', fontsize=8)
        ax.set_ylabel(ylabel)
        ax.set_title(title, fontsize=10)
        for i, n in enumerate(names):
            s = stats[n]
            label = (f'{s["order_matches"]}/{s["order_cases"]}' if key == 'order_share'
                     else f'{vals[i]:.2f}')
            ax.annotate(label, (i, vals[i]), ha='center', va='bottom', fontsize=8)
        fig.tight_layout()
        fig.savefig(out / fname, dpi=110)
        plt.close(fig)
        files[key] = fname
    for n in names:
        pairs = [(o, p) for o, p in cells.get(n, ()) if math.isfinite(o) and o > 0]
        fig, ax = plt.subplots(figsize=(4.2, 4.0))
        if pairs:
            o, p = zip(*pairs, strict=True)
            ax.loglog(p, o, '.', ms=4)
            lo, hi = min(min(o), min(p)), max(max(o), max(p))
            ax.loglog([lo, hi], [lo, hi], 'k-', lw=0.8)
            ax.loglog([lo, hi], [2 * lo, 2 * hi], 'k:', lw=0.6)
            ax.loglog([lo, hi], [lo / 2, hi / 2], 'k:', lw=0.6)
        ax.set_xlabel('paper')
        ax.set_ylabel('ours')
        ax.set_title(f'{n}: table cells (IAE rad*s, OBF)', fontsize=9)
        fig.tight_layout()
        fname = f'fig_scatter_{n}.png'
        fig.savefig(out / fname, dpi=110)
        plt.close(fig)
        files[f'scatter_{n}'] = fname
    return files


def _fmt(v: Any, spec: str = '.3g') -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return 'n/a'
    return format(v, spec)


def write_summary(path: Path, *, settings: Mapping[str, Any], readings: Mapping[str, Any],
                  stats: Mapping[str, Mapping[str, Any]], tuning: Sequence[Mapping[str, Any]],
                  figures: Mapping[str, str], notes: Sequence[str]) -> None:
    """Write ``summary.md``: scope and budget, tuning verdicts, the comparison, the figures."""
    lines = ['# Reproduction campaign', '']
    if settings.get('quick'):
        lines += ['**--quick run**: a reduced budget for tests and CI, not a reproduction: '
                  f'{settings["duration"]:g} s episodes (paper 10 s), '
                  f'{settings["cases_per_study"]} cases per study, '
                  f'optimizer {settings["optimizer"]}, seeds {settings["seeds"]}. Its numbers '
                  'are not comparable with the paper and support no claim.', '']
    if settings.get('sessions'):
        lines += [f'- computed: {settings["episodes"]:,.0f} episodes in '
                  f'{settings["wall_time_s"] / 3600:.2f} h of wall time over '
                  f'{settings["sessions"]} run(s) of the command']
    lines += [f'- episodes: {settings["duration"]:g} s; cases per study: '
              f'{settings["cases_per_study"] or "all (paper sweeps)"}',
              f'- optimizer: {settings["optimizer"]}; seeds {settings["seeds"]}',
              f'- controllers: {", ".join(settings["controllers"])}',
              f'- studies: {", ".join(settings["studies"])}', '']
    lines += notes and ['## Notes', '', *[f'- {n}' for n in notes], ''] or []
    lines += ['## Readings', '', '| reading | changes from as printed |', '|---|---|']
    for name, changes in readings.items():
        text = ', '.join(f'{k} = {v}' for k, v in changes.items()) or '(as printed)'
        lines.append(f'| {name} | {text} |')
    lines += ['', '## Tuning (tracking case, tuned once, never re-tuned)', '',
              '| tuning reading | controller | best OBF per seed | spread | verdict |',
              '|---|---|---|---|---|']
    for t in tuning:
        c = t['convergence']
        verdict = 'converged' if c['converged'] else 'not converged'
        if t.get('label'):
            verdict += f' ({t["label"]})'
        best = ', '.join(_fmt(v, '.4g') for v in c['best'])
        lines.append(f'| {t["reading_label"]} | {t["controller"]} | {best} | '
                     f'{_fmt(c["spread"])} | {verdict} |')
    lines += ['', 'A claim that one controller beats another is made only from converged '
              'results (all three seeds within 5 %), or from the paper-budget cuckoo search as '
              'mean +- sd over >= 5 seeds, labelled so.', '',
              '## Comparison with the paper', '',
              '| reading | cells | median abs log10(ours/paper) | within 2x | order matches |',
              '|---|---|---|---|---|']
    for name, s in stats.items():
        lines.append(f'| {name} | {s["cells"]} | {_fmt(s["median_abs_log10"])} | '
                     f'{_fmt(s["within_2x"], ".0%")} | {s["order_matches"]}/'
                     f'{s["order_cases"]} |')
    lines += ['', '## Figures', '']
    for key in ('median_abs_log10', 'within_2x', 'order_share'):
        if key in figures:
            lines.append(f'![{key}]({figures[key]})')
    for name in stats:
        if f'scatter_{name}' in figures:
            lines.append(f'![{name}]({figures[f"scatter_{name}"]})')
    lines.append('')
    path.write_text('\n'.join(lines), encoding='utf8')
