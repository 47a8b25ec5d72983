"""Animated GIF of a case: every controller's arm side by side, the tracking error magnified.

:func:`write_animation` draws one panel per run (controller) in the arm's x-y plane (base at
the origin, y up, against gravity): the arm at the reference pose ``r_k`` (dashed, grey) and
the arm at ``r_k + K (theta_k - r_k)`` (solid, the controller's colour of
:mod:`fost_study.analysis.style`), i.e. the joint error magnified ``K`` times so that an error
of 1e-3 rad can be seen (``K`` a power of ten chosen per run from its error past the
start-up transient, :func:`magnification`, stated in the panel's legend; a magnified joint
error is drawn at most :data:`MAX_SHOWN` rad; with ``K = 1`` the arm is drawn where it is),
with the trace of its end effector. A last panel plots ``max_i |r_i - theta_i|`` of every run
on a log scale, with a cursor at the frame's time (printed above it) and the disturbance
window shaded. Frames are sampled at ``fps`` per second of simulated time (at most
``max_seconds`` of the run). Link positions are :func:`arm_sim.dynamics.link_tip_positions`
with each run's arm parameters
(:func:`fost_study.analysis.run.arm_params_of`).

The axes are drawn once; each frame restores that background and draws only the moving
artists (matplotlib blitting), and the RGBA buffers become 256-colour GIF frames with Pillow.
The frame is ``width_px`` wide (default 720 px; 3 panels a row, 240 px each).

:func:`write_animations` writes ``arm_<case>.gif`` per case with all its runs.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from PIL import Image  # noqa: E402

from .cases import case_name, disturbance, order_runs  # noqa: E402
from .run import RunData, arm_params_of  # noqa: E402
from .style import colour, label  # noqa: E402

__all__ = ['MAX_SHOWN', 'magnification', 'write_animation', 'write_animations']

#: Largest magnified joint error drawn (rad).
MAX_SHOWN = 0.6
_TRANSIENT = 0.3


def _frames(run: RunData, fps: float, max_seconds: float) -> np.ndarray:
    """Return the steps drawn: one every ``1 / fps`` s of run time, at most max_seconds."""
    t = np.asarray(run.t, dtype=np.float64)
    end = min(float(t[-1]), float(t[0]) + max_seconds)
    times = np.arange(float(t[0]), end + 1e-12, 1.0 / fps)
    return np.unique(np.clip(np.searchsorted(t, times), 0, len(t) - 1))


def magnification(runs: Sequence[RunData], target: float = 0.15) -> float:
    """Return the error magnification ``K``: a power of ten, ``K e ~ target`` rad.

    ``e`` is the median over runs of the 90th percentile of ``max_i |r_i - theta_i|`` (rad)
    past the first 0.3 s (all of the run when it is shorter), so that a short burst does not
    set the scale; runs with non-finite errors are left out. 1 when no error is positive.
    """
    peaks = []
    for run in runs:
        e = np.max(np.abs(run.r - run.theta), axis=1)
        sel = run.t >= _TRANSIENT if run.t[-1] > _TRANSIENT else np.ones(len(run.t), bool)
        if np.isfinite(e).all() and e[sel].size:
            peaks.append(float(np.percentile(e[sel], 90)))
    peak = float(np.median(peaks)) if peaks else 0.0
    if not peak > 0:
        return 1.0
    return float(max(1.0, 10.0 ** math.floor(math.log10(target / peak) + 0.5)))


def write_animation(runs: RunData | Sequence[RunData], path: Path, *, fps: float = 20.0,
                    max_seconds: float = 10.0, width_px: int = 720) -> Path:
    """Write the GIF of ``runs`` (one panel each, same case) to ``path``; return ``path``.

    Parameters
    ----------
    runs : RunData or sequence of RunData
        The runs (``t`` in s, ``theta`` and ``r`` in rad) on the same time grid.
    path : Path
        Output ``.gif`` (parent directories are created).
    fps : float
        Frames per second of run time (and of the GIF), > 0.
    max_seconds : float
        Longest stretch of the run animated (s from its start), > 0.
    width_px : int
        Width of the frames (px), >= 480.

    Raises
    ------
    ValueError
        ``fps`` or ``max_seconds`` not > 0, ``width_px`` < 480, or a run with no steps.

    """
    from arm_sim.dynamics import link_tip_positions

    runs = [runs] if isinstance(runs, RunData) else list(runs)
    if not fps > 0 or not max_seconds > 0:
        raise ValueError(f'fps = {fps!r} and max_seconds = {max_seconds!r} must be > 0')
    if width_px < 480:
        raise ValueError(f'width_px = {width_px!r} is out of range; valid range: >= 480')
    if not runs or any(len(r.t) == 0 for r in runs):
        raise ValueError('the run has no steps to animate')
    idx = _frames(runs[0], fps, max_seconds)
    n_panels = len(runs) + 1
    ncols = 3
    nrows = math.ceil(n_panels / ncols)
    dpi = 80
    fig, axes = plt.subplots(nrows, ncols, figsize=(width_px / dpi, width_px / dpi / ncols
                                                    * nrows * 1.08), dpi=dpi, squeeze=False)
    flat = list(axes.ravel())
    moving = []
    draw = []
    for ax, run in zip(flat, runs, strict=False):
        params = arm_params_of(run.arm)
        k_mag = magnification([run])
        j = np.clip(idx, 0, len(run.t) - 1)
        err = run.theta[j] - run.r[j]
        err = np.where(np.isfinite(err), err, np.sign(np.nan_to_num(err)) * MAX_SHOWN)
        lim = MAX_SHOWN if k_mag > 1 else np.inf  # unmagnified: the arm where it is
        shown = run.r[j] + np.clip(k_mag * err, -lim, lim)
        zero = np.zeros((len(j), 1, 2))
        arm = np.concatenate([zero, link_tip_positions(shown, params)], axis=1)
        ref = np.concatenate([zero, link_tip_positions(run.r[j], params)], axis=1)
        einf = np.max(np.abs(run.r[j] - run.theta[j]), axis=1)
        reach = params.l1 + params.l2 + params.l3
        ax.set_xlim(-1.05 * reach, 1.05 * reach)
        ax.set_ylim(-1.05 * reach, 1.05 * reach)
        ax.set_aspect('equal')
        ax.grid(True, alpha=0.3)
        ax.tick_params(labelsize=7)
        (ref_line,) = ax.plot([], [], '--', color='0.55', lw=1.5, label='reference r')
        (trace,) = ax.plot([], [], '-', color=colour(run.controller), lw=0.7, alpha=0.6)
        (arm_line,) = ax.plot([], [], '-o', color=colour(run.controller), lw=2.5, ms=4,
                              label=f'r + {k_mag:g} (theta - r)' if k_mag > 1 else 'theta')
        ax.legend(loc='lower left', fontsize=6.5)
        title = ax.set_title(' ', fontsize=8.5)
        moving += [ref_line, trace, arm_line, title]
        draw.append((run, ref_line, trace, arm_line, title, arm, ref, einf))
    eax = flat[len(runs)]
    for run in runs:
        e = np.max(np.abs(run.r - run.theta), axis=1)
        eax.semilogy(run.t, np.where(e > 0, e, np.nan), color=colour(run.controller), lw=0.9,
                     label=label(run.controller))
    d = disturbance(runs[0])
    if d is not None and d[2] is not None:
        eax.axvspan(*d[2], color='0.85', alpha=0.6, lw=0, label='disturbance on')
    eax.set_xlabel('t (s)', fontsize=7)
    etitle = eax.set_title(' ', fontsize=8.5)
    eax.tick_params(labelsize=7)
    eax.grid(True, which='both', alpha=0.25)
    eax.legend(fontsize=6, loc='upper right')
    cursor = eax.axvline(runs[0].t[idx[0]], color='k', lw=1.0)
    moving += [cursor, etitle]
    for ax in flat[len(runs) + 1:]:
        ax.axis('off')
    case = runs[0].case_id or runs[0].study or 'run'
    fig.suptitle(f'{case}: each arm at r + K (theta - r), K per panel in its legend (a '
                 f'magnified error drawn at most {MAX_SHOWN:g} rad)', fontsize=9)
    fig.tight_layout()

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    canvas = fig.canvas
    for artist in moving:
        artist.set_animated(True)
    frames = []
    try:
        canvas.draw()
        background = canvas.copy_from_bbox(fig.bbox)
        for i in range(len(idx)):
            canvas.restore_region(background)
            for run, ref_line, trace, arm_line, title, arm, ref, einf in draw:
                ref_line.set_data(ref[i, :, 0], ref[i, :, 1])
                arm_line.set_data(arm[i, :, 0], arm[i, :, 1])
                trace.set_data(arm[:i + 1, 3, 0], arm[:i + 1, 3, 1])
                title.set_text(f'{label(run.controller)}: |e| = {einf[i]:.2g} rad')
            t_i = float(runs[0].t[idx[i]])
            cursor.set_xdata([t_i, t_i])
            etitle.set_text(f'max |r - theta| (rad), log; t = {t_i:5.2f} s')
            for artist in moving:
                fig.draw_artist(artist)
            rgba = np.asarray(canvas.buffer_rgba())
            frames.append(Image.fromarray(rgba[..., :3]).convert('P', palette=Image.ADAPTIVE))
    finally:
        plt.close(fig)
    frames[0].save(path, save_all=True, append_images=frames[1:], loop=0,
                   duration=round(1000 / fps))
    return path


def write_animations(runs: Sequence[RunData], out: Path, **kwargs: float) -> list[Path]:
    """``arm_<case>.gif`` in ``out`` for every case, all its runs side by side."""
    cases: dict[str, list[RunData]] = {}
    for run in order_runs(runs):
        cases.setdefault(case_name(run), []).append(run)
    return [write_animation(group, Path(out) / f'arm_{case}.gif', **kwargs)  # type: ignore[arg-type]
            for case, group in cases.items()]
