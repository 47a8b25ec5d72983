"""The best reachable OBF on the mismatched model: offline CMA-ES on the project's simulator.

The reading: the batched offline simulator (:func:`fost_study.simulation.objective.
make_objective`, the default reading of :mod:`fost_study.readings`) with the mismatched plant's
``m3`` (:class:`~arm_sim.dynamics.ArmParams` ``with_m3``) and its command delay
(``StudyCase('loop_delay', d)``); joint friction is not modelled there. CMA-ES (pycma) from
the start gains in the step units of :mod:`.search` (``sigma`` in log10), the box of
:func:`fost_study.tuning.space.build_space`, ``budget`` episodes of ``duration`` s. The
measurement then scores the gains it finds on the mismatched MuJoCo arm (the check), and takes
the better of that and the best live result as the gap's far end (stated with the table).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from fost_study.live_tuning.config import SearchConfig
from fost_study.live_tuning.search import LocalSearch

__all__ = ['offline_reference']


def offline_reference(x18: Sequence[float], m3: float, delay: int, *, budget: int = 3000,
                      sigma: float = 0.1, popsize: int = 24, seed: int = 0,
                      duration: float = 10.0) -> dict[str, Any]:
    """Tune offline on the simulator's mismatched model; return its best gains and OBF."""
    import cma
    from arm_sim.dynamics import ArmParams

    from fost_study.readings import DEFAULT, simulation_config
    from fost_study.simulation.cases import StudyCase
    from fost_study.simulation.objective import make_objective
    from fost_study.tuning.space import build_space

    base = simulation_config(DEFAULT, study='loop_delay', duration=duration)
    import dataclasses

    cfg = dataclasses.replace(base, arm=ArmParams().with_m3(m3))
    case = StudyCase('loop_delay', delay, duration=duration)
    objective = make_objective('fostfpid', case, cfg)
    space = build_space('fostfpid')
    local = LocalSearch(space, x18, SearchConfig(sigma=sigma, order_sigma=sigma / 2),
                        fail_value=1.0)
    es = cma.CMAEvolutionStrategy(np.zeros(local.dim), 1.0, {
        'bounds': [local.w_lo.tolist(), local.w_hi.tolist()], 'seed': seed + 1,
        'popsize': popsize, 'verbose': -9, 'verb_log': 0, 'verb_disp': 0})
    start = float(objective(np.asarray(x18, dtype=float)[None, :])[0])
    best = (start, np.asarray(x18, dtype=float))
    used = 1
    while used + popsize <= budget:
        W = es.ask()
        X = np.array([local.candidate(w)[1] for w in W])
        f = np.asarray(objective(X), dtype=float)
        f = np.where(np.isfinite(f), f, 1e3)
        es.tell(W, f.tolist())
        used += popsize
        i = int(np.argmin(f))
        if f[i] < best[0]:
            best = (float(f[i]), X[i].copy())
    return {'obf_sim_start': start, 'obf_sim': best[0], 'gains': best[1].tolist(),
            'episodes': used, 'sigma': sigma, 'popsize': popsize, 'seed': seed,
            'reading': f'offline simulator, default reading, m3 = {m3} kg, loop_delay {delay}'}
