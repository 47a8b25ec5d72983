"""The best eligible point a search visited: ``scripts/tune --pick eligible``.

A search's best point may sit where the loop is chaotic (its OBF is then not a property of the
gains at 1e-12 precision) or chatters. The incumbents of a run (each new best-so-far, with the
episodes spent when it was found) are checked from the best backwards with the shipping rule of
:mod:`fost_study.tuning.ship`: sensitivity <= :data:`~fost_study.tuning.ship.MAX_SENSITIVITY`
and every link's torque-TV ratio <= :data:`~fost_study.tuning.ship.MAX_TV_RATIO`, on the
delay-free tracking case. The first that passes is the run's pick.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

__all__ = ['Incumbent', 'pick_eligible']


@dataclass(frozen=True)
class Incumbent:
    """A new best-so-far of a run: ``episodes`` spent, objective ``f``, gains ``x18``."""

    episodes: int
    f: float
    x18: tuple[float, ...]


def pick_eligible(controller: str, incumbents: Sequence[Incumbent], case: Any, config: Any,
                  tv_ref: Sequence[float], *, max_checks: int = 400) -> dict[str, Any]:
    """Return the best eligible incumbent, checking from the best one backwards.

    Returns ``{'rule', 'pick'}`` with ``pick`` None when none of the last ``max_checks``
    incumbents is eligible, else ``{'episodes', 'f', 'x18', 'obf', 'sensitivity', 'tv_ratio',
    'checked'}`` (``checked``: incumbents examined, the pick included).
    """
    from fost_study.tuning.records import chatter_record, resimulate
    from fost_study.tuning.sensitivity import obf_sensitivity
    from fost_study.tuning.ship import MAX_SENSITIVITY, MAX_TV_RATIO

    rule = (f'the lowest-objective incumbent with sensitivity <= {MAX_SENSITIVITY:g} and every '
            f'torque-TV ratio <= {MAX_TV_RATIO:g} (delay-free tracking case)')
    ordered = sorted((c for c in incumbents if math.isfinite(c.f)), key=lambda c: c.f)
    for i, c in enumerate(ordered[:max_checks]):
        metrics = resimulate(controller, c.x18, case, config)
        if metrics['diverged']:
            continue
        chatter = chatter_record(metrics, case.h, tv_ref, 0.0)
        tv = chatter['tv_ratio'] if chatter else None
        if tv is None or max(tv) > MAX_TV_RATIO:
            continue
        sens = obf_sensitivity(controller, c.x18, case, config)['sensitivity']
        if sens is None or sens > MAX_SENSITIVITY:
            continue
        return {'rule': rule, 'pick': {'episodes': c.episodes, 'f': c.f, 'x18': list(c.x18),
                                       'obf': metrics['obf'], 'sensitivity': sens,
                                       'tv_ratio': tv, 'checked': i + 1}}
    return {'rule': rule, 'pick': None, 'checked': min(len(ordered), max_checks)}
