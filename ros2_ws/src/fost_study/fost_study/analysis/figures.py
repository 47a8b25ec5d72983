"""Figures like the paper's (matplotlib, Agg backend, PNG), drawn so the small numbers show.

Every controller keeps its colour and line style in every figure
(:data:`fost_study.analysis.style.CONTROLLER_STYLE`), every axes has a legend, and in the
disturbance studies the window where the disturbance acts is shaded in every time plot.

Per case (:func:`case_figures`, the runs of one study case, one per controller):
``tracking_<case>.png`` (:func:`tracking_figure`, Figs. 15, 26, 33, 40), ``control_<case>.png``
(:func:`control_figure`, Figs. 16, 27, 34, 41), ``error_<case>.png`` (:func:`error_figure`,
Figs. 17, 28, 35, 42), ``xy_<case>.png`` (:func:`xy_figure`, Figs. 18, 29, 36, 43),
``bars_<case>.png`` (:func:`bars_figure`, Figs. 14, 25, 32, 39) and
``internals_<case>_<controller>.png`` (:func:`internals_figure`, Figs. 19-21, the fuzzy
controllers). The steady-state panels start at :data:`TRANSIENT` s; the error is taken on the
position the IAE is taken on (:attr:`RunData.iae_on`). Per study with several cases
(:func:`study_figures`): ``obf_vs_<study>.png`` and ``iae_vs_<study>.png`` against the study
magnitude (Figs. 23, 24, 30, 38, 44). :func:`write_figures` writes them all. What each figure
shows: ``docs/reproduction.md``, "One study, every controller".
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

from .animation import write_animations  # noqa: E402
from .cases import case_name as _case_name  # noqa: E402
from .cases import disturbance  # noqa: E402
from .cases import order_runs as _order  # noqa: E402
from .cases import slug as _slug  # noqa: E402
from .paper import load_paper_tables, paper_row, paper_study  # noqa: E402
from .report import controller_key  # noqa: E402
from .run import RunData  # noqa: E402
from .style import case_label, colour, label, linestyle  # noqa: E402

__all__ = ['TRANSIENT', 'case_figures', 'disturbance', 'study_figures', 'write_figures']

#: End of the start-up transient (s): the error and torque scales are taken after it.
TRANSIENT = 0.3
#: Window of the running maximum of the log-scale error plots (s).
ENVELOPE = 0.02
_X_LABEL = {'input_disturbance': 'disturbance magnitude A (N·m)',
            'output_disturbance': 'pulse magnitude A (rad)', 'noise': 'noise fraction per',
            'mass': 'mass of link 3 m3 (kg)', 'tracking': 'case',
            'loop_delay': 'loop delay d (steps of h)'}
_WINDOW = dict(color='0.85', alpha=0.6, lw=0, zorder=0)


def _title(run: RunData) -> str:
    study = (run.study or '').replace('_', ' ')
    return f'{study}, {case_label(run.study, run.magnitude, run.case_id)}'.strip(', ')


def _save(fig: Any, path: Path) -> Path:
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _scored(run: RunData) -> tuple[np.ndarray, str]:
    """Return the position the IAE is taken on and its name: ``theta`` or ``y``."""
    return (run.y, 'y') if run.iae_on == 'y' else (run.theta, 'theta')


def _shade(ax: Any, window: tuple[float, float] | None, first: bool = False) -> None:
    if window is not None:
        ax.axvspan(*window, **_WINDOW, label='disturbance on' if first else None)


def _envelope(x: np.ndarray, n: int) -> np.ndarray:
    """Return the maximum of ``|x|`` over blocks of ``n`` steps, held over each block."""
    a = np.abs(x)
    if n <= 1 or a.size < n:
        return a
    m = a.size // n * n
    out = np.empty_like(a)
    blocks = a[:m].reshape(-1, n).max(axis=1)
    out[:m] = np.repeat(blocks, n)
    if m < a.size:
        out[m:] = a[m:].max()
    return out


def _line(ax: Any, t: np.ndarray, y: np.ndarray, run: RunData, **kw: Any) -> None:
    ax.plot(t, y, color=colour(run.controller), ls=linestyle(run.controller),
            lw=kw.pop('lw', 1.1), label=kw.pop('label', label(run.controller)), **kw)


def _front_order(values: Sequence[np.ndarray]) -> list[float]:
    """Return a zorder per signal: the widest (largest standard deviation) at the back.

    A dense signal (a noisy torque) drawn last would hide the others; drawn first, the
    smaller ones stay visible on top of it.
    """
    spread = [float(np.nanstd(v)) if np.isfinite(v).any() else np.inf for v in values]
    rank = np.argsort(np.argsort([-x for x in spread]))
    return [2.0 + 0.01 * float(k) for k in rank]


def _steady_limits(values: Sequence[np.ndarray], pad: float = 0.08,
                   zero: bool = False) -> tuple[float, float]:
    """y-limits that hold the finite values (percentiles 0.5-99.5 %, padded; and 0 if asked)."""
    v = np.concatenate([np.asarray(x, dtype=np.float64).ravel() for x in values])
    v = v[np.isfinite(v)]
    if v.size == 0:
        return -1.0, 1.0
    lo, hi = np.percentile(v, [0.5, 99.5])
    if zero:
        lo, hi = min(lo, 0.0), max(hi, 0.0)
    span = hi - lo if hi > lo else max(abs(hi), 1e-9)
    return float(lo - pad * span), float(hi + pad * span)


def _dist_panel(ax: Any, runs: Sequence[RunData]) -> tuple[float, float] | None:
    """Draw ``d(t)`` of the case (the first run's; the same for all) on ``ax``."""
    d = disturbance(runs[0])
    if d is None:
        return None
    name, sig, window = d
    _shade(ax, window, first=True)
    ax.plot(runs[0].t, sig, color='k', lw=0.9, label=name.split(' (')[0])
    ax.set_ylabel(name, fontsize=8)
    ax.grid(True, alpha=0.3)
    ax.legend(loc='upper right', fontsize=7)
    return window


def tracking_figure(runs: Sequence[RunData], path: Path) -> Path:
    """``tracking_<case>.png``: position and reference per link, the error past the transient."""
    fig = plt.figure(figsize=(9, 10), layout='constrained')
    grid = fig.add_gridspec(6, 1, height_ratios=[3, 1.4] * 3)
    window = (disturbance(runs[0]) or (None, None, None))[2]
    t0 = runs[0].t
    top = None
    for i in range(3):
        ax = fig.add_subplot(grid[2 * i], sharex=top)
        top = top or ax
        ex = fig.add_subplot(grid[2 * i + 1], sharex=top)
        _shade(ax, window, first=True)
        _shade(ex, window)
        ax.plot(t0, runs[0].r[:, i], color='k', lw=2.4, alpha=0.35, label='reference r',
                zorder=1)
        errs = []
        front = _front_order([_scored(r)[0][r.t >= TRANSIENT, i] - r.r[r.t >= TRANSIENT, i]
                              for r in runs])
        for run, z in zip(runs, front, strict=True):
            _line(ax, run.t, run.theta[:, i], run)
            x, xname = _scored(run)
            e = x[:, i] - run.r[:, i]
            _line(ex, run.t[run.t >= TRANSIENT], e[run.t >= TRANSIENT], run, lw=0.9, zorder=z)
            errs.append(e[run.t >= TRANSIENT])
        ex.axhline(0.0, color='k', lw=0.6)
        ex.set_ylim(*_steady_limits(errs, zero=True))
        ax.set_ylim(*_steady_limits([runs[0].r[:, i]] + [r.theta[:, i] for r in runs], 0.15))
        ax.set_ylabel(f'link {i + 1}: theta (rad)')
        ex.set_ylabel(f'{xname} - r (rad),\nt >= {TRANSIENT:g} s', fontsize=8)
        for a in (ax, ex):
            a.grid(True, alpha=0.3)
        ax.legend(loc='upper right', fontsize=7, ncol=3)
        ex.legend(loc='upper right', fontsize=6, ncol=len(runs))
    fig.axes[-1].set_xlabel('t (s)')
    fig.suptitle(f'Trajectory tracking: {_title(runs[0])}')
    return _save(fig, path)


def control_figure(runs: Sequence[RunData], path: Path) -> Path:
    """``control_<case>.png``: applied torque per link, transient and steady state apart."""
    has_d = disturbance(runs[0]) is not None
    fig = plt.figure(figsize=(11, 9.5 if has_d else 8), layout='constrained')
    rows = 4 if has_d else 3
    grid = fig.add_gridspec(rows, 2, width_ratios=[1, 4],
                            height_ratios=([1.2] if has_d else []) + [2, 2, 2])
    window = None
    if has_d:
        dax = fig.add_subplot(grid[0, 1])
        window = _dist_panel(dax, runs)
        fig.add_subplot(grid[0, 0]).axis('off')
    first_left = first_right = None
    for i in range(3):
        row = i + (1 if has_d else 0)
        left = fig.add_subplot(grid[row, 0], sharex=first_left)
        right = fig.add_subplot(grid[row, 1], sharex=first_right)
        first_left, first_right = first_left or left, first_right or right
        _shade(right, window, first=True)
        steady = []
        front = _front_order([r.tau[r.t >= TRANSIENT, i] for r in runs])
        for run, z in zip(runs, front, strict=True):
            early = run.t < TRANSIENT
            _line(left, run.t[early], run.tau[early, i], run, lw=0.9, zorder=z)
            _line(right, run.t[~early], run.tau[~early, i], run, lw=0.9, zorder=z)
            steady.append(run.tau[~early, i])
        right.set_ylim(*_steady_limits(steady))
        left.set_ylabel(f'link {i + 1}: tau (N·m)')
        left.set_title(f'0-{TRANSIENT:g} s (transient)' if i == 0 else '', fontsize=8)
        right.set_title(f't >= {TRANSIENT:g} s (steady-state scale)' if i == 0 else '',
                        fontsize=8)
        for a in (left, right):
            a.grid(True, alpha=0.3)
        right.legend(loc='upper right', fontsize=7, ncol=3)
        left.legend(loc='upper right', fontsize=6)
    fig.axes[-2].set_xlabel('t (s)')
    fig.axes[-1].set_xlabel('t (s)')
    fig.suptitle(f'Applied torque tau: {_title(runs[0])}')
    return _save(fig, path)


def error_figure(runs: Sequence[RunData], path: Path) -> Path:
    """``error_<case>.png``: ``|r - theta|`` per link on a log scale, ``d(t)`` above."""
    has_d = disturbance(runs[0]) is not None
    fig, axes = plt.subplots(4 if has_d else 3, 1, figsize=(9, 10 if has_d else 8),
                             sharex=True, layout='constrained',
                             height_ratios=([1] if has_d else []) + [2, 2, 2])
    window = _dist_panel(axes[0], runs) if has_d else None
    links = axes[1:] if has_d else axes
    n = max(1, int(round(ENVELOPE / runs[0].h)))
    for i, ax in enumerate(links):
        _shade(ax, window, first=True)
        for run in runs:
            x, xname = _scored(run)
            e = _envelope(run.r[:, i] - x[:, i], n)
            _line(ax, run.t, np.where(e > 0, e, np.nan), run)
        ax.set_yscale('log')
        ax.axvline(TRANSIENT, color='k', lw=0.7, ls=':', label=f'end of transient '
                   f'({TRANSIENT:g} s)')
        ax.set_ylabel(f'link {i + 1}: |r - {xname}| (rad)')
        ax.grid(True, which='both', alpha=0.25)
        ax.legend(loc='upper right', fontsize=7, ncol=3)
    links[-1].set_xlabel('t (s)')
    fig.suptitle(f'Tracking error (largest in each {1000 * ENVELOPE:g} ms, log scale): '
                 f'{_title(runs[0])}')
    return _save(fig, path)


def _magnification(dev: float, size: float) -> float:
    """Return the power of ten nearest to making a deviation ``dev`` 5 % of a path ``size``."""
    if not (dev > 0 and math.isfinite(dev)):
        return 1.0
    return float(max(1.0, 10.0 ** round(math.log10(0.05 * size / dev))))


def xy_figure(runs: Sequence[RunData], path: Path) -> Path:
    """``xy_<case>.png``: the X-Y path with the deviation magnified; the distance over time."""
    fig, (ax, dx) = plt.subplots(1, 2, figsize=(12, 5.5), layout='constrained',
                                 width_ratios=[1, 1.3])
    paths = [(run, *run.end_effector()) for run in runs]
    _, _, ref = paths[0]
    size = float(np.ptp(ref, axis=0).max()) or 1.0
    devs = [np.linalg.norm(xy - rf, axis=1) for _, xy, rf in paths]
    steady = [d[run.t >= TRANSIENT] for (run, _, _), d in zip(paths, devs, strict=True)]
    finite = [float(np.nanmax(d)) for d in steady if d.size and np.isfinite(d).all()]
    k = _magnification(float(np.median(finite)) if finite else math.nan, size)
    ax.plot(ref[:, 0], ref[:, 1], color='k', lw=2.4, alpha=0.35, label='reference path')
    window = (disturbance(runs[0]) or (None, None, None))[2]
    n = max(1, int(round(ENVELOPE / runs[0].h)))
    for (run, xy, rf), d in zip(paths, devs, strict=True):
        sel = run.t >= TRANSIENT
        shown = rf + k * (xy - rf)
        far = np.linalg.norm(shown - rf, axis=1) > 0.5 * size  # diverged: not drawn
        shown = np.where((sel & ~far)[:, None], shown, np.nan)
        ax.plot(shown[:, 0], shown[:, 1], color=colour(run.controller),
                ls=linestyle(run.controller), lw=1.0,
                label=f'{label(run.controller)} (deviation x{k:g})')
        _line(dx, run.t, np.where(_envelope(d, n) > 0, _envelope(d, n), np.nan), run)
    _shade(dx, window, first=True)
    dx.axvline(TRANSIENT, color='k', lw=0.7, ls=':', label=f'end of transient ({TRANSIENT:g} s)')
    ax.set_xlabel('X (m)')
    ax.set_ylabel('Y (m)')
    ax.set_aspect('equal', adjustable='datalim')
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc='best')
    ax.set_title(f'path for t >= {TRANSIENT:g} s, deviation from the reference x{k:g}',
                 fontsize=9)
    dx.set_yscale('log')
    dx.set_xlabel('t (s)')
    dx.set_ylabel('end-effector distance to the reference (m)')
    dx.grid(True, which='both', alpha=0.25)
    dx.legend(fontsize=7, loc='upper right', ncol=2)
    dx.set_title(f'largest in each {1000 * ENVELOPE:g} ms, log scale', fontsize=9)
    fig.suptitle(f'End effector X-Y: {_title(runs[0])}')
    return _save(fig, path)


