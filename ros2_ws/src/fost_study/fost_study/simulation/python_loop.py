"""Episodes of a controller without a batch kernel: the Python loop over its core object.

A registry spec with ``kernel = None`` (:mod:`fost_controller.registry`; a controller of
another package, say) runs here, for ``simulate`` with either engine and for
``simulate_batch`` (one episode after the other; ``stop_above`` is ignored, every episode runs
to its end). The step of ``docs/design.md`` as the node graph wires it, with the law the node
builds (``spec.make_law``): the law receives the reference ``r``, its velocity
``rd = dr/dt``, the measured position ``y`` (after the output disturbance and the noise) and
the plant's true ``thetadot``, and returns the unsaturated command ``v``; the command is
``u = clip(v, -effort_limit, effort_limit)``. A spec that ``needs_model`` gets the *nominal*
arm (:meth:`~.config.SimulationConfig.nominal_model`). Logs ``e, de, E, DE, U, alpha,
integral`` are the law's internals rows ``error, error_derivative, fuzzy_e, fuzzy_de,
layer1_output, alpha, integral`` (NaN where the law has none).
"""

from __future__ import annotations

import numpy as np
from arm_sim.dynamics import Plant, PlantConfig, PlantDivergedError
from arm_sim.signals import Reference
from fost_controller.core.metrics import compute_metrics
from fost_controller.registry import ControllerSpec, LawContext
from numpy.typing import NDArray

from .cases import StudyCase
from .config import SimulationConfig, initial_state, metric_position
from .loop_delay import LoopDelay
from .results import BatchResult, EpisodeResult
from .signals import reference_velocity

__all__ = ['DivergedAtError', 'law_context', 'python_batch', 'python_episode']

#: Joint names of the simulated arm (as ``/joint_states`` and the nominal model name them).
JOINTS = ('joint1', 'joint2', 'joint3')
_CTRL_ROWS = ('e', 'de', 'E', 'DE', 'U', 'alpha', 'integral')


class DivergedAtError(PlantDivergedError):
    """The plant diverged in the RK4 of step ``step`` (0-based)."""

    def __init__(self, message: str, step: int) -> None:
        super().__init__(message)
        self.step = step


def law_context(spec: ControllerSpec, cfg: SimulationConfig,
                g: NDArray[np.float64]) -> LawContext:
    """Return the :class:`LawContext` of gains ``g`` (3, F) of ``spec`` under ``cfg``."""
    ctrl = cfg.controller
    return LawContext(
        controller_type=spec.name, h=ctrl.h, memory=ctrl.memory, joints=JOINTS,
        gains=tuple({f: float(v) for f, v in zip(spec.fields, row, strict=True)} for row in g),
        effort_limit=cfg.effort_limit,
        model=cfg.nominal_model() if spec.needs_model else None,
        alpha_integral=ctrl.alpha_integral, gl_scheme=ctrl.gl_scheme,
        antiwindup=cfg.antiwindup, tt=cfg.tt, rdd_source=cfg.rdd_source, g=cfg.arm.g)


def _run(spec: ControllerSpec, g: NDArray[np.float64], case: StudyCase,
         cfg: SimulationConfig) -> tuple[dict[str, NDArray[np.float64]], NDArray[np.float64]]:
    """Return the logs and output disturbance of one episode (raises PlantDivergedError)."""
    n, h, lim = case.n_steps, case.h, cfg.effort_limit
    x0 = initial_state(cfg, case)
    plant = Plant(PlantConfig(case.arm_params(cfg.arm), h, lim, cfg.max_velocity), x0[:3], x0[3:])
    law = spec.make_law(law_context(spec, cfg, g))
    ref = Reference(cfg.reference)
    od = case.output_disturbance()
    noise = case.sensor_noise(cfg.noise_hold, cfg.noise_law)
    ind = case.input_disturbance()
    logs = {name: np.empty((n, 3)) for name in EpisodeResult.SIGNALS}
    od_log = np.empty((n, 3))
    late = LoopDelay(case.delay_steps)
    for k in range(n):
        theta = plant.q  # 1
        thetadot = plant.qd
        r = ref.at_step(k, h)  # 2
        od_log[k] = od.sample(k)
        y = theta + od_log[k] + noise.sample(r)  # 3, 4
        rd = reference_velocity(cfg.reference, k, h)
        v, internals = law.step(r, rd, y, thetadot)  # 5
        u = np.clip(v, -lim, lim)
        try:
            tau = plant.step(late(u + ind.at_step(k, h)))  # 6 (and the loop delay), 7
        except PlantDivergedError as exc:
            raise DivergedAtError(str(exc), k) from None
        logs['r'][k] = r
        logs['theta'][k] = theta
        logs['thetadot'][k] = thetadot
        logs['y'][k] = y
        logs['u'][k] = u
        logs['tau'][k] = tau
        for m, name in enumerate(_CTRL_ROWS):
            logs[name][k] = internals[m]
    return logs, od_log


def python_episode(spec: ControllerSpec, g: NDArray[np.float64], case: StudyCase,
                   cfg: SimulationConfig) -> EpisodeResult:
    """One episode of ``spec`` with gains ``g`` (3, F) (engine ``'classes'``, logs kept)."""
    logs, od_log = _run(spec, g, case, cfg)
    pm = metric_position(cfg, logs['theta'], od_log)
    metrics = compute_metrics(logs['r'], pm, logs['tau'], case.h)
    return EpisodeResult(case, cfg, g, 'classes', metrics, t=np.arange(case.n_steps) * case.h,
                         **logs)


def python_batch(spec: ControllerSpec, G: NDArray[np.float64], case: StudyCase,
                 cfg: SimulationConfig) -> BatchResult:
    """Metrics of the episodes of ``spec`` for gains ``G`` (P, 3, F), one after the other.

    A diverged episode gets ``inf`` metrics and ``steps`` = the step its RK4 diverged at.
    """
    P = G.shape[0]
    iae, iacco = np.full((P, 3), np.inf), np.full((P, 3), np.inf)
    obf = np.full(P, np.inf)
    diverged = np.zeros(P, dtype=bool)
    steps = np.full(P, case.n_steps, dtype=np.int64)
    for p in range(P):
        try:
            res = python_episode(spec, G[p], case, cfg)
        except DivergedAtError as exc:
            diverged[p] = True
            steps[p] = exc.step
            continue
        iae[p], iacco[p], obf[p] = res.metrics.iae, res.metrics.iacco, res.metrics.obf
    return BatchResult(spec.name, case, iae, iacco, obf, diverged, steps,
                       np.zeros(P, dtype=bool))
