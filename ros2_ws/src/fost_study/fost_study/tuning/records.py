"""Output files of ``scripts/tune``: the params YAML, the JSON tuning record, re-simulation.

The YAML is written by :mod:`fost_controller.params_file` (the one writer of controller
parameters files); the record is JSON without NaN (non-finite floats become ``null``).
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from fost_controller import registry
from fost_controller.core.gains import JOINTS
from fost_controller.core.metrics import chatter_penalty, tv_ratio
from fost_controller.params_file import ControllerParams, write_params_file

from fost_study.tuning.space import FIELDS

__all__ = [
    'chatter_record',
    'gains_vector',
    'json_dump',
    'resimulate',
    'vector_gains',
    'write_params_yaml',
]


def gains_vector(gains: Sequence[Any]) -> list[float]:
    """Return the 18-vector ``kp1, kd1, ..., lam3`` of per-joint ``{field: value}`` gains."""
    return [float(g[f]) for g in gains for f in FIELDS]


def vector_gains(x18: Sequence[float]) -> tuple[dict[str, float], ...]:
    """Per-joint ``{field: value}`` of an 18-vector (``kp1, kd1, ..., lam3``)."""
    if len(x18) != len(FIELDS) * len(JOINTS):
        raise ValueError(f'expected {len(FIELDS) * len(JOINTS)} gains, got {len(x18)}')
    return tuple({f: float(x18[len(FIELDS) * i + m]) for m, f in enumerate(FIELDS)}
                 for i in range(len(JOINTS)))


def write_params_yaml(path: Path, controller: str, x18: Sequence[float], config: Any,
                      header: Sequence[str]) -> None:
    """Write the ``controller_node`` params file of the gains ``x18`` (node ``fost_controller``).

    ``config`` is the :class:`~fost_study.simulator.SimulationConfig` the gains were tuned
    with: its ``controller.h`` (s), ``controller.memory``, ``controller.alpha_integral``
    (fuzzy controllers) and ``effort_limit`` (N·m) are written beside the gains.
    """
    # alpha is layer II's output: FOFPID (alpha = 1) has no alpha_integral to state
    alpha = (config.controller.alpha_integral
             if controller in registry.fuzzy_names() and controller != 'fofpid' else None)
    params = ControllerParams(controller, vector_gains(x18), h=config.controller.h,
                              memory=int(config.controller.memory),
                              effort_limit=config.effort_limit, header=tuple(header),
                              alpha_integral=alpha)
    write_params_file(path, params)


def json_dump(path: Path, data: Mapping[str, Any]) -> None:
    """Write ``data`` as indented JSON (no NaN) atomically."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + '.tmp')
    tmp.write_text(json.dumps(data, indent=2, allow_nan=False) + '\n', encoding='utf8')
    os.replace(tmp, path)


def resimulate(controller: str, x18: Sequence[float], case: Any, config: Any) -> dict[str, Any]:
    """Per-link IAE, IACCO, OBF of the gains, re-simulated with ``simulate(engine='kernel')``."""
    from arm_sim.dynamics import PlantDivergedError

    from fost_study.simulator import gains_from_vector, simulate

    try:
        ep = simulate(gains_from_vector(x18), case, config, engine='kernel', record=False,
                      controller_type=controller)
    except PlantDivergedError as exc:
        return {'diverged': True, 'message': str(exc)}
    m = ep.metrics
    return {
        'diverged': False,
        'obf': float(m.obf),
        'iae': float(m.iae_total),
        'iacco': float(m.iacco_total),
        'per_link': {
            'iae': [float(v) for v in m.iae],
            'iacco': [float(v) for v in m.iacco],
            'obf': [float(v) for v in m.obf_per_link],
        },
        'units': {'iae': 'rad*s', 'iacco': 'N*m*s', 'obf': '0.999 IAE + 0.001 IACCO'},
    }


def chatter_record(metrics: Mapping[str, Any], h: float, tv_ref: Sequence[float],
                   weight: float) -> dict[str, Any] | None:
    """Chatter figures of re-simulated gains (:func:`resimulate`'s ``metrics``).

    ``tv_i = IACCO_i / h`` (N·m), ``tv_ratio_i = tv_i / tv_ref_i``, ``penalty = mean_i max(0,
    tv_ratio_i - 1)`` and the deployable objective ``obf + weight * penalty`` beside the paper
    OBF. ``None`` for diverged gains.
    """
    if metrics.get('diverged', True):
        return None
    tv = [float(v) / h for v in metrics['per_link']['iacco']]
    ratio = tv_ratio(tv, tv_ref)
    penalty = float(chatter_penalty(ratio))
    return {
        'tv': tv,
        'tv_ref': [float(v) for v in tv_ref],
        'tv_ratio': [float(v) for v in ratio],
        'penalty': penalty,
        'weight': float(weight),
        'paper_obf': float(metrics['obf']),
        'deployable_obf': float(metrics['obf']) + float(weight) * penalty,
        'units': {'tv': 'N*m (IACCO / h)', 'tv_ref': 'N*m, inverse dynamics of the reference '
                  'on the nominal arm', 'penalty': 'mean_i max(0, tv_ratio_i - 1)'},
    }