def bars_figure(runs: Sequence[RunData], path: Path) -> Path:
    """``bars_<case>.png``: per-link IAE and OBF, ours solid beside the paper's hatched, log."""
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 4.8), layout='constrained',
                                   width_ratios=[1.5, 1])
    paper = load_paper_tables()
    n = len(runs)
    width = 0.8 / max(2 * n, 1)
    missing = []
    for j, run in enumerate(runs):
        m = run.metrics()
        pr = paper_row(run.study, run.magnitude, run.controller, paper)
        c = colour(run.controller)
        x = np.arange(3) + (2 * j - (2 * n - 1) / 2) * width
        ax1.bar(x, m.iae, width, color=c, edgecolor='k', lw=0.4)
        if pr is not None and all(math.isfinite(v) and v > 0 for v in pr.iae):
            ax1.bar(x + width, pr.iae, width, color=c, alpha=0.45, hatch='//', edgecolor='k',
                    lw=0.4)
        ax2.bar(j - 0.2, float(m.obf), 0.4, color=c, edgecolor='k', lw=0.4)
        if pr is not None and math.isfinite(pr.obf):
            ax2.bar(j + 0.2, pr.obf, 0.4, color=c, alpha=0.45, hatch='//', edgecolor='k',
                    lw=0.4)
        else:
            missing.append(label(run.controller))
            ax2.annotate('paper: n/a', (j + 0.2, float(m.obf)), ha='center', va='bottom',
                         fontsize=6, rotation=90)
    ax1.set_xticks(range(3), ['link 1', 'link 2', 'link 3'])
    ax1.set_ylabel('IAE (rad·s), log scale')
    ax2.set_xticks(range(n), [label(r.controller) for r in runs], rotation=20, ha='right')
    ax2.set_ylabel('OBF, log scale')
    handles = [Patch(color=colour(r.controller), label=label(r.controller)) for r in runs]
    handles += [Patch(facecolor='w', edgecolor='k', label='ours (solid)'),
                Patch(facecolor='w', edgecolor='k', hatch='//', label="paper's (hatched)")]
    for ax in (ax1, ax2):
        ax.set_yscale('log')
        ax.grid(True, axis='y', which='both', alpha=0.25)
    ax1.legend(handles=handles, fontsize=7, loc='upper left', bbox_to_anchor=(1.0, 1.0))
    ax2.legend(handles=handles[-2:], fontsize=7, loc='upper right')
    fig.suptitle(f'IAE and OBF, ours beside the paper: {_title(runs[0])}')
    return _save(fig, path)


