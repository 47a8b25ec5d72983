"""The campaign's units as picklable functions of their specs, and the store of finished units.

:func:`run_tune_unit` and :func:`run_eval_unit` take plain-JSON specs (see
:mod:`.plan`) and return plain-JSON payloads, so they run the same in the caller, a thread,
a process or a Dask worker. :class:`UnitStore` keeps one JSON file per finished unit under
``DIR/units/``, written atomically; a file whose stored hash differs from the spec's is stale
and recomputed.

The output-disturbance study under ``output_metric = 'plant_output'`` is scored here when the
simulator has no ``output_metric`` option: the episode is the same (the metric does not act
on the loop), its logs are kept, and the IAE is taken on ``y' = theta + od`` (step 3 of the
closed-loop step, what the sensor reads before noise) instead of ``theta``:
``IAE_i = h sum_k |r_ik - (theta_ik + od_ik)|``; IACCO as always on the applied torque.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from fost_study.provenance import machine
from fost_study.readings import (
    AS_PRINTED,
    SIMULATOR_OPTIONS,
    Reading,
    simulation_config,
    unsupported,
)
from fost_study.tuning.space import SEARCH_MAPPING

__all__ = ['SeedStore', 'UnitStore', 'optimizer_spec', 'reading_of', 'run_eval_unit',
           'run_tune_unit']


def reading_of(values: Mapping[str, Any], name: str = 'campaign') -> Reading:
    """Rebuild a reading from a spec's ``reading`` values (missing keys: as printed)."""
    keys = {k: v for k, v in values.items() if k != 'name'}
    return AS_PRINTED.with_values(name=name, **keys)


def optimizer_spec(spec: Mapping[str, Any]) -> Any:
    """Return the :class:`OptimizerSpec` of a tune unit's ``optimizer`` entry."""
    from fost_study.cuckoo_search import CuckooSettings
    from fost_study.differential_evolution import DESettings
    from fost_study.tuning.converged import OptimizerSpec

    if spec['name'] == 'de':
        return OptimizerSpec('de', DESettings(popsize=int(spec['popsize']),
                                              maxiter=int(spec['generations'])))
    return OptimizerSpec('cuckoo', CuckooSettings(n_nests=int(spec['nests']),
                                                  max_iter=int(spec['iterations'])))


