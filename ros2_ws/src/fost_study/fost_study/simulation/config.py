"""What an episode needs besides the gains and the study case: :class:`SimulationConfig`.

Also the checks shared by the episode and batch front ends: :func:`resolve_config` (the
effective configuration of a run) and :func:`initial_state` (the plant's state at ``t = 0``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np
from arm_sim.dynamics import ArmParams
from arm_sim.signals import NOISE_LAWS, Reference, ReferenceConfig, hold_steps
from fost_controller import registry
from fost_controller.core.arm_model import ArmModel
from fost_controller.core.computed_torque import RDD_SOURCES
from fost_controller.core.controllers import ControllerConfig, ControllerType
from fost_controller.core.pid import ANTIWINDUP
from numpy.typing import NDArray

from .cases import StudyCase, check_real
from .kernels import PlantArgs
from .signals import Signals, signals_of

__all__ = [
    'ENGINES',
    'INITIAL_STATES',
    'NOISE_LAWS',
    'OUTPUT_METRICS',
    'SimulationConfig',
    'controller_name',
    'case_signals',
    'initial_state',
    'metric_position',
    'plant_args',
    'resolve_config',
]

#: Initial-state options of :class:`SimulationConfig`.
INITIAL_STATES = ('reference', 'zero')
#: Engines of :func:`simulate`.
ENGINES = ('kernel', 'classes')
#: Signals the IAE can be taken on (:attr:`SimulationConfig.output_metric`).
OUTPUT_METRICS = ('true', 'plant_output')


@dataclass(frozen=True)
class SimulationConfig:
    """Everything of an episode that is not the gains or the study case.

    Parameters
    ----------
    controller : ControllerConfig
        Controller type, sample time (must equal the case's ``h``), GL memory, fuzzy layers.
    arm : ArmParams
        Nominal plant (paper values); the mass study replaces ``m3``.
    effort_limit : float
        Torque saturation (N·m), finite > 0, applied to the controller output (step 5) and to
        the plant input (step 7). Paper: 200.
    max_velocity : float
        Divergence threshold on ``|thetadot_i|`` (rad/s), finite > 0 (as
        :class:`~arm_sim.dynamics.PlantConfig`).
    reference : ReferenceConfig
        Reference trajectory (eqs. 43-45).
    initial_state : {'reference', 'zero'}
        ``'reference'`` (project default, the paper is silent): start on the reference at rest,
        ``theta(0) = r(0)``, ``thetadot(0) = 0``. ``'zero'``: ``theta(0) = thetadot(0) = 0``.
    baseline : None or str
        None: the fuzzy controller of ``controller``. The name of a registered controller of
        the baseline family (:func:`fost_controller.registry.baseline_names`): that controller
        (:mod:`fost_controller.core.pid`, :mod:`fost_controller.core.computed_torque`), with
        sample time ``controller.h`` and output bounds ``+-effort_limit``; the rest of
        ``controller`` is then unused. Computed torque uses the *nominal* model of ``arm``
        (:meth:`nominal_model`, never the mass study's true ``m3``).
    antiwindup : str
        Anti-windup strategy of the baselines, one of
        :data:`fost_controller.core.pid.ANTIWINDUP`; default ``'conditional'`` (the classes'
        default).
    tt : float or None
        Back-calculation tracking time (s), finite ``>= h``; required for
        ``antiwindup = 'back_calculation'``, else unused.
    rdd_source : str
        Computed torque's acceleration feedforward: ``'finite_difference'`` (default, the
        backward difference of the reference velocity, 0 at step 0) or ``'zero'``.
    output_metric : {'true', 'plant_output'}
        Position the IAE is taken on: ``'true'`` (default) ``IAE_i = h sum |r_i - theta_i|``;
        ``'plant_output'`` ``h sum |r_i - (theta_i + od_i)|``, the plant output with the output
        disturbance ``od`` of eq. 49 (what an output disturbance changes; it is zero outside
        the output-disturbance study, so there both give the same IAE). The sensor noise is
        never part of it (noise is a sensor artefact, not a plant output). IACCO and the
        logs are the same either way.
    noise_hold : float or None
        Sample-and-hold time of the sensor noise's ``rand`` (s), a positive integer multiple
        of ``controller.h``: a new draw every ``noise_hold / h`` steps (see
        :class:`~arm_sim.signals.SensorNoise`). None (default): ``h``, a new draw every step.
    noise_law : {'uniform_pm1', 'uniform_01'}
        Law of ``rand``: uniform on [-1, 1) (default) or on [0, 1) (MATLAB's ``rand``).
    full_memory : bool
        True: both GL operators keep every sample since t = 0, i.e. the episode runs with
        ``controller.memory`` replaced by the case's number of steps (:func:`resolve_config`;
        the result's ``config`` shows it). False (default): ``controller.memory`` as given.

    """

    controller: ControllerConfig = field(default_factory=ControllerConfig)
    arm: ArmParams = field(default_factory=ArmParams)
    effort_limit: float = 200.0
    max_velocity: float = 1e3
    reference: ReferenceConfig = field(default_factory=ReferenceConfig)
    initial_state: str = 'reference'
    baseline: str | None = None
    antiwindup: str = 'conditional'
    tt: float | None = None
    rdd_source: str = 'finite_difference'
    output_metric: str = 'true'
    noise_hold: float | None = None
    noise_law: str = 'uniform_pm1'
    full_memory: bool = False

    def __post_init__(self) -> None:
        for name, cls in (
            ('controller', ControllerConfig),
            ('arm', ArmParams),
            ('reference', ReferenceConfig),
        ):
            if not isinstance(getattr(self, name), cls):
                raise ValueError(
                    f'{name} = {getattr(self, name)!r} must be a {cls.__name__} instance'
                )
        for name in ('effort_limit', 'max_velocity'):
            v = check_real(name, getattr(self, name), 'finite > 0', lambda x: x > 0.0)
            object.__setattr__(self, name, v)
        if self.initial_state not in INITIAL_STATES:
            raise ValueError(
                f'initial_state = {self.initial_state!r} is not one of {INITIAL_STATES}'
            )
        if self.baseline is not None and self.baseline not in registry.baseline_names():
            raise ValueError(f'baseline = {self.baseline!r} is not None or one of '
                             f'{registry.baseline_names()}')
        if self.antiwindup not in ANTIWINDUP:
            raise ValueError(f'antiwindup = {self.antiwindup!r} is not one of {ANTIWINDUP}')
        if self.rdd_source not in RDD_SOURCES:
            raise ValueError(f'rdd_source = {self.rdd_source!r} is not one of {RDD_SOURCES}')
        h = self.controller.h
        if self.output_metric not in OUTPUT_METRICS:
            raise ValueError(
                f'output_metric = {self.output_metric!r} is not one of {OUTPUT_METRICS}'
            )
        if self.noise_law not in NOISE_LAWS:
            raise ValueError(f'noise_law = {self.noise_law!r} is not one of {NOISE_LAWS}')
        if self.noise_hold is not None:
            valid = f'None or a positive integer multiple of h = {h:g} s'
            hold = check_real('noise_hold', self.noise_hold, valid, lambda x: x > 0.0)
            try:
                hold_steps(hold, h)
            except ValueError:
                raise ValueError(
                    f'noise_hold = {self.noise_hold!r} is out of range; valid range: {valid}'
                ) from None
            object.__setattr__(self, 'noise_hold', hold)
        if not isinstance(self.full_memory, bool):
            raise ValueError(f'full_memory = {self.full_memory!r} must be True or False')
        if self.tt is not None:
            tt = check_real('tt', self.tt, f'finite >= h = {h:g} s', lambda x: x >= h)
            object.__setattr__(self, 'tt', tt)
        elif self.antiwindup == 'back_calculation':
            raise ValueError(
                f"tt = None: antiwindup = 'back_calculation' needs a tracking time; valid "
                f'range: finite >= h = {h:g} s'
            )

    @property
    def controller_type(self) -> str:
        """Name of the controller that runs: the baseline, else the fuzzy type's value."""
        if self.baseline is not None:
            return self.baseline
        return self.controller.controller_type.value

    def with_controller_type(self, controller_type: ControllerType | str) -> SimulationConfig:
        """Copy with the controller replaced by ``controller_type``.

        A fuzzy type replaces ``controller.controller_type`` (the rest of ``controller`` kept)
        and clears ``baseline``; the name of a baseline-family spec of the registry sets
        ``baseline``.
        """
        name = controller_name(controller_type)
        if registry.get(name).family != 'fuzzy':
            return dataclasses.replace(self, baseline=name)
        ctrl = dataclasses.replace(self.controller, controller_type=ControllerType(name))
        return dataclasses.replace(self, controller=ctrl, baseline=None)

    def nominal_model(self) -> ArmModel:
        """Return computed torque's model: the point-mass arm of ``arm`` (lengths, masses).

        Built from the *nominal* ``arm``, never from the case's plant: the mass study changes
        the plant's ``m3`` only (the controller keeps ``m3 = arm.m3``, 0.1 kg for the paper).
        """
        a = self.arm
        return ArmModel.from_lengths((a.l1, a.l2, a.l3), (a.m1, a.m2, a.m3))


def controller_name(controller_type: object) -> str:
    """``controller_type`` (a :class:`ControllerType` or a name) as a registered name."""
    if isinstance(controller_type, ControllerType):
        return controller_type.value
    known = registry.names()
    if isinstance(controller_type, str) and controller_type in known:
        return controller_type
    raise ValueError(f'controller_type = {controller_type!r} is not one of {known}')


def resolve_config(
    case: StudyCase, config: SimulationConfig | None, controller_type: ControllerType | str | None
) -> SimulationConfig:
    """Return the effective configuration of a run of ``case``.

    ``config`` (default ``SimulationConfig()``) with ``controller_type`` applied if given, and
    with ``full_memory``: ``controller.memory = case.n_steps``. Raises ``ValueError`` for a
    non-:class:`StudyCase`, a non-:class:`SimulationConfig` or a controller sample time
    different from ``case.h``.
    """
    if not isinstance(case, StudyCase):
        raise ValueError(f'case must be a StudyCase, got {type(case).__name__}')
    cfg = SimulationConfig() if config is None else config
    if not isinstance(cfg, SimulationConfig):
        raise ValueError(f'config must be a SimulationConfig, got {type(cfg).__name__}')
    if controller_type is not None:
        cfg = cfg.with_controller_type(controller_type)
    if cfg.controller.h != case.h:
        raise ValueError(
            f'controller sample time config.controller.h = {cfg.controller.h!r} s must equal '
            f'the case step h = {case.h!r} s'
        )
    if cfg.full_memory and cfg.controller.memory != case.n_steps:
        ctrl = dataclasses.replace(cfg.controller, memory=case.n_steps)
        cfg = dataclasses.replace(cfg, controller=ctrl)
    return cfg



def initial_state(cfg: SimulationConfig, case: StudyCase) -> NDArray[np.float64]:
    """Plant state ``[theta, thetadot]`` (6,) at ``t = 0`` per ``cfg.initial_state``."""
    x0 = np.zeros(6)
    if cfg.initial_state == 'reference':
        x0[:3] = Reference(cfg.reference).at_step(0, case.h)
    return x0


def case_signals(case: StudyCase, cfg: SimulationConfig) -> Signals:
    """Precomputed signals of ``case`` under ``cfg`` (reference, noise hold and law; cached)."""
    return signals_of(case, cfg.reference, cfg.noise_hold, cfg.noise_law)


def plant_args(case: StudyCase, cfg: SimulationConfig) -> PlantArgs:
    """Plant side of the kernels: step, limits, the case's true plant, the IAE signal."""
    return PlantArgs(
        case.h,
        cfg.effort_limit,
        cfg.max_velocity,
        case.arm_params(cfg.arm).as_array(),
        cfg.output_metric == 'plant_output',
        case.delay_steps,
    )


def metric_position(
    cfg: SimulationConfig, theta: NDArray[np.float64], od: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Position the IAE is taken on: ``theta`` or, for ``'plant_output'``, ``theta + od``."""
    return theta + od if cfg.output_metric == 'plant_output' else theta