def internals_figure(run: RunData, path: Path, title: str) -> Path:
    """``internals_<case>_<controller>.png``: e, D^mu e, U and alpha per link."""
    cols = [('e', 'e (rad)'), ('de', 'D^mu e'), ('U', 'U'), ('alpha', 'alpha')]
    fig, axes = plt.subplots(3, 4, figsize=(14, 8), sharex=True, layout='constrained')
    window = (disturbance(run) or (None, None, None))[2]
    for i in range(3):
        for c, (key, lab) in enumerate(cols):
            ax = axes[i, c]
            _shade(ax, window, first=True)
            _line(ax, run.t, run.internals[key][:, i], run, lw=0.9)
            ax.set_ylabel(f'link {i + 1}: {lab}')
            ax.grid(True, alpha=0.3)
            if key in ('e', 'de'):
                steady = run.internals[key][run.t >= TRANSIENT, i]
                ax.set_ylim(*_steady_limits([steady]))
            ax.legend(loc='upper right', fontsize=6)
    for ax in axes[-1]:
        ax.set_xlabel('t (s)')
    fig.suptitle(f'{label(run.controller)}: error, fractional derivative, U, alpha '
                 f'(e, D^mu e on the scale past {TRANSIENT:g} s): {title}')
    return _save(fig, path)


