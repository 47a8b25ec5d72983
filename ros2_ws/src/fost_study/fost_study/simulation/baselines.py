"""Episodes and populations of the baselines (``pid``, ``computed_torque``) in the simulator.

The closed-loop step of ``docs/design.md`` with the baseline in place of the fuzzy controller,
as the node graph wires it: the controller receives the measured joint state (position ``y``
after the output disturbance and the noise; velocity the plant's true ``thetadot``, which the
disturbance and noise nodes pass on unchanged) and the reference message (``r`` and
``rd = dr/dt``). Computed torque feeds forward ``rdd``, the backward difference of ``rd`` (0 at
step 0), and uses the *nominal* arm model (:meth:`~.config.SimulationConfig.nominal_model`),
never the plant's true ``m3`` of the mass study. Output bounds ``+-effort_limit`` and the
anti-windup strategy of :class:`~.config.SimulationConfig`.

Engines as for the fuzzy controllers: ``'classes'`` steps :class:`~fost_controller.core.pid.
PidController` / :class:`~fost_controller.core.computed_torque.ComputedTorqueController`,
``'kernel'`` runs :mod:`.kernels_baselines`. PID: bit-identical; computed torque: equal to
rounding (the nominal model's matrix products, see :mod:`fost_controller.core.kernels_baselines`).
The kernel of a registry spec is chosen by its numba step (:data:`_DRIVERS`); a baseline-family
spec without a kernel the simulator drives runs the Python loop of :mod:`.python_loop`.
"""

from __future__ import annotations

import numpy as np
from arm_sim.dynamics import Plant, PlantConfig, PlantDivergedError
from arm_sim.signals import Reference
from fost_controller import registry
from fost_controller.core.arm_model import ArmModel
from fost_controller.core.baselines_packed import pack_computed_torque, pack_pid
from fost_controller.core.computed_torque import ComputedTorqueConfig, ComputedTorqueController
from fost_controller.core.kernels_baselines import ct_step, pid_step
from fost_controller.core.metrics import compute_metrics
from fost_controller.core.pid import PidConfig, PidController
from numpy.typing import NDArray

from .cases import StudyCase
from .config import SimulationConfig, case_signals, initial_state, metric_position, plant_args
from .kernels import N_LOG, BatchState, EpisodeState, acc_size, run_split
from .kernels_baselines import ct_batch, ct_episode, pid_batch, pid_episode
from .loop_delay import LoopDelay
from .python_loop import python_batch, python_episode
from .results import (
    BatchResult,
    EpisodeResult,
    batch_result,
    divergence_message,
    metrics_from_sums,
)
from .signals import reference_velocity

__all__ = [
    'baseline_batch',
    'baseline_classes',
    'baseline_kernel',
    'computed_torque_config',
    'pid_config',
]

_CTRL_ROWS = ('e', 'de', 'E', 'DE', 'U', 'alpha', 'integral')
#: The kernels of this module by the numba step of a spec's ``KernelSpec``.
_DRIVERS = {pid_step: 'pid', ct_step: 'ct'}


def _driver(cfg: SimulationConfig) -> str | None:
    """``'pid'`` or ``'ct'``: the kernel of ``cfg.baseline``; None: the Python loop."""
    kernel = registry.get(cfg.baseline).kernel
    return None if kernel is None else _DRIVERS.get(kernel.step)


def _column(g: NDArray[np.float64], name: str, field: str) -> tuple[float, ...]:
    return tuple(float(v) for v in g[:, registry.get(name).fields.index(field)])


def pid_config(cfg: SimulationConfig, g: NDArray[np.float64]) -> PidConfig:
    """Return the :class:`PidConfig` of gains ``g`` (3, 4: kp, ki, kd, tf) under ``cfg``."""
    lim = cfg.effort_limit
    return PidConfig(
        kp=_column(g, 'pid', 'kp'),
        ki=_column(g, 'pid', 'ki'),
        kd=_column(g, 'pid', 'kd'),
        h=cfg.controller.h,
        tf=_column(g, 'pid', 'tf'),
        u_min=-lim,
        u_max=lim,
        antiwindup=cfg.antiwindup,
        tt=cfg.tt,
    )


def computed_torque_config(
    cfg: SimulationConfig, g: NDArray[np.float64], model: ArmModel | None = None
) -> ComputedTorqueConfig:
    """Return the :class:`ComputedTorqueConfig` of gains ``g`` (3, 3: kp, ki, kd) under ``cfg``.

    ``model`` defaults to ``cfg.nominal_model()``; the nominal gravity is ``cfg.arm.g``.
    """
    lim = cfg.effort_limit
    name = 'computed_torque'
    return ComputedTorqueConfig(
        model=cfg.nominal_model() if model is None else model,
        kp=_column(g, name, 'kp'),
        kd=_column(g, name, 'kd'),
        ki=_column(g, name, 'ki'),
        h=cfg.controller.h,
        u_min=-lim,
        u_max=lim,
        antiwindup=cfg.antiwindup,
        tt=cfg.tt,
        g=cfg.arm.g,
        rdd_source=cfg.rdd_source,
    )