def _fin(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def run_tune_unit(spec: Mapping[str, Any], executor: Any = None, chunks: int = 1,
                  callback_for: Callable[[int], Any] | None = None,
                  seed_store: Any = None) -> dict[str, Any]:
    """Tune ``spec['controller']`` on the tracking case; return the payload to store.

    The payload has the per-seed best objective values, the convergence verdict, the best
    gains (``best_vector``, natural units) and the tracking metrics of those gains.
    ``seed_store`` (:meth:`UnitStore.seeds`) keeps each finished seed, so that a killed
    unit resumes at the seed it was in.
    """
    from fost_study.simulator import StudyCase
    from fost_study.tuning.converged import tune_converged

    case = StudyCase('tracking', 0.0, 0, float(spec['duration']))
    reading = reading_of(spec['reading'], 'tuning')
    res = tune_converged(spec['controller'], case, reading, optimizer_spec(spec['optimizer']),
                         tuple(spec['seeds']), executor=executor, chunks=chunks,
                         callback_for=callback_for, seed_store=seed_store)
    out = res.to_dict()
    out['wall_time_s'] = float(sum(r.result.wall_time_s for r in res.runs))
    # provenance, not part of the spec: units stored before the CPU-independent mapping have
    # neither key (their search used numpy's power, docs/reproduction.md)
    out['search_mapping'] = SEARCH_MAPPING
    out['machine'] = machine()
    return out


def _episode_metrics(controller: str, x18: Any, case: Any, config: Any,
                     plant_output: bool) -> dict[str, Any]:
    from arm_sim.dynamics import PlantDivergedError
    from fost_controller.core.metrics import compute_metrics

    from fost_study.simulator import (
        gains_from_vector,
        precompute_signals,
        simulate,
        simulate_batch,
    )

    if plant_output:
        try:
            ep = simulate(gains_from_vector(x18, controller), case, config, engine='kernel',
                          record=True, controller_type=controller)
        except PlantDivergedError:
            return {'diverged': True, 'iae': [None] * 3, 'iacco': None, 'obf': None}
        od = precompute_signals(case, config.reference)['od']
        m = compute_metrics(ep.r, ep.theta + od, ep.tau, case.h)
        return {'diverged': False, 'iae': [float(v) for v in m.iae],
                'iacco': float(m.iacco_total), 'obf': float(m.obf)}
    G = np.asarray(x18, dtype=np.float64).reshape(1, 3, -1)
    b = simulate_batch(controller, G, case, config)
    if bool(b.diverged[0]):
        return {'diverged': True, 'iae': [None] * 3, 'iacco': None, 'obf': None}
    return {'diverged': False, 'iae': [float(v) for v in b.iae[0]],
            'iacco': float(np.sum(b.iacco[0])), 'obf': float(b.obf[0])}


def run_eval_unit(spec: Mapping[str, Any]) -> dict[str, Any]:
    """Run every case of ``spec['study']`` with the tuned gains; return the per-case rows."""
    from fost_study.simulator import StudyCase

    reading = reading_of(spec['reading'])
    study, controller = spec['study'], spec['controller']
    gaps = unsupported(reading, study)
    plant_output = 'output_metric' in gaps and reading.output_metric == 'plant_output'
    physics = reading
    if plant_output:
        physics = reading.with_values(output_metric=SIMULATOR_OPTIONS['output_metric'].implicit)
    import time

    t0 = time.perf_counter()
    rows = []
    for mag in spec['magnitudes']:
        case = StudyCase(study, float(mag), 0, float(spec['duration']))
        config = simulation_config(physics, study=study, duration=case.duration, h=case.h,
                                   controller=controller)
        m = _episode_metrics(controller, spec['gains'], case, config, plant_output)
        m.update(magnitude=float(mag), case_id=case.case_id,
                 scored_on='theta + od (campaign, from the logs)' if plant_output
                 else 'simulator metrics')
        rows.append(m)
    return {'rows': rows, 'wall_time_s': time.perf_counter() - t0}


class UnitStore:
    """One JSON file per finished unit under ``root/units/`` (atomic writes)."""

    def __init__(self, root: Path) -> None:
        self.dir = Path(root) / 'units'
        self.dir.mkdir(parents=True, exist_ok=True)

    def path(self, label: str) -> Path:
        """File of the unit ``label``."""
        return self.dir / f'{label}.json'

    def seeds(self, label: str, digest: str) -> SeedStore:
        """Return the store of the finished seeds of tune unit ``label`` (hash ``digest``)."""
        return SeedStore(self.dir, label, digest)

    def load(self, label: str, digest: str) -> dict[str, Any] | None:
        """Return the stored payload of ``label`` if its hash is ``digest``, else None."""
        p = self.path(label)
        try:
            doc = json.loads(p.read_text(encoding='utf8'))
        except (OSError, ValueError):
            return None
        if not isinstance(doc, dict) or doc.get('hash') != digest:
            return None
        return doc

    def save(self, label: str, digest: str, spec: Mapping[str, Any],
             payload: Mapping[str, Any]) -> dict[str, Any]:
        """Store a finished unit (spec, hash, payload); return the stored document."""
        from fost_study.tuning.records import json_dump

        doc = {'hash': digest, 'spec': dict(spec), **payload}
        json_dump(self.path(label), doc)
        return doc


class SeedStore:
    """One JSON file per finished seed of a tune unit, ``<label>.seed<k>.json`` (atomic).

    A file is used only if it carries the unit's hash (a changed spec recomputes every seed);
    the files are removed with :meth:`clear` once the unit itself is stored.
    """

    def __init__(self, directory: Path, label: str, digest: str) -> None:
        self.dir, self.label, self.digest = Path(directory), label, digest

    def path(self, seed: int) -> Path:
        """File of ``seed``."""
        return self.dir / f'{self.label}.seed{int(seed)}.json'

    def load(self, seed: int) -> dict[str, Any] | None:
        """Return the stored seed result (``StoredResult.to_dict``) or None."""
        try:
            doc = json.loads(self.path(seed).read_text(encoding='utf8'))
        except (OSError, ValueError):
            return None
        if not isinstance(doc, dict) or doc.get('hash') != self.digest:
            return None
        return doc.get('result')

    def save(self, seed: int, result: Mapping[str, Any]) -> None:
        """Store one finished seed."""
        from fost_study.tuning.records import json_dump

        json_dump(self.path(seed), {'hash': self.digest, 'seed': int(seed),
                                    'result': dict(result)})

    def clear(self) -> None:
        """Remove this unit's seed files."""
        for p in self.dir.glob(f'{self.label}.seed*.json'):
            p.unlink(missing_ok=True)