def case_figures(runs: Sequence[RunData], out: Path) -> list[Path]:
    """Figures of one case (several controllers); returns the files written."""
    runs = _order(runs)
    name = _case_name(runs[0])
    makers: list[tuple[str, Callable[[Sequence[RunData], Path], Path]]] = [
        ('tracking', tracking_figure), ('control', control_figure), ('error', error_figure),
        ('xy', xy_figure), ('bars', bars_figure)]
    files = [make(runs, out / f'{kind}_{name}.png') for kind, make in makers]
    for run in runs:
        if all(k in run.internals for k in ('e', 'de', 'U', 'alpha')) and \
                np.isfinite(run.internals['U']).any():  # the baselines have no U, alpha
            files.append(internals_figure(
                run, out / f'internals_{name}_{_slug(run.controller)}.png', _title(run)))
    return files


def study_figures(rows: Sequence[dict[str, Any]], out: Path) -> list[Path]:
    """``obf_vs_<study>.png`` and ``iae_vs_<study>.png`` for every study with >= 2 cases.

    Log scale; ours solid with dots, the paper's dashed with open squares (OBF only where its
    table survives: Table 16; IAE = IAE_1 + IAE_2 + IAE_3 of Tables 7, 9, 11, 13, 15). A
    chaotic case (row ``chaotic``) is drawn at its ensemble median, marked x, with its range
    ``obf_min .. obf_max`` as a bar.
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
        ctrls = sorted({r['controller'] for r in srows}, key=lambda c: (controller_key(c), c))
        for metric, ylabel in (('obf', 'OBF'), ('iae', 'IAE = IAE1 + IAE2 + IAE3 (rad·s)')):
            fig, ax = plt.subplots(figsize=(9, 5.5), layout='constrained')
            for ctrl in ctrls:
                pts = sorted((r['magnitude'], r[metric]) for r in srows
                             if r['controller'] == ctrl)
                ax.plot(*zip(*pts, strict=True), marker='o', ms=4, color=colour(ctrl),
                        ls='-', label=f'{label(ctrl)} (ours)')
                if metric == 'obf':  # chaotic cases: the ensemble median, its range a bar
                    ch = [r for r in srows if r['controller'] == ctrl and r.get('chaotic')]
                    if ch:
                        ax.vlines([r['magnitude'] for r in ch], [r['obf_min'] for r in ch],
                                  [r['obf_max'] for r in ch], color=colour(ctrl), lw=2.5,
                                  alpha=0.6)
                        ax.plot([r['magnitude'] for r in ch], [r['obf'] for r in ch], 'x',
                                ms=7, color=colour(ctrl))
                ppts = []
                for m in mags:
                    pname = paper_study(study, m)
                    for p in paper:
                        if (p.study == pname and p.controller == ctrl and p.x is not None
                                and math.isclose(p.x, m)):
                            v = p.obf if metric == 'obf' else p.iae_total
                            if math.isfinite(v):
                                ppts.append((m, v))
                if ppts:
                    ax.plot(*zip(*ppts, strict=True), marker='s', ms=5, ls='--', mfc='w',
                            color=colour(ctrl), alpha=0.7, label=f'{label(ctrl)} (paper)')
            ax.set_yscale('log')
            ax.set_xlabel(_X_LABEL.get(study, 'magnitude'))
            ax.set_ylabel(f'{ylabel}, log scale')
            note = ('; x: chaotic, the ensemble median, bar: its range'
                    if metric == 'obf' and any(r.get('chaotic') for r in srows) else '')
            ax.set_title(f'{metric.upper()} vs. magnitude: {study.replace("_", " ")}{note}')
            ax.grid(True, which='both', alpha=0.25)
            ax.legend(fontsize=7, loc='upper left', bbox_to_anchor=(1.0, 1.0))
            files.append(_save(fig, out / f'{metric}_vs_{_slug(study)}.png'))
    return files


def write_figures(runs: Sequence[RunData], rows: Sequence[dict[str, Any]], out: Path,
                  *, per_case: bool | Sequence[str] = True, animate: bool = False) -> list[Path]:
    """All figures for ``runs`` into ``out`` (created).

    ``per_case`` is True (every case), False (none: only the study plots), or a list of case
    names to draw (a full study has 10-20 cases; the per-case figures of all would be many).
    ``animate``: also ``arm_<case>.gif`` for the cases drawn
    (:func:`fost_study.analysis.animation.write_animations`, all controllers side by side).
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
                files += write_animations(group, out)
    files += study_figures(rows, out)
    return files
