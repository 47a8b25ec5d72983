"""What the figures and the animations both take from a run: its case name, order, disturbance.

:func:`case_name` names a run's case in file names (``<study>_<magnitude>`` or its case id),
:func:`order_runs` sorts runs in the registry's controller order, :func:`disturbance` recovers
the disturbance signal a study applied from the recorded signals.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .report import controller_key
from .run import RunData

__all__ = ['case_name', 'disturbance', 'order_runs', 'slug']


def slug(text: str) -> str:
    """Replace every run of characters outside ``[A-Za-z0-9._+-]`` in ``text`` by ``_``."""
    return re.sub(r'[^A-Za-z0-9._+-]+', '_', text).strip('_') or 'run'


def case_name(run: RunData) -> str:
    """Return ``run``'s case as a file name: its case id, ``<study>_<magnitude>`` or source."""
    if run.case_id:
        return slug(run.case_id)
    if run.study and run.magnitude is not None:
        return slug(f'{run.study}_{run.magnitude:g}')
    return slug(run.study or Path(run.source).name or 'run')


def order_runs(runs: Sequence[RunData]) -> list[RunData]:
    """Sort ``runs`` by controller (the registry's order), then by source."""
    return sorted(runs, key=lambda r: (controller_key(r.controller), r.source))


def disturbance(run: RunData) -> tuple[str, np.ndarray, tuple[float, float] | None] | None:
    """Return the disturbance of ``run``'s study as ``(name, d, window)``, or None.

    ``d`` (shape ``(N,)``, link 1; every link gets the same) is taken from the recorded
    signals: ``tau - u`` (N·m) in the input-disturbance study, ``y - theta`` (rad) in the
    output-disturbance and noise studies. ``window`` is ``(first, last + h)`` of the steps
    where ``d != 0`` in the disturbance studies (s), None for the noise, which acts throughout.
    """
    if run.study == 'input_disturbance':
        name, d = 'input disturbance d (N·m)', run.tau[:, 0] - run.u[:, 0]
    elif run.study == 'output_disturbance':
        name, d = 'output disturbance od (rad)', run.y[:, 0] - run.theta[:, 0]
    elif run.study == 'noise':
        return 'sensor noise y - theta (rad)', run.y[:, 0] - run.theta[:, 0], None
    else:
        return None
    on = np.nonzero(np.abs(d) > 1e-12)[0]
    window = (float(run.t[on[0]]), float(run.t[on[-1]]) + run.h) if on.size else None
    return name, d, window
