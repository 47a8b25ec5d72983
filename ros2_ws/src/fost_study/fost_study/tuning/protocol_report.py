"""The tuning protocol's verdicts from its stored runs: convergence, rankings, curves.

Definitions (stated in the report as well):

* ``best_r(B)``: the best objective run ``r`` found within its first ``B`` episodes (its
  anytime record); the budgets are ``k D`` for ``k = 3, 10, 30, 100, 300`` (``D`` the
  search dimension) and the run's full budget ``B_max``.
* **Converged** (a group at ``B_max``): doubling the total budget improves the best found by
  less than 2 % -- ``min_r best_r(B_max) >= 0.98 min_r best_r(B_max / 2)`` (all runs, each at
  half and at full budget) -- and at least 3 runs end within 5 % of the group's best.
* **Rankings** at a stated budget: :func:`fost_study.analysis.ranking.order_verdict` on the
  runs' ``best_r(B)`` (percentile-bootstrap interval of the difference of mean ``log10``
  objectives, 95 %); "A < B" only where that interval excludes zero. Over the converged bests
  a ranking is claimed only when every group converged.
* Fixed-target view: the ECDF over (run, target) pairs of the episodes a run needs to reach a
  target, targets log-spaced between the groups' best and 10x their median final value.
* Against the paper: :mod:`fost_study.tuning.protocol_paper` (intervals over draws of one run
  per controller).
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from fost_study.tuning.protocol import Group, load_runs
from fost_study.tuning.records import json_dump

__all__ = ['BUDGET_FACTORS', 'best_at', 'converged', 'group_summary', 'write_report']

#: Budgets ``k D`` of the fixed-budget view.
BUDGET_FACTORS = (3, 10, 30, 100, 300)
#: Convergence: the doubling gain below which a group has converged, and the agreement band.
DOUBLING_GAIN = 0.02
AGREEMENT = 0.05
MIN_AGREEING = 3


def best_at(run: dict[str, Any], budget: int) -> float:
    """Best objective of ``run`` within its first ``budget`` episodes (inf if none)."""
    best = math.inf
    for n, f in run['anytime']:
        if n > budget:
            break
        if f is not None and f < best:
            best = float(f)
    return best


def converged(runs: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Return the convergence block of a group (see the module docstring)."""
    if not runs:
        return {'converged': False, 'reason': 'no runs'}
    bmax = min(int(r['evaluations']) for r in runs)
    full = [best_at(r, bmax) for r in runs]
    half = [best_at(r, bmax // 2) for r in runs]
    best, best_half = min(full), min(half)
    gain = 1.0 - best / best_half if math.isfinite(best_half) and best_half > 0 else math.inf
    agreeing = sum(1 for f in full if f <= best * (1.0 + AGREEMENT))
    ok = bool(gain < DOUBLING_GAIN and agreeing >= MIN_AGREEING)
    return {'converged': ok, 'budget': bmax, 'best': best, 'best_at_half_budget': best_half,
            'doubling_gain': gain, 'runs_within_5pct': agreeing, 'runs': len(runs),
            'rule': f'best(B) >= {1 - DOUBLING_GAIN:g} best(B/2) over all runs and >= '
                    f'{MIN_AGREEING} runs within {AGREEMENT:.0%} of the best'}


def _quartiles(v: Sequence[float]) -> tuple[float, float, float]:
    a = np.asarray(v, dtype=float)
    q = np.percentile(a, [25, 50, 75]) if np.all(np.isfinite(a)) else (math.inf,) * 3
    return float(q[0]), float(q[1]), float(q[2])


def _median_ci(v: Sequence[float], seed: int = 0,
               n_boot: int = 4000) -> tuple[float | None, float | None]:
    """Percentile-bootstrap 95 % interval of the median of ``v``.

    ``(None, None)`` when there is no interval: fewer than 2 runs, or a non-finite one.
    """
    a = np.asarray(v, dtype=float)
    if a.size < 2 or not np.all(np.isfinite(a)):
        return None, None
    rng = np.random.default_rng(seed)
    med = np.median(a[rng.integers(0, a.size, (n_boot, a.size))], axis=1)
    lo, hi = np.percentile(med, [2.5, 97.5])
    return float(lo), float(hi)


def group_summary(group: Group, runs: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Per-group figures: budgets, fixed-budget quartiles, final values, convergence."""
    if not runs:
        return {'group': group.label, 'runs': 0}
    dim = int(runs[0]['dimension'])
    bmax = min(int(r['evaluations']) for r in runs)
    budgets = sorted({k * dim for k in BUDGET_FACTORS if k * dim <= bmax} | {bmax})
    fixed = []
    for b in budgets:
        vals = [best_at(r, b) for r in runs]
        q1, med, q3 = _quartiles(vals)
        fixed.append({'episodes': b, 'k': b / dim, 'q1': q1, 'median': med, 'q3': q3,
                      'min': min(vals)})
    final = [best_at(r, bmax) for r in runs]
    lo, hi = _median_ci(final)
    best_run = min(runs, key=lambda r: best_at(r, bmax))
    return {
        'group': group.label, 'controller': group.controller, 'reading': group.reading,
        'objective': group.objective, 'runs': len(runs), 'dimension': dim, 'budget': bmax,
        'seeds': [int(r['seed']) for r in runs], 'final': final,
        'final_median': statistics.median(final), 'final_median_ci95': [lo, hi],
        'final_min': min(final), 'final_max': max(final), 'fixed_budget': fixed,
        'convergence': converged(runs), 'best_seed': int(best_run['seed']),
        'best_vector': best_run['best_vector'],
        'episodes': int(sum(int(r['evaluations']) for r in runs)),
        'wall_time_s': float(sum(float(r['wall_time_s']) for r in runs)),
    }


def _fmt(x: float | None) -> str:
    if x is None:
        return '-'
    return f'{x:.3g}' if math.isfinite(x) else 'inf'


def _rankings(summaries: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Fixed-budget and converged-best verdicts per (reading, objective)."""
    from fost_study.analysis.ranking import order_verdict

    out = []
    keys = sorted({(s['reading'], s['objective']) for s in summaries if s.get('runs')})
    for reading, objective in keys:
        # FOFPID has no alpha: its one group serves both readings.
        cell = [s for s in summaries if s.get('runs') and s['objective'] == objective
                and (s['reading'] == reading or s['controller'] == 'fofpid')]
        if len(cell) < 2:
            continue
        budget = min(s['budget'] for s in cell)
        runs = {s['controller']: [v for v in s['final']] for s in cell}
        fixed = order_verdict(runs)
        conv = order_verdict(runs, converged={s['controller']: s['convergence']['converged']
                                              for s in cell})
        out.append({'reading': reading, 'objective': objective, 'budget': budget,
                    'fixed_budget_verdict': fixed.text,
                    'intervals': [list(iv) for iv in fixed.intervals],
                    'converged_verdict': conv.text})
    return out


def _linestyle(s: dict[str, Any]) -> str:
    """Solid: default reading; dashed: as printed; dotted / dash-dot: another objective."""
    if s['objective'] != 'paper':
        return ':' if s['reading'] == 'default' else '-.'
    return '-' if s['reading'] == 'default' else '--'


def _figures(out: Path, summaries: Sequence[dict[str, Any]],
             runs_of: dict[str, list[dict[str, Any]]]) -> list[str]:
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    from fost_study.analysis.style import colour, label

    made = []
    fig, ax = plt.subplots(figsize=(7.2, 4.2), dpi=100)
    for s in summaries:
        if not s.get('runs'):
            continue
        runs = runs_of[s['group']]
        grid = np.unique(np.geomspace(max(1, s['dimension']), s['budget'], 60).astype(int))
        vals = np.array([[best_at(r, int(b)) for b in grid] for r in runs])
        q1, med, q3 = (np.percentile(vals, q, axis=0) for q in (25, 50, 75))
        ls = _linestyle(s)
        name = f'{label(s["controller"])} ({s["reading"]}, {s["objective"]})'
        ax.plot(grid / s['dimension'], med, ls, color=colour(s['controller']),
                label=f'{name}, median of {s["runs"]}')
        ax.fill_between(grid / s['dimension'], q1, q3, color=colour(s['controller']),
                        alpha=0.15, lw=0)
    ax.set_xscale('log')
    ax.set_yscale('log')
    ax.set_xlabel('episodes / D')
    ax.set_ylabel('best objective so far (OBF)')
    ax.set_title('Anytime curves: median and quartiles over runs')
    ax.grid(True, which='both', alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / 'fig_anytime.png')
    plt.close(fig)
    made.append('fig_anytime.png')

    finals = [v for s in summaries if s.get('runs') for v in s['final'] if math.isfinite(v)]
    if finals:
        lo = min(finals)
        hi = 10.0 * statistics.median(finals)
        targets = np.geomspace(lo, hi, 30)
        fig, ax = plt.subplots(figsize=(7.2, 4.2), dpi=100)
        for s in summaries:
            if not s.get('runs'):
                continue
            runs = runs_of[s['group']]
            hits = []
            for r in runs:
                for t in targets:
                    n = next((int(n) for n, f in r['anytime'] if f is not None and f <= t), None)
                    hits.append(math.inf if n is None else n / s['dimension'])
            h = np.sort(np.asarray(hits))
            y = np.arange(1, h.size + 1) / h.size
            ok = np.isfinite(h)
            ls = _linestyle(s)
            ax.step(h[ok], y[ok], ls, where='post', color=colour(s['controller']),
                    label=f'{label(s["controller"])} ({s["reading"]}, {s["objective"]})')
        ax.set_xscale('log')
        ax.set_xlabel('episodes / D')
        ax.set_ylabel('fraction of (run, target) pairs reached')
        ax.set_title(f'ECDF over {targets.size} targets {lo:.3g} .. {hi:.3g} (OBF)')
        ax.grid(True, which='both', alpha=0.3)
        ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(out / 'fig_ecdf.png')
        plt.close(fig)
        made.append('fig_ecdf.png')
    return made


def write_report(out: Path, groups: Sequence[Group], runs: int) -> Path:
    """Write ``report.md``, ``summary.json`` and the figures of the stored runs; return the md."""
    from fost_study.analysis.style import label

    runs_of = {g.label: load_runs(out, g) for g in groups}
    summaries = [group_summary(g, runs_of[g.label]) for g in groups]
    ranks = _rankings(summaries)
    figs = _figures(out, summaries, runs_of) if any(s.get('runs') for s in summaries) else []
    lines = ['# Tuning protocol: independent IPOP-CMA-ES runs per controller and reading', '',
             __doc__.split('\n\n', 1)[1].strip(), '']
    lines += ['## Groups', '',
              f'| group | runs (of {runs}) | D | budget | final median [95 % CI] | min .. max '
              '| converged | doubling gain | runs within 5 % |',
              '|---|---|---|---|---|---|---|---|---|']
    for s in summaries:
        if not s.get('runs'):
            lines.append(f'| {s["group"]} | 0 | | | | | | | |')
            continue
        c = s['convergence']
        lo, hi = s['final_median_ci95']
        lines.append(
            f'| {s["group"]} | {s["runs"]} | {s["dimension"]} | {s["budget"]} | '
            f'{_fmt(s["final_median"])} [{_fmt(lo)}, {_fmt(hi)}] | '
            f'{_fmt(s["final_min"])} .. {_fmt(s["final_max"])} | '
            f'{"yes" if c["converged"] else "no"} | {c["doubling_gain"]:.1%} | '
            f'{c["runs_within_5pct"]} |')
    lines += ['', '## Fixed budgets (median [quartiles] of the best so far over runs)', '']
    for s in summaries:
        if not s.get('runs'):
            continue
        cells = ', '.join(f'{f["episodes"]} ({f["k"]:g} D): {_fmt(f["median"])} '
                          f'[{_fmt(f["q1"])}, {_fmt(f["q3"])}]' for f in s['fixed_budget'])
        lines.append(f'- **{s["group"]}**: {cells}')
    lines += ['', '## Rankings', '']
    if not ranks:
        lines.append('Fewer than two groups share a reading and objective: nothing to rank.')
    for r in ranks:
        lines.append(f'- {r["reading"]} reading, {r["objective"]} objective, at '
                     f'{r["budget"]} episodes a run: **{r["fixed_budget_verdict"]}**; over the '
                     f'converged bests: {r["converged_verdict"]}.')
        for a, b, lo, hi in r['intervals']:
            lines.append(f'  - mean log10 OBF of {label(b)} minus {label(a)}: 95 % interval '
                         f'[{lo:+.3f}, {hi:+.3f}] decades')
    from fost_study.tuning.protocol_paper import paper_distance

    paper = paper_distance(out, groups)
    lines += ['', '## Against the paper, per reading', '']
    if not paper['readings']:
        lines.append('No reading has runs of all three fuzzy controllers yet.')
    for reading, r in paper['readings'].items():
        lines.append(
            f'- **{reading}** (runs {r["runs"]}): median cell |log10(ours / paper)| '
            f'{r["median_abs_log10"]:.2f} (95 % of draws {r["ci95"][0]:.2f} .. '
            f'{r["ci95"][1]:.2f}); cases in the paper\'s order {r["order_matches_median"]:g} '
            f'of {r["order_cases"]} (95 %: {r["order_matches_ci95"][0]:g} .. '
            f'{r["order_matches_ci95"][1]:g}; chance {r["order_chance"]:.1f})')
    for d in paper['differences']:
        lines.append(f'- {d["a"]} minus {d["b"]}: 95 % interval [{d["ci95"][0]:+.2f}, '
                     f'{d["ci95"][1]:+.2f}] decades: {d["verdict"]}')
    total_eps = sum(s.get('episodes', 0) for s in summaries)
    total_s = sum(s.get('wall_time_s', 0.0) for s in summaries)
    lines += ['', f'Episodes in all: {total_eps:,}; wall time {total_s / 3600:.2f} h.', '']
    lines += [f'![{f}]({f})' for f in figs]
    md = out / 'report.md'
    md.write_text('\n'.join(lines) + '\n', encoding='utf8')
    json_dump(out / 'summary.json', {'groups': summaries, 'rankings': ranks,
                                     'paper_distance': paper, 'figures': figs})
    return md
