"""Offline closed-loop simulator (public API): the studies, one episode, a population batch.

One closed-loop step ``k`` (``t_k = k h``) follows ``docs/design.md``, "One step k", exactly:
plant state (RK4, eq. 1), reference (eqs. 43-45), output disturbance (eq. 49), sensor noise
(eq. 50), controller (eq. 41), input disturbance (eq. 48), plant step with ``tau_k =
clip(c_k, +-effort_limit)`` held. Metrics (eqs. 46-47): ``IAE_i = h sum_k |r_ik - theta_ik|``
on the *true* position, ``IACCO_i = h sum_k |tau_ik - tau_i,k-1|`` on the applied torque
(``tau_-1 = 0``), ``OBF = 0.999 IAE + 0.001 IACCO``, ``k = 0 .. N-1``.

Entry points: :func:`study_cases` (the studies' cases), :func:`simulate` (one episode, engine
``'classes'``: the objects the ROS nodes use, or ``'kernel'``: one fused numba loop; they agree
to rounding), :func:`simulate_batch` (a population of gain sets through the kernel) and
:func:`make_objective` (the picklable batched objective the tuners call). A diverged episode
raises :class:`~arm_sim.dynamics.PlantDivergedError` in :func:`simulate` and is marked
``diverged`` with infinite costs in a batch. Controllers: every one of
:mod:`fost_controller.registry`, selected by ``controller_type`` or :class:`SimulationConfig`.
Engines, divergence and the controllers' gains in full: ``docs/design.md``, "The offline
simulator".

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
