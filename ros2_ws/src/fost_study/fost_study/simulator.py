"""Offline closed-loop simulator (public API): the studies, one episode, a population batch.

One closed-loop step ``k`` (``t_k = k h``) follows ``docs/design.md`` exactly:

1. plant state ``theta_k, thetadot_k`` (after ``k`` RK4 steps);
2. reference ``r_k = Reference.at_step(k, h)`` (eqs. 43-45);
3. output disturbance ``y'_k = theta_k + od_k``, ``od_k = OutputDisturbance.sample(k)`` (eq. 49);
4. sensor noise ``y_k = y'_k + r_k * per * rand_k``, ``rand_k = rng.uniform(-1, 1, 3)`` (eq. 50);
5. controller ``u_k = clip(FostController.step(r_k, y_k).u, +-effort_limit)`` (eq. 41);
6. input disturbance ``c_k = u_k + d(t_k)``, ``d = InputDisturbance.at_step(k, h)`` (eq. 48);
7. plant ``tau_k = clip(c_k, +-effort_limit)``, RK4 over ``[t_k, t_k+1]`` with ``tau_k`` held.

Metrics (eqs. 46-47): ``IAE_i = h sum_k |r_ik - theta_ik|`` on the *true* position,
``IACCO_i = h sum_k |tau_ik - tau_i,k-1|`` on the applied torque (``tau_-1 = 0``),
``OBF = 0.999 IAE + 0.001 IACCO``, ``k = 0 .. N-1``.

Two engines compute the same episode (:mod:`.simulation.episode`): ``'classes'``, the
step-by-step loop over exactly the objects the ROS nodes use (the reference the node graph must
equal), and ``'kernel'``, one fused numba loop (:mod:`.simulation.kernels`) on the exogenous
signals precomputed per case (:mod:`.simulation.signals`). They agree to rounding (the tests
hold them to 1e-12 rad).

:func:`simulate_batch` runs the kernel for a population of gain sets without logging
(single-threaded ``nogil`` kernel; ``n_threads > 1`` splits the population over threads), and
:func:`make_objective` wraps it as the picklable batched objective the cuckoo search calls.

Divergence (a non-finite state or some ``|thetadot_i| > max_velocity`` after a step) ends an
episode: :func:`simulate` raises :class:`~arm_sim.dynamics.PlantDivergedError`, the batch
marks the candidate ``diverged`` with infinite IAE, IACCO and OBF.

Controllers: the paper's fuzzy controllers (``fostfpid``, ``fofpid``, ``iostfpid``, gains
3 :class:`JointGains`) and the baselines ``pid`` and ``computed_torque`` (gains a (3, F) array
of their spec's ``fields``; :mod:`.simulation.baselines`), selected by ``controller_type`` or
:class:`SimulationConfig`. Which controllers exist: :mod:`fost_controller.registry`
(``registry.names()``, ``registry.baseline_names()``).

Units: s, rad, rad/s, N·m, kg.
"""

from __future__ import annotations

from fost_controller.core.gains import DEFAULT_GAINS, GAIN_FIELDS

from .simulation.batch import simulate_batch
from .simulation.cases import (
    ALL_STUDIES,
    EXTRA_STUDIES,
    INPUT_DISTURBANCE_AMPLITUDES,
    LOOP_DELAY_STEPS,
    MASS_M3_VALUES,
    NOISE_PER_VALUES,
    OUTPUT_DISTURBANCE_AMPLITUDES,
    STUDIES,
    STUDY_MAGNITUDES,
    STUDY_UNITS,
    StudyCase,
    study_cases,
)
from .simulation.config import ENGINES, INITIAL_STATES, SimulationConfig
from .simulation.episode import simulate
from .simulation.gains import (
    gain_bounds,
    gain_fields,
    gains_from_vector,
    gains_to_vector,
    parameter_names,
)
from .simulation.objective import BatchObjective, make_objective
from .simulation.results import BatchResult, EpisodeResult
from .simulation.signals import clear_signal_cache, precompute_signals

__all__ = [
    'DEFAULT_GAINS',
    'ENGINES',
    'GAIN_FIELDS',
    'INITIAL_STATES',
    'INPUT_DISTURBANCE_AMPLITUDES',
    'MASS_M3_VALUES',
    'NOISE_PER_VALUES',
    'OUTPUT_DISTURBANCE_AMPLITUDES',
    'ALL_STUDIES',
    'EXTRA_STUDIES',
    'LOOP_DELAY_STEPS',
    'STUDIES',
    'STUDY_MAGNITUDES',
    'STUDY_UNITS',
    'BatchObjective',
    'BatchResult',
    'EpisodeResult',
    'SimulationConfig',
    'StudyCase',
    'clear_signal_cache',
    'gain_bounds',
    'gain_fields',
    'gains_from_vector',
    'gains_to_vector',
    'make_objective',
    'parameter_names',
    'precompute_signals',
    'simulate',
    'simulate_batch',
    'study_cases',
]
