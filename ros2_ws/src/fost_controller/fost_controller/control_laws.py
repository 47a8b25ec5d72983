"""The control laws the node can run, behind one interface: the fuzzy family and the baselines.

:func:`make_law` builds, for a ``controller_type`` of the registry
(:mod:`fost_controller.registry`, whose spec's ``make_law`` it calls), a :class:`ControlLaw`
whose :meth:`ControlLaw.step` maps one paired sample to the unsaturated command and the
per-joint internals that ``fost_msgs/ControllerState`` reports, in the row order of
:data:`STATE_FIELDS` (a row the law does not have is NaN):

``fostfpid``, ``fofpid``, ``iostfpid``
    :class:`~fost_controller.core.controllers.FostController` (eqs. 36-42): every row.
``pid``
    :class:`~fost_controller.core.pid.PidController`, ``u = kp e + ki I[e] + kd D_f[e]``:
    ``error`` e (rad), ``error_derivative`` the filtered derivative D_f (rad/s), ``integral``
    I (rad*s), ``effort_unsaturated`` v (N*m).
``computed_torque``
    :class:`~fost_controller.core.computed_torque.ComputedTorqueController` on the nominal
    model of ``robot_description``: ``tau = M(q) (rdd + kp e + kd ed + ki I) + b(q, qd)`` with
    the measured joint velocity ``qd`` and the reference velocity ``rd`` of the messages and
    ``rdd`` the backward difference of ``rd`` (0 on the first step): ``error`` e (rad),
    ``error_derivative`` ed = rd - qd (rad/s), ``integral`` I (rad*s),
    ``effort_unsaturated`` tau (N*m).

The baselines saturate (and wind up) against ``+-effort_limit``, the node's clip. The
built-in specs use :func:`fuzzy_law`, :func:`pid_law` and :func:`computed_torque_law`; another
package's spec brings its own factory (a :class:`ControlLaw` subclass).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, cast

import numpy as np
from numpy.typing import NDArray

from fost_controller import registry
from fost_controller.core.arm_model import ArmModel
from fost_controller.core.computed_torque import ComputedTorqueConfig, ComputedTorqueController
from fost_controller.core.controllers import (
    DEFAULT_ALPHA_INTEGRAL,
    ControllerConfig,
    ControllerType,
    FostController,
    JointGains,
)
from fost_controller.core.pid import PidConfig, PidController
from fost_controller.registry import STATE_FIELDS, LawContext

__all__ = ['STATE_FIELDS', 'ControlLaw', 'computed_torque_law', 'fuzzy_law', 'make_law',
           'pid_law']



class ControlLaw:
    """One of the node's control laws (see the module docstring); subclasses implement it."""

    #: The law uses the joint velocities of the state and of the reference.
    needs_velocity = False
    #: Gains may change at run time (:meth:`set_gains`) with the history kept.
    live_gains = False

    def __init__(self, core: Any) -> None:
        self.core = core

    def step(self, r: NDArray[np.float64], rd: NDArray[np.float64] | None,
             y: NDArray[np.float64],
             yd: NDArray[np.float64] | None) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Return ``(u_unsaturated (n,), internals (8, n))`` for one sample (rad, rad/s)."""
        raise NotImplementedError

    def reset(self) -> None:
        """Clear the law's history (``~/reset``)."""
        self.core.reset()

    def set_gains(self, i: int, gains: dict[str, float]) -> None:
        """Set joint ``i``'s gains (only when :attr:`live_gains`)."""
        raise ValueError(f'{type(self).__name__}: gains are set at start-up only')


class _FuzzyLaw(ControlLaw):
    live_gains = True

    def step(self, r: NDArray[np.float64], rd: NDArray[np.float64] | None,
             y: NDArray[np.float64],
             yd: NDArray[np.float64] | None) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        res = self.core.step(r, y, copy=False)
        return res.u, res.array

    def set_gains(self, i: int, gains: dict[str, float]) -> None:
        self.core.set_gains(i, JointGains(**gains))


def _rows(n: int, **rows: NDArray[np.float64]) -> NDArray[np.float64]:
    out = np.full((len(STATE_FIELDS), n), math.nan)
    for name, values in rows.items():
        out[STATE_FIELDS.index(name)] = values
    return out


