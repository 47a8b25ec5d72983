"""The 1e-12 chaos ensemble's summary: median, range and the chaos flag of a gain set's OBFs.

A gain set is run with :data:`ENSEMBLE` - 1 copies perturbed by :data:`PERTURBATION`
(relative, random signs, seeded: :func:`fost_study.run_study.perturbed_copies`); a case whose
OBF moves by more than :data:`CHAOS_THRESHOLD` (relative) under that perturbation is chaotic
there and is reported as the ensemble's median and range, flagged. Used by the delay and the
rate tables (:mod:`fost_study.delay_robustness`, :mod:`fost_study.rate_cost`).
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Sequence
from typing import Any

__all__ = ['CHAOS_THRESHOLD', 'ENSEMBLE', 'PERTURBATION', 'format_cell', 'summarise']

#: Size of the ensemble (the gains and perturbed copies).
ENSEMBLE = 9
#: Relative perturbation of the ensemble's copies.
PERTURBATION = 1e-12
#: Relative OBF spread above which a case is flagged chaotic.
CHAOS_THRESHOLD = 1e-6


def summarise(values: Sequence[float]) -> dict[str, Any]:
    """Median, range and the chaos flag of an ensemble's OBFs (``inf``: diverged)."""
    v = [float(x) for x in values]
    finite = all(math.isfinite(x) for x in v)
    med = statistics.median(v) if finite else math.inf
    spread = (max(v) - min(v)) / v[0] if finite and v[0] > 0 else math.inf
    return {'obf': v[0], 'median': med, 'min': min(v), 'max': max(v),
            'chaotic': bool(not finite or spread > CHAOS_THRESHOLD), 'spread': spread}


def format_cell(r: dict[str, Any]) -> str:
    """Return an ensemble's median, with its range where it is chaotic, or 'diverged'."""
    if not math.isfinite(r['median']):
        return 'diverged'
    text = f'{r["median"]:.3g}'
    return text + (f' ({r["min"]:.3g}-{r["max"]:.3g}, chaotic)' if r['chaotic'] else '')
