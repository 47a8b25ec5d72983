"""What an episode needs besides the gains and the study case: :class:`SimulationConfig`.

Also the checks shared by the episode and batch front ends: :func:`resolve_config` (the
effective configuration of a run) and :func:`initial_state` (the plant's state at ``t = 0``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np
from arm_sim.dynamics import ArmParams
from arm_sim.signals import Reference, ReferenceConfig
from fost_controller.core.controllers import ControllerConfig, ControllerType
from numpy.typing import NDArray

from .cases import StudyCase, check_real

__all__ = ['ENGINES', 'INITIAL_STATES', 'SimulationConfig', 'initial_state', 'resolve_config']

#: Initial-state options of :class:`SimulationConfig`.
INITIAL_STATES = ('reference', 'zero')
#: Engines of :func:`simulate`.
ENGINES = ('kernel', 'classes')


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

    """

    controller: ControllerConfig = field(default_factory=ControllerConfig)
    arm: ArmParams = field(default_factory=ArmParams)
    effort_limit: float = 200.0
    max_velocity: float = 1e3
    reference: ReferenceConfig = field(default_factory=ReferenceConfig)
    initial_state: str = 'reference'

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

    def with_controller_type(self, controller_type: ControllerType | str) -> SimulationConfig:
        """Copy with the controller type replaced (the rest of the controller config kept)."""
        ctrl = dataclasses.replace(self.controller, controller_type=controller_type)
        return dataclasses.replace(self, controller=ctrl)


def resolve_config(
    case: StudyCase, config: SimulationConfig | None, controller_type: ControllerType | str | None
) -> SimulationConfig:
    """Return the effective configuration of a run of ``case``.

    ``config`` (default ``SimulationConfig()``) with ``controller_type`` applied if given.
    Raises ``ValueError`` for a non-:class:`StudyCase`, a non-:class:`SimulationConfig` or a
    controller sample time different from ``case.h``.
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
    return cfg


def initial_state(cfg: SimulationConfig, case: StudyCase) -> NDArray[np.float64]:
    """Plant state ``[theta, thetadot]`` (6,) at ``t = 0`` per ``cfg.initial_state``."""
    x0 = np.zeros(6)
    if cfg.initial_state == 'reference':
        x0[:3] = Reference(cfg.reference).at_step(0, case.h)
    return x0
