"""Tuning of the baselines (``pid``, ``computed_torque``, a plugin's) with the tuner's objective.

The baselines show what this plant allows a plain or a model-based controller, tuned on the
same objective (the paper's OBF, tracking, nominal plant) and then run unchanged in every
study, like the fuzzy controllers. Their gains are searched in log10 over the boxes below
(the same for every joint), with the paper's cuckoo search or differential evolution; the
record carries the same fields as a fuzzy tuning record (bounds and their reasons, history,
metrics, chatter, sensitivity, machine, revision).

``scripts/tune --controller pid|computed_torque ...`` lands here (:func:`tune_baseline`, from
:mod:`fost_study.tuning.cli`, which parses every controller's options), as does every
baseline-family spec of :mod:`fost_controller.registry`: the box is its spec's ``search``
(every gain searched as log10; fixed gains are not supported for a baseline).
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np
from fost_controller import registry
from fost_controller.core.gains import JOINTS

from fost_study.cuckoo_search import Bounds, CuckooSearch, CuckooSettings
from fost_study.differential_evolution import DESettings, DifferentialEvolution
from fost_study.population import finite_or_none
from fost_study.provenance import machine, revision
from fost_study.tuning.space import (
    BASELINE_BOUNDS,
    BASELINE_RATIONALE,
    SEARCH_MAPPING,
    baseline_box,
    baseline_rationale,
    pow10,
)

__all__ = ['BASELINE_BOUNDS', 'BASELINE_RATIONALE', 'tune_baseline']


def _space(controller: str) -> tuple[Bounds, list[str]]:
    fields = registry.get(controller).fields
    names = [f'{f}{j + 1}' for j in range(len(JOINTS)) for f in fields]
    box = baseline_box(controller)
    lo = [math.log10(box[n.rstrip('0123456789')][0]) for n in names]
    hi = [math.log10(box[n.rstrip('0123456789')][1]) for n in names]
    return Bounds(tuple(names), tuple(lo), tuple(hi)), names


class _LogObjective:
    """Picklable ``Z (P, D) log10 gains -> OBF`` of the simulator's batched objective.

    ``10**Z`` is clipped into the natural-unit box (``10**log10(hi)`` may exceed ``hi`` by an
    ulp, and the core rejects gains above its limit).
    """

    def __init__(self, inner: Any, lo: np.ndarray, hi: np.ndarray) -> None:
        self.inner, self.lo, self.hi = inner, lo, hi

    def natural(self, Z: np.ndarray) -> np.ndarray:
        """Return the natural-unit gains of log10 points ``Z``."""
        return np.clip(pow10(Z), self.lo, self.hi)

    @property
    def supports_stop_above(self) -> bool:
        """Whether the inner objective stops episodes early on a bound."""
        return bool(getattr(self.inner, 'supports_stop_above', False))

    def __call__(self, Z: np.ndarray, stop_above: np.ndarray | None = None) -> np.ndarray:
        if stop_above is None or not self.supports_stop_above:
            return np.asarray(self.inner(self.natural(Z)))
        return np.asarray(self.inner(self.natural(Z), stop_above))


def tune_baseline(controller: str, *, seed: int = 0, optimizer: str = 'de',
                  de: DESettings | None = None, cuckoo: CuckooSettings | None = None,
                  duration: float = 10.0, executor: Any = None, chunks: int = 1,
                  progress: Any = None, reading: Any = None,
                  spec: Any = None, objective: str = 'paper') -> dict[str, Any]:
    """Tune one baseline on the tracking case; return the record (JSON-ready dict).

    Parameters
    ----------
    controller : str
        The baseline to tune (a baseline-family spec of the registry).
    seed : int
        Seed of the optimizer.
    optimizer : {'de', 'cuckoo'}
        Differential evolution (default) or the paper's cuckoo search.
    de : DESettings, optional
        Settings of differential evolution (default :class:`DESettings`).
    cuckoo : CuckooSettings, optional
        Settings of the cuckoo search (default: the paper's); its seed is replaced by ``seed``.
    duration : float
        Episode length (s) of the tracking case.
    executor, chunks
        Where population blocks are evaluated (:mod:`fost_study.executors`).
    progress : callable, optional
        ``progress(k, best_f, best_x)`` after each iteration.
    reading : Reading, optional
        The reading of the paper (default as printed; the fuzzy-only keys do not act on a
        baseline), recorded in the result.
    objective : {'paper', 'delay'}
        The paper's OBF, or :class:`~fost_study.tuning.objective.DelayObjective` (the OBF
        without and with one step of loop delay, summed).
    spec : OptimizerSpec, optional
        Any of the tuner's optimizers with its settings (:mod:`fost_study.tuning.converged`);
        when given it replaces ``optimizer``, ``de`` and ``cuckoo``.

    """
    from fost_study.chatter import chatter_figures
    from fost_study.readings import DEFAULT, simulation_config
    from fost_study.simulator import StudyCase, make_objective, simulate
    from fost_study.tuning.sensitivity import SENSITIVITY_REL

    baselines = registry.baseline_names()
    if controller not in baselines:
        raise ValueError(f'controller {controller!r} is not a baseline {baselines}')
    if registry.get(controller).fixed:
        raise ValueError(f'controller {controller!r}: fixed gains are not supported for a '
                         'baseline (every gain is searched as log10)')
    reading = DEFAULT if reading is None else reading
    case = StudyCase('tracking', 0.0, 0, duration)
    config = simulation_config(reading, study='tracking', duration=duration, h=case.h,
                               controller=controller)
    bounds, names = _space(controller)
    box = baseline_box(controller)
    lo = np.array([box[n.rstrip('0123456789')][0] for n in names])
    hi = np.array([box[n.rstrip('0123456789')][1] for n in names])
    if objective == 'paper':
        inner: Any = make_objective(controller, case, config)
    elif objective == 'delay':
        from fost_study.tuning.objective import make_delay_objective

        inner = make_delay_objective(controller, case, config)
    else:
        raise ValueError(f"objective {objective!r} is not 'paper' or 'delay' for a baseline")
    kind = objective
    objective = _LogObjective(inner, lo, hi)
    t0 = time.perf_counter()
    if spec is not None:
        from fost_study.tuning.converged import run_optimizer

        optimizer, settings = spec.name, spec.settings
        result = run_optimizer(spec, objective, bounds, seed, executor=executor,
                               chunks=chunks if executor is not None else 1, callback=progress)
    elif optimizer == 'de':
        settings: Any = de or DESettings()
        result = DifferentialEvolution(objective, bounds, settings, executor=executor,
                                       chunks=chunks).run(seed, progress)
    elif optimizer == 'cuckoo':
        base = (cuckoo or CuckooSettings()).to_dict()
        settings = CuckooSettings.from_dict({**base, 'seed': seed})
        result = CuckooSearch(objective, bounds, settings, executor=executor,
                              chunks=chunks).run(callback=progress)
    else:
        raise ValueError(f'optimizer {optimizer!r} is not de or cuckoo')
    wall = time.perf_counter() - t0
    x = objective.natural(np.asarray(result.best_x)[None, :])[0]
    gains = x.reshape(len(JOINTS), -1)
    ep = simulate(gains, case, config, controller_type=controller, engine='kernel',
                  record=True)
    m = ep.metrics
    rng = np.random.default_rng(0)
    X = np.vstack([x, x * (1.0 + SENSITIVITY_REL * rng.choice([-1.0, 1.0], size=(4, x.size)))])
    X = np.clip(X, 0.0, hi)
    obfs = make_objective(controller, case, config)(X)
    sens = max(abs(float(v) - float(obfs[0])) / float(obfs[0]) for v in obfs[1:])
    units = {g.name: g.unit for g in registry.get(controller).gains}
    return {
        'controller': controller, 'optimizer': optimizer, 'seed': seed,
        'settings': settings.to_dict(), 'case': {'study': 'tracking', 'duration': duration},
        'bounds': {f: list(v) for f, v in box.items()},
        'bounds_units': {f: units[f] for f in box},
        'bounds_rationale': baseline_rationale(controller), 'gain_scale': 'log10',
        'history': [finite_or_none(h) for h in result.history],
        'best_f': finite_or_none(result.best_f),
        'anytime': [[int(n), finite_or_none(f)] for n, f in getattr(result, 'anytime', ())],
        'best_vector': dict(zip(names, (float(v) for v in x), strict=True)),
        'best_gains': {j: dict(zip(registry.get(controller).fields, (float(v) for v in row),
                                   strict=True)) for j, row in zip(JOINTS, gains, strict=True)},
        'best': {'obf': float(m.obf), 'iae': [float(v) for v in m.iae],
                 'iacco': [float(v) for v in m.iacco],
                 'diverged': not math.isfinite(float(m.obf))},
        'chatter': chatter_figures(ep.tau, ep.r, case.h),
        'reading': reading.to_dict(),
        'objective_kind': kind,
        'delay_objective': _delay_figures(controller, gains, case, config, kind),
        'sensitivity': sens, 'evaluations': int(result.n_evaluations),
        'iterations': int(result.iterations), 'wall_time_s': wall, 'machine': machine(),
        'revision': revision(), 'search_mapping': SEARCH_MAPPING,
    }


def _delay_figures(controller: str, gains: np.ndarray, case: Any, config: Any,
                   kind: str) -> dict[str, Any] | None:
    """OBF of the tuned gains with one step of loop delay (``delay`` objective only)."""
    if kind != 'delay':
        return None
    from arm_sim.dynamics import PlantDivergedError

    from fost_study.simulator import StudyCase, simulate
    from fost_study.tuning.objective import OBJECTIVE_DELAY

    late = StudyCase('loop_delay', float(OBJECTIVE_DELAY), case.seed, case.duration, case.h)
    try:
        obf = float(simulate(gains, late, config, controller_type=controller,
                             record=False).metrics.obf)
    except PlantDivergedError:
        obf = math.inf
    return {'delay_steps': OBJECTIVE_DELAY, 'obf_delayed': obf if math.isfinite(obf) else None}

