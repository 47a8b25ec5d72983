"""One closed-loop episode: :func:`simulate` with the fused kernel or the node classes.

* ``'classes'``: the step-by-step loop over exactly the objects the ROS nodes use
  (:class:`~arm_sim.dynamics.Plant`, the controller classes, the :mod:`arm_sim.signals`
  classes). It is the reference the node graph must equal.
* ``'kernel'``: the fused numba loop of :mod:`.kernels` on the precomputed signals of
  :mod:`.signals`. Kernel and classes agree to rounding (the tests hold them to 1e-12 rad).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from arm_sim.dynamics import Plant, PlantConfig, PlantDivergedError
from arm_sim.signals import Reference
from fost_controller.core.controllers import ControllerType, FostController, JointGains, pack
from fost_controller.core.kernel_layout import N_OUT
from fost_controller.core.metrics import compute_metrics
from numpy.typing import ArrayLike

from .baselines import baseline_classes, baseline_kernel
from .cases import StudyCase
from .config import (
    ENGINES,
    SimulationConfig,
    case_signals,
    initial_state,
    metric_position,
    plant_args,
    resolve_config,
)
from .gains import check_baseline_gains, check_gains3
from .kernels import (
    LOG_CTRL0,
    LOG_TAU,
    LOG_THETA,
    LOG_THETADOT,
    LOG_U,
    LOG_Y,
    N_LOG,
    EpisodeState,
    acc_size,
    fuzzy_episode,
)
from .loop_delay import LoopDelay
from .results import EpisodeResult, divergence_message, metrics_from_sums

__all__ = ['simulate']


def simulate(
    gains: Sequence[JointGains] | ArrayLike,
    case: StudyCase,
    config: SimulationConfig | None = None,
    *,
    engine: str = 'kernel',
    record: bool = True,
    controller_type: ControllerType | str | None = None,
) -> EpisodeResult:
    """Run one closed-loop episode of ``case`` with one gain set per joint.

    Parameters
    ----------
    gains : sequence of 3 JointGains, or array_like (3, F)
        Joint 1, 2, 3 gains: 3 JointGains for the fuzzy controllers; for a baseline one row per
        joint of its spec's fields (``fost_controller.registry.get(name).fields``; pid: kp,
        ki, kd, tf; computed_torque: kp, ki, kd), or that array flattened.
    case : StudyCase
        Study, magnitude, seed, duration and step.
    config : SimulationConfig, optional
        Default ``SimulationConfig()`` (FOSTFPID, paper plant, start on the reference).
    engine : {'kernel', 'classes'}
        Fused numba loop, or the step-by-step loop over the node classes (reference).
    record : bool
        Keep the logs (always on for ``'classes'``, which computes its metrics from them).
        Without recording the kernel's metrics come from its in-loop sums.
    controller_type : ControllerType or str, optional
        Overrides the configured controller: a registered name (``'pid'``, a plugin's, see
        :meth:`SimulationConfig.with_controller_type`); a spec without a batch kernel runs the
        Python loop of :mod:`.python_loop` whatever ``engine``.

    Returns
    -------
    EpisodeResult

    Raises
    ------
    PlantDivergedError
        The state became non-finite or some ``|thetadot_i| > config.max_velocity``.
    ValueError
        Bad arguments (named), or a controller sample time different from ``case.h``.

    """
    if engine not in ENGINES:
        raise ValueError(f'engine = {engine!r} is not one of {ENGINES}')
    cfg = resolve_config(case, config, controller_type)
    if cfg.baseline is not None:
        gb = check_baseline_gains(gains, cfg.baseline)
        if engine == 'classes':
            return baseline_classes(gb, case, cfg)
        return baseline_kernel(gb, case, cfg, bool(record))
    g = check_gains3(gains)  # type: ignore[arg-type]
    if engine == 'classes':
        return _simulate_classes(g, case, cfg)
    return _simulate_kernel(g, case, cfg, bool(record))


def _simulate_classes(
    g: tuple[JointGains, ...], case: StudyCase, cfg: SimulationConfig
) -> EpisodeResult:
    n, h, lim = case.n_steps, case.h, cfg.effort_limit
    x0 = initial_state(cfg, case)
    plant = Plant(PlantConfig(case.arm_params(cfg.arm), h, lim, cfg.max_velocity), x0[:3], x0[3:])
    ctrl = FostController(cfg.controller, g)
    ref = Reference(cfg.reference)
    od = case.output_disturbance()
    noise = case.sensor_noise(cfg.noise_hold, cfg.noise_law)
    ind = case.input_disturbance()
    logs = {name: np.empty((n, 3)) for name in EpisodeResult.SIGNALS}
    od_log = np.empty((n, 3))
    late = LoopDelay(case.delay_steps)
    ctrl_rows = ('e', 'de', 'E', 'DE', 'U', 'alpha', 'integral')
    for k in range(n):
        theta = plant.q  # 1
        thetadot = plant.qd
        r = ref.at_step(k, h)  # 2
        od_log[k] = od.sample(k)
        yp = theta + od_log[k]  # 3
        y = yp + noise.sample(r)  # 4
        res = ctrl.step(r, y)  # 5
        u = np.clip(res.u, -lim, lim)
        c = late(u + ind.at_step(k, h))  # 6 (and the loop delay)
        tau = plant.step(c)  # 7 (saturates, integrates; raises PlantDivergedError)
        logs['r'][k] = r
        logs['theta'][k] = theta
        logs['thetadot'][k] = thetadot
        logs['y'][k] = y
        logs['u'][k] = u
        logs['tau'][k] = tau
        for m, name in enumerate(ctrl_rows):
            logs[name][k] = res.array[m]
    pm = metric_position(cfg, logs['theta'], od_log)
    metrics = compute_metrics(logs['r'], pm, logs['tau'], h)
    return EpisodeResult(case, cfg, g, 'classes', metrics, t=np.arange(n) * h, **logs)


def _simulate_kernel(
    g: tuple[JointGains, ...], case: StudyCase, cfg: SimulationConfig, record: bool
) -> EpisodeResult:
    n, h = case.n_steps, case.h
    sig = case_signals(case, cfg)
    ctrl = FostController(cfg.controller, g)
    pk = pack(ctrl)
    out = np.zeros((N_OUT, 3))
    x = initial_state(cfg, case)
    st = EpisodeState(
        x,
        np.zeros(6),
        np.zeros(3),
        np.zeros(acc_size(case.delay_steps)),
        np.empty((N_LOG, n, 3)) if record else np.empty((N_LOG, 1, 3)),
    )
    plant = plant_args(case, cfg)
    done = fuzzy_episode(0, sig, plant, pk, out, st, record)
    xn, tau, acc, log = st.xn, st.tau, st.acc, st.log
    if done < n:
        raise PlantDivergedError(divergence_message(case, done, xn, x, tau, cfg.max_velocity))
    if not record:
        metrics = metrics_from_sums(acc[0:3].copy(), acc[3:6].copy(), h)
        return EpisodeResult(case, cfg, g, 'kernel', metrics)
    logs = {
        'r': np.array(sig.r),
        'theta': log[LOG_THETA],
        'thetadot': log[LOG_THETADOT],
        'y': log[LOG_Y],
        'u': log[LOG_U],
        'tau': log[LOG_TAU],
    }
    for m, name in enumerate(('e', 'de', 'E', 'DE', 'U', 'alpha', 'integral')):
        logs[name] = log[LOG_CTRL0 + m]
    pm = metric_position(cfg, logs['theta'], sig.od)
    metrics = compute_metrics(logs['r'], pm, logs['tau'], h)
    return EpisodeResult(case, cfg, g, 'kernel', metrics, t=np.arange(n) * h, **logs)