def baseline_classes(
    g: NDArray[np.float64], case: StudyCase, cfg: SimulationConfig
) -> EpisodeResult:
    """One episode of baseline ``cfg.baseline`` stepping the node classes (the reference)."""
    driver = _driver(cfg)
    if driver is None:
        return python_episode(registry.get(cfg.baseline), g, case, cfg)
    n, h, lim = case.n_steps, case.h, cfg.effort_limit
    x0 = initial_state(cfg, case)
    plant = Plant(PlantConfig(case.arm_params(cfg.arm), h, lim, cfg.max_velocity), x0[:3], x0[3:])
    is_pid = driver == 'pid'
    pid = PidController(pid_config(cfg, g)) if is_pid else None
    ct = None if is_pid else ComputedTorqueController(computed_torque_config(cfg, g))
    ref = Reference(cfg.reference)
    od = case.output_disturbance()
    noise = case.sensor_noise(cfg.noise_hold, cfg.noise_law)
    ind = case.input_disturbance()
    logs = {name: np.empty((n, 3)) for name in EpisodeResult.SIGNALS}
    for name in ('E', 'DE', 'U', 'alpha'):
        logs[name][:] = np.nan
    od_log = np.empty((n, 3))
    late = LoopDelay(case.delay_steps)
    for k in range(n):
        theta = plant.q  # 1
        thetadot = plant.qd
        r = ref.at_step(k, h)  # 2
        od_log[k] = od.sample(k)
        yp = theta + od_log[k]  # 3
        y = yp + noise.sample(r)  # 4
        if pid is not None:  # 5
            u = pid.step(r, y)
            logs['e'][k] = pid.error
            logs['de'][k] = pid.derivative
            logs['integral'][k] = pid.integral
        else:
            assert ct is not None  # noqa: S101 - narrows the type
            rd = reference_velocity(cfg.reference, k, h)
            u = ct.step(r, rd, None, y, thetadot)
            logs['e'][k] = ct.error
            logs['de'][k] = rd - thetadot
            logs['integral'][k] = ct.integral
        u = np.clip(u, -lim, lim)
        c = late(u + ind.at_step(k, h))  # 6 (and the loop delay)
        tau = plant.step(c)  # 7 (saturates, integrates; raises PlantDivergedError)
        logs['r'][k] = r
        logs['theta'][k] = theta
        logs['thetadot'][k] = thetadot
        logs['y'][k] = y
        logs['u'][k] = u
        logs['tau'][k] = tau
    pm = metric_position(cfg, logs['theta'], od_log)
    metrics = compute_metrics(logs['r'], pm, logs['tau'], h)
    return EpisodeResult(case, cfg, g, 'classes', metrics, t=np.arange(n) * h, **logs)


def baseline_kernel(
    g: NDArray[np.float64], case: StudyCase, cfg: SimulationConfig, record: bool
) -> EpisodeResult:
    """One episode of baseline ``cfg.baseline`` with the fused kernel (else the Python loop)."""
    driver = _driver(cfg)
    if driver is None:
        return python_episode(registry.get(cfg.baseline), g, case, cfg)
    n, h = case.n_steps, case.h
    sig = case_signals(case, cfg)
    st = EpisodeState(
        initial_state(cfg, case),
        np.zeros(6),
        np.zeros(3),
        np.zeros(acc_size(case.delay_steps)),
        np.empty((N_LOG, n, 3)) if record else np.empty((N_LOG, 1, 3)),
    )
    plant = plant_args(case, cfg)
    if driver == 'pid':
        done = pid_episode(0, sig, plant, pack_pid(pid_config(cfg, g)), st, record)
    else:
        pk = pack_computed_torque(computed_torque_config(cfg, g))
        done = ct_episode(0, sig, plant, pk, np.zeros(3), st, record)
    if done < n:
        raise PlantDivergedError(
            divergence_message(case, done, st.xn, st.x, st.tau, cfg.max_velocity)
        )
    if not record:
        metrics = metrics_from_sums(st.acc[0:3].copy(), st.acc[3:6].copy(), h)
        return EpisodeResult(case, cfg, g, 'kernel', metrics)
    log = st.log
    logs = {'r': np.array(sig.r)}
    for m, name in enumerate(('theta', 'thetadot', 'y', 'u', 'tau')):
        logs[name] = log[m]
    for m, name in enumerate(_CTRL_ROWS):
        logs[name] = log[5 + m]
    pm = metric_position(cfg, logs['theta'], sig.od)
    metrics = compute_metrics(logs['r'], pm, logs['tau'], h)
    return EpisodeResult(case, cfg, g, 'kernel', metrics, t=np.arange(n) * h, **logs)


def baseline_batch(
    G: NDArray[np.float64], case: StudyCase, cfg: SimulationConfig, n_threads: int,
    stop: NDArray[np.float64] | None = None,
) -> BatchResult:
    """Metrics of the episodes of baseline ``cfg.baseline`` for gains ``G`` (P, 3, F)."""
    driver = _driver(cfg)
    if driver is None:
        return python_batch(registry.get(cfg.baseline), G, case, cfg)
    P = G.shape[0]
    sig = case_signals(case, cfg)
    x0 = initial_state(cfg, case)
    bst = BatchState(
        np.zeros((P, 6)),
        np.zeros((P, 6)),
        np.zeros((P, 3)),
        np.zeros((P, acc_size(case.delay_steps))),
        np.empty((N_LOG, 1, 3)),
        np.zeros(P, dtype=np.int64),
        np.full(P, np.inf) if stop is None else stop,
    )
    plant = plant_args(case, cfg)
    if driver == 'pid':
        kernel = pid_batch
        args: tuple = (x0, sig, plant, pack_pid([pid_config(cfg, g) for g in G]), bst)
    else:
        model = cfg.nominal_model()
        pk = pack_computed_torque([computed_torque_config(cfg, g, model) for g in G])
        kernel = ct_batch
        args = (x0, sig, plant, pk, np.zeros((P, 3)), bst)
    run_split(kernel, P, n_threads, args)
    return batch_result(cfg.controller_type, case, bst.steps, bst.ACC)
