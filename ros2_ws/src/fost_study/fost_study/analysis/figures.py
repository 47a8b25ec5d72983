"""Figures like the paper's (matplotlib, Agg backend, PNG).

Per case (the runs of one study case, one per controller):

* ``tracking_<case>.png`` — reference vs. actual position per link (Figs. 15, 26, 33, 40);
* ``control_<case>.png`` — controller output ``u`` per link (Figs. 16, 27, 34, 41);
* ``error_<case>.png`` — tracking error ``r - theta`` per link (Figs. 17, 28, 35, 42);
* ``xy_<case>.png`` — end-effector X–Y path, reference and actual (Figs. 18, 29, 36, 43);
* ``bars_<case>.png`` — per-link IAE and total OBF, ours and the paper's (Figs. 14, 25, 32, 39);
* ``internals_<case>_<controller>.png`` — error, fractional derivative ``D^mu e``, layer-I output
  ``U`` and self-tuning gain ``alpha`` over time per link (Figs. 19-21), where recorded.

Per study with several cases: ``obf_vs_<study>.png`` — OBF against the study magnitude, ours
(solid) and the paper's (dashed, where it survives) on the same axes (Figs. 23, 24, 30, 38, 44);
``iae_vs_<study>.png`` the same for the total IAE (the paper's IAE tables all survive).
"""

from __future__ import annotations

import math
import re
from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .paper import load_paper_tables, paper_study  # noqa: E402
from .report import CONTROLLER_ORDER  # noqa: E402
from .run import RunData  # noqa: E402

__all__ = ['case_figures', 'study_figures', 'write_figures']

_COLORS = {'fostfpid': 'tab:blue', 'fofpid': 'tab:orange', 'iostfpid': 'tab:green',
           'pid': 'tab:gray', 'computed_torque': 'tab:purple'}
_LABELS = {'fostfpid': 'FOSTFPID', 'fofpid': 'FOFPID', 'iostfpid': 'IOSTFPID', 'pid': 'PID',
           'computed_torque': 'computed torque'}
_X_LABEL = {'input_disturbance': 'disturbance magnitude A (N·m)',
            'output_disturbance': 'pulse magnitude A', 'noise': 'noise fraction per',
            'mass': 'mass of link 3 m3 (kg)', 'tracking': 'case'}


def _slug(text: str) -> str:
    return re.sub(r'[^A-Za-z0-9._+-]+', '_', text).strip('_') or 'run'


def _case_name(run: RunData) -> str:
    if run.case_id:
        return _slug(run.case_id)
    if run.study and run.magnitude is not None:
        return _slug(f'{run.study}_{run.magnitude:g}')
    return _slug(run.study or Path(run.source).name or 'run')


def _order(runs: Sequence[RunData]) -> list[RunData]:
    return sorted(runs, key=lambda r: (CONTROLLER_ORDER.index(r.controller)
                                       if r.controller in CONTROLLER_ORDER else 9, r.source))


def _label(run: RunData) -> str:
    return _LABELS.get(run.controller, run.controller)


def _save(fig: Any, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _per_link(runs: Sequence[RunData], title: str, ylabel: str, values: Any, path: Path,
              reference: bool = False) -> Path:
    fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    for i, ax in enumerate(axes):
        for run in runs:
            ax.plot(run.t, values(run)[:, i], lw=1.0, color=_COLORS.get(run.controller),
                    label=_label(run))
        if reference:
            ax.plot(runs[0].t, runs[0].r[:, i], 'k--', lw=1.0, label='reference', zorder=3)
        ax.set_ylabel(f'link {i + 1}: {ylabel}')
        ax.grid(True, alpha=0.3)
    axes[0].set_title(title)
    axes[0].legend(loc='best', fontsize=8)
    axes[-1].set_xlabel('t (s)')
    return _save(fig, path)


def case_figures(runs: Sequence[RunData], out: Path) -> list[Path]:
    """Figures of one case (several controllers); returns the files written."""
    runs = _order(runs)
    name = _case_name(runs[0])
    title = name.replace('_', ' ')
    files = [
        _per_link(runs, f'Trajectory tracking — {title}', 'theta (rad)', lambda r: r.theta,
                  out / f'tracking_{name}.png', reference=True),
        _per_link(runs, f'Controller output — {title}', 'u (N·m)', lambda r: r.u,
                  out / f'control_{name}.png'),
        _per_link(runs, f'Error — {title}', 'r - theta (rad)', lambda r: r.r - r.theta,
                  out / f'error_{name}.png'),
    ]
    fig, ax = plt.subplots(figsize=(6, 6))
    _, ref = runs[0].end_effector()
    for run in runs:
        xy, _ = run.end_effector()
        ax.plot(xy[:, 0], xy[:, 1], lw=1.0, color=_COLORS.get(run.controller), label=_label(run))
    ax.plot(ref[:, 0], ref[:, 1], 'k--', lw=1.0, label='reference', zorder=3)
    ax.set_xlabel('X (m)')
    ax.set_ylabel('Y (m)')
    ax.set_aspect('equal', adjustable='datalim')
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(f'End-effector X–Y — {title}')
    files.append(_save(fig, out / f'xy_{name}.png'))

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4))
    width = 0.8 / max(len(runs), 1)
    paper = load_paper_tables()
    for j, run in enumerate(runs):
        m = run.metrics()
        x = np.arange(3) + (j - (len(runs) - 1) / 2) * width
        ax1.bar(x, m.iae, width, color=_COLORS.get(run.controller), label=_label(run))
        ax2.bar(j - 0.2, float(m.obf), 0.4, color=_COLORS.get(run.controller))
        pr = _paper(paper, run)
        if pr is not None and math.isfinite(pr.obf):
            ax2.bar(j + 0.2, pr.obf, 0.4, color=_COLORS.get(run.controller), alpha=0.4,
                    hatch='//', edgecolor='k')
        if pr is not None and all(math.isfinite(v) for v in pr.iae):
            ax1.scatter(x, pr.iae, marker='_', s=200, color='k', zorder=3,
                        label='paper' if j == 0 else None)
    ax1.set_xticks(range(3), ['link 1', 'link 2', 'link 3'])
    ax1.set_ylabel('IAE (rad·s)')
    ax1.legend(fontsize=8)
    ax2.set_xticks(range(len(runs)), [_label(r) for r in runs])
    ax2.set_ylabel('OBF (solid: ours, hatched: paper)')
    for ax in (ax1, ax2):
        ax.grid(True, axis='y', alpha=0.3)
    fig.suptitle(f'IAE and OBF — {title}')
    files.append(_save(fig, out / f'bars_{name}.png'))

    for run in runs:
        if not run.internals:
            continue
        cols = [('e', 'e (rad)'), ('de', 'D^mu e'), ('U', 'U'), ('alpha', 'alpha')]
        fig, axes = plt.subplots(3, 4, figsize=(14, 8), sharex=True)
        for i in range(3):
            for c, (key, lab) in enumerate(cols):
                ax = axes[i, c]
                ax.plot(run.t, run.internals[key][:, i], lw=0.9,
                        color=_COLORS.get(run.controller))
                ax.set_ylabel(f'link {i + 1}: {lab}')
                ax.grid(True, alpha=0.3)
        for ax in axes[-1]:
            ax.set_xlabel('t (s)')
        fig.suptitle(f'{_label(run)}: error, fractional derivative, U, alpha — {title}')
        files.append(_save(fig, out / f'internals_{name}_{_slug(run.controller)}.png'))
    return files


