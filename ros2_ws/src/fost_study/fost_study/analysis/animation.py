"""Animated GIF of a run: the arm (links from ``theta``) over its reference pose (``r``).

:func:`write_animation` draws, in the arm's x-y plane (base at the origin, y up, against
gravity), the three links at ``theta_k`` (solid, point masses as dots), the arm at the
reference ``r_k`` (dashed, grey) and the trace of the end effector so far, sampled at ``fps``
frames per second of simulated time (at most ``max_seconds`` of the run), with the time and
the tracking error ``|r - theta|_inf`` in the title. Link positions are
:func:`arm_sim.dynamics.link_tip_positions` with the run's arm parameters
(:func:`fost_study.analysis.run.arm_params_of`). The axes are drawn once; each frame restores
that background and draws only the moving artists (matplotlib blitting: ~100x faster than a
full redraw per frame), and the RGBA buffers become 256-colour GIF frames with Pillow
(4.5 in square at ``dpi`` 60: 270 px; a 10 s run at 20 fps is about 0.5 MB).

:func:`write_animations` writes ``arm_<case>.gif`` for the first run (controller order of
the report) of every case, next to the static figures.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from PIL import Image  # noqa: E402

from .run import RunData, arm_params_of  # noqa: E402

__all__ = ['write_animation', 'write_animations']


def _frames(run: RunData, fps: float, max_seconds: float) -> np.ndarray:
    """Return the steps drawn: one every ``1 / fps`` s of run time, at most max_seconds."""
    t = np.asarray(run.t, dtype=np.float64)
    end = min(float(t[-1]), float(t[0]) + max_seconds)
    times = np.arange(float(t[0]), end + 1e-12, 1.0 / fps)
    return np.unique(np.clip(np.searchsorted(t, times), 0, len(t) - 1))


def write_animation(run: RunData, path: Path, *, fps: float = 20.0, max_seconds: float = 10.0,
                    dpi: int = 60) -> Path:
    """Write the GIF of ``run`` to ``path``; return ``path``.

    Parameters
    ----------
    run : RunData
        The run (``t`` in s, ``theta`` and ``r`` in rad).
    path : Path
        Output ``.gif`` (parent directories are created).
    fps : float
        Frames per second of run time (and of the GIF), > 0.
    max_seconds : float
        Longest stretch of the run animated (s from its start), > 0.
    dpi : int
        Resolution of the 4.5 x 4.5 in frames.

    Raises
    ------
    ValueError
        ``fps`` or ``max_seconds`` not > 0, or a run with no steps.

    """
    from arm_sim.dynamics import link_tip_positions

    if not fps > 0 or not max_seconds > 0:
        raise ValueError(f'fps = {fps!r} and max_seconds = {max_seconds!r} must be > 0')
    if len(run.t) == 0:
        raise ValueError('the run has no steps to animate')
    params = arm_params_of(run.arm)
    idx = _frames(run, fps, max_seconds)
    arm = link_tip_positions(run.theta[idx], params)  # (F, 3, 2)
    ref = link_tip_positions(run.r[idx], params)
    zero = np.zeros((len(idx), 1, 2))
    arm, ref = np.concatenate([zero, arm], axis=1), np.concatenate([zero, ref], axis=1)
    err = np.max(np.abs(run.r[idx] - run.theta[idx]), axis=1)
    reach = params.l1 + params.l2 + params.l3

    fig, ax = plt.subplots(figsize=(4.5, 4.5))
    ax.set_xlim(-1.1 * reach, 1.1 * reach)
    ax.set_ylim(-1.1 * reach, 1.1 * reach)
    ax.set_aspect('equal')
    ax.grid(True, alpha=0.3)
    ax.set_xlabel('x (m)')
    ax.set_ylabel('y (m), up')
    (ref_line,) = ax.plot([], [], '--', color='0.6', lw=1.5, label='reference r')
    (trace,) = ax.plot([], [], '-', color='tab:orange', lw=0.8, alpha=0.8)
    (arm_line,) = ax.plot([], [], '-o', color='tab:blue', lw=2.5, ms=5,
                          label=f'{run.controller} theta')
    ax.legend(loc='lower left', fontsize=8)
    title = ax.set_title(' ', fontsize=9)
    fig.tight_layout()
    name = run.case_id or run.study or 'run'

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.set_dpi(dpi)
    canvas = fig.canvas
    moving = (ref_line, trace, arm_line, title)
    for artist in moving:
        artist.set_animated(True)
    frames = []
    try:
        canvas.draw()
        background = canvas.copy_from_bbox(fig.bbox)
        for i in range(len(idx)):
            canvas.restore_region(background)
            ref_line.set_data(ref[i, :, 0], ref[i, :, 1])
            arm_line.set_data(arm[i, :, 0], arm[i, :, 1])
            trace.set_data(arm[:i + 1, 3, 0], arm[:i + 1, 3, 1])
            title.set_text(f'{name}: t = {run.t[idx[i]]:5.2f} s, '
                           f'|r - theta| = {err[i]:.3g} rad')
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
    """``arm_<case>.gif`` in ``out`` for the first run of each case (see the module doc)."""
    from .figures import _case_name, _order

    first: dict[str, RunData] = {}
    for run in _order(runs):
        first.setdefault(_case_name(run), run)
    return [write_animation(run, Path(out) / f'arm_{case}.gif', **kwargs)  # type: ignore[arg-type]
            for case, run in first.items()]
