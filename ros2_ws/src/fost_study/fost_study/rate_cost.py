"""Tracking OBF against the loop rate for every controller and gain set (the rate's cost).

A deployment that cannot hold 1 kHz runs the loop at 500 or 250 Hz (``run_graph --rate``):
h = 1 / rate in the controller's Grünwald-Letnikov operators and its integrator, in the plant's
RK4 step and zero-order hold. The gains stay those tuned at 1 kHz, and the GL memory is in
samples (``L`` = 100 covers 0.1 s at 1 kHz, 0.4 s at 250 Hz), as in the graph. For each
controller, each named gain set and each rate: the tracking OBF (eq. 47, IAE and IACCO as
h-weighted sums, so comparable across rates) of the gains and of the ensemble's perturbed
copies (:mod:`fost_study.ensemble_summary`: median and range, flagged chaotic above a 1e-6
relative spread). *Rate cost*: the median OBF at the rate over the median at 1 kHz.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from fost_study.ensemble_summary import ENSEMBLE, PERTURBATION, format_cell, summarise

__all__ = ['RATES', 'ensemble_obf_at_rate', 'rate_markdown', 'rate_table']

#: Loop rates of the sweep (Hz), those ``run_graph --rate`` offers.
RATES = (1000, 500, 250)


def ensemble_obf_at_rate(controller: str, gains: Any, rate: int, *, duration: float = 10.0,
                         n: int | None = None, seed: int = 0) -> list[float]:
    """Tracking OBF at loop rate ``rate`` (Hz) of ``gains`` and ``n - 1`` perturbed copies."""
    from fost_study.readings import DEFAULT, simulation_config
    from fost_study.run_study import gain_array, perturbed_copies
    from fost_study.simulator import StudyCase, simulate_batch

    if rate not in RATES:
        raise ValueError(f'rate {rate} Hz: valid {RATES}')
    h = 1.0 / rate
    n = ENSEMBLE if n is None else n
    G = np.concatenate([gain_array(gains)[None],
                        perturbed_copies(controller, gains, n - 1, rel=PERTURBATION,
                                         seed=seed)])
    # the sensor-noise hold one step, as the graph at that rate (no noise in tracking)
    cfg = simulation_config(dataclasses.replace(DEFAULT, noise_hold=h), study='tracking',
                            duration=duration, h=h, controller=controller)
    res = simulate_batch(controller, G, StudyCase('tracking', 0.0, 0, duration, h), cfg,
                         n_threads=2)
    return [float(v) for v in res.obf]


def rate_table(sets: dict[str, tuple[str, str, Path, Any]], rates: Sequence[int] = RATES,
               duration: float = 10.0) -> dict[str, Any]:
    """Every set at every rate: ensemble figures and the cost against 1 kHz.

    ``sets`` maps a key to ``(controller, set name, file, gains)``.
    """
    out: dict[str, Any] = {}
    for key, (controller, name, path, gains) in sets.items():
        rows = {int(r): summarise(ensemble_obf_at_rate(controller, gains, int(r),
                                                       duration=duration)) for r in rates}
        base = rows.get(1000, {}).get('median', math.nan)
        cost = {str(r): (row['median'] / base if math.isfinite(row['median'])
                         and math.isfinite(base) and base > 0 else math.inf)
                for r, row in rows.items()}
        out[key] = {'controller': controller, 'set': name, 'file': str(path),
                    'rates': {str(r): row for r, row in rows.items()}, 'cost': cost}
    return out


def rate_markdown(table: dict[str, Any], rates: Sequence[int] = RATES) -> str:
    """Return the table as markdown: OBF per rate (cost against 1 kHz in brackets)."""
    from fost_study.analysis.style import label

    head = '| controller | set | ' + ' | '.join(f'{r} Hz' for r in rates) + ' |'
    lines = [head, '|' + '---|' * (len(rates) + 2)]
    for entry in table.values():
        cells = []
        for r in rates:
            row, cost = entry['rates'][str(r)], entry['cost'][str(r)]
            text = format_cell(row)
            if r != 1000 and math.isfinite(cost):
                text += f' [x{cost:.3g}]'
            cells.append(text)
        lines.append(f'| {label(entry["controller"])} | {entry["set"]} | ' + ' | '.join(cells)
                     + ' |')
    return '\n'.join(lines)