def _paper(paper: Any, run: RunData) -> Any:
    from .paper import paper_row

    return paper_row(run.study, run.magnitude, run.controller, paper)


def study_figures(rows: Sequence[dict[str, Any]], out: Path) -> list[Path]:
    """``obf_vs_<study>.png`` and ``iae_vs_<study>.png`` for every study with >= 2 cases.

    Ours solid, the paper's dashed (OBF only where its table survives: Table 16; IAE = IAE_1 +
    IAE_2 + IAE_3 of Tables 7, 9, 11, 13, 15).
    """
    by_study: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for r in rows:
        if r['study'] and r['magnitude'] is not None:
            by_study[r['study']].append(r)
    files = []
    paper = load_paper_tables()
    for study, srows in by_study.items():
        if len({r['magnitude'] for r in srows}) < 2:
            continue
        mags = sorted({r['magnitude'] for r in srows})
        for metric, ylabel in (('obf', 'OBF'), ('iae', 'IAE = IAE1 + IAE2 + IAE3 (rad·s)')):
            fig, ax = plt.subplots(figsize=(8, 5))
            for ctrl in CONTROLLER_ORDER:
                pts = sorted((r['magnitude'], r[metric]) for r in srows
                             if r['controller'] == ctrl)
                if pts:
                    ax.plot(*zip(*pts, strict=True), 'o-', color=_COLORS[ctrl],
                            label=f'{_LABELS[ctrl]} (ours)')
                ppts = []
                for m in mags:
                    name = paper_study(study, m)
                    for p in paper:
                        if (p.study == name and p.controller == ctrl and p.x is not None
                                and math.isclose(p.x, m)):
                            v = p.obf if metric == 'obf' else p.iae_total
                            if math.isfinite(v):
                                ppts.append((m, v))
                if ppts:
                    ax.plot(*zip(*ppts, strict=True), 's--', color=_COLORS[ctrl], alpha=0.6,
                            label=f'{_LABELS[ctrl]} (paper)')
            vals = [r[metric] for r in srows if r[metric] > 0]
            if vals and max(vals) / min(vals) > 50:
                ax.set_yscale('log')
            ax.set_xlabel(_X_LABEL.get(study, 'magnitude'))
            ax.set_ylabel(ylabel)
            ax.set_title(f'{metric.upper()} vs. magnitude — {study.replace("_", " ")}')
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=8)
            files.append(_save(fig, out / f'{metric}_vs_{_slug(study)}.png'))
    return files


def write_figures(runs: Sequence[RunData], rows: Sequence[dict[str, Any]], out: Path,
                  *, per_case: bool | Sequence[str] = True, animate: bool = False) -> list[Path]:
    """All figures for ``runs`` into ``out`` (created).

    ``per_case`` is True (every case), False (none: only the study plots), or a list of case
    names to draw (a full study has 10-20 cases; the per-case figures of all would be many).
    ``animate``: also ``arm_<case>.gif`` for the cases drawn
    (:func:`fost_study.analysis.animation.write_animations`, about 10 s each).
    """
    out.mkdir(parents=True, exist_ok=True)
    groups: dict[str, list[RunData]] = defaultdict(list)
    for run in runs:
        groups[_case_name(run)].append(run)
    files: list[Path] = []
    for name, group in groups.items():
        if per_case is True or (per_case and name in per_case):
            files += case_figures(group, out)
            if animate:
                from .animation import write_animations

                files += write_animations(group, out)
    files += study_figures(rows, out)
    return files