class _PidLaw(ControlLaw):
    def step(self, r: NDArray[np.float64], rd: NDArray[np.float64] | None,
             y: NDArray[np.float64],
             yd: NDArray[np.float64] | None) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        c = self.core
        c.step(r, y)
        v = c.u_unsat
        return v, _rows(len(r), error=c.error, error_derivative=c.derivative,
                        integral=c.integral, effort_unsaturated=v)


class _ComputedTorqueLaw(ControlLaw):
    needs_velocity = True

    def step(self, r: NDArray[np.float64], rd: NDArray[np.float64] | None,
             y: NDArray[np.float64],
             yd: NDArray[np.float64] | None) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        if rd is None or yd is None:  # the node validates with need_velocity
            raise ValueError('computed_torque needs the reference and joint velocities')
        c = self.core
        c.step(r, rd, None, y, yd)
        v = c.tau_unsat
        return v, _rows(len(r), error=c.error, error_derivative=rd - yd, integral=c.integral,
                        effort_unsaturated=v)


def fuzzy_law(ctx: LawContext) -> ControlLaw:
    """Return the fuzzy family's law (:class:`FostController`, eqs. 36-42) for ``ctx``."""
    # the name: ControllerConfig converts it to its ControllerType (a str enum)
    ctype = cast(ControllerType, ctx.controller_type)
    config = ControllerConfig(controller_type=ctype, h=ctx.h, memory=ctx.memory,
                              alpha_integral=ctx.alpha_integral, gl_scheme=ctx.gl_scheme)
    return _FuzzyLaw(FostController(config, [JointGains(**g) for g in ctx.gains]))


def pid_law(ctx: LawContext) -> ControlLaw:
    """Return the PID baseline (:class:`PidController`), output bounds ``+-effort_limit``."""
    lim = float(ctx.effort_limit)
    return _PidLaw(PidController(PidConfig(
        kp=list(ctx.per_joint('kp')), ki=list(ctx.per_joint('ki')),
        kd=list(ctx.per_joint('kd')), h=ctx.h, tf=list(ctx.per_joint('tf')), u_min=-lim,
        u_max=lim, n_joints=len(ctx.joints), antiwindup=ctx.antiwindup, tt=ctx.tt)))


def computed_torque_law(ctx: LawContext) -> ControlLaw:
    """Return computed torque (:class:`ComputedTorqueController`) on the nominal ``ctx.model``."""
    lim = float(ctx.effort_limit)
    return _ComputedTorqueLaw(ComputedTorqueController(ComputedTorqueConfig(
        model=ctx.model, kp=list(ctx.per_joint('kp')), kd=list(ctx.per_joint('kd')),
        ki=list(ctx.per_joint('ki')), h=ctx.h, u_min=-lim, u_max=lim, antiwindup=ctx.antiwindup,
        tt=ctx.tt, g=ctx.g, rdd_source=ctx.rdd_source)))


def make_law(controller_type: str, h: float, memory: int, joints: Sequence[str],
             gains: Sequence[dict[str, float]], effort_limit: float,
             model: ArmModel | None = None, alpha_integral: str = DEFAULT_ALPHA_INTEGRAL,
             gl_scheme: str = 'direct') -> ControlLaw:
    """Build the law of ``controller_type`` (``ValueError`` naming a bad value).

    ``gains[i]``: joint ``i``'s fields of the spec (:mod:`fost_controller.registry`);
    ``model``: the nominal arm (specs that ``needs_model``; its joint names must be ``joints``);
    ``alpha_integral``, ``gl_scheme``: :class:`ControllerConfig`'s (fuzzy controllers only).
    """
    spec = registry.get(controller_type)
    if spec.needs_model:
        if model is None:
            raise ValueError(f'controller_type {spec.name} needs robot_description or '
                             'robot_description_file (the URDF of the arm)')
        if tuple(model.joint_names) != tuple(joints):
            raise ValueError(f'robot_description: joints {list(model.joint_names)} of the URDF '
                             f'are not the parameter joints = {list(joints)}')
    ctx = LawContext(controller_type=spec.name, h=h, memory=memory, joints=tuple(joints),
                     gains=tuple(dict(g) for g in gains), effort_limit=float(effort_limit),
                     model=model, alpha_integral=alpha_integral, gl_scheme=gl_scheme)
    return spec.make_law(ctx)
