"""PD control with gravity compensation, registered with ``fost_controller`` from outside it.

Per joint ``u_i = kp_i e_i + kd_i ed_i + G_i(y)`` with ``e = r - y`` (rad), ``ed = rd - yd``
(rad/s) and ``G(y)`` the gravity torque of the nominal arm at the measured position
(:meth:`fost_controller.core.arm_model.ArmModel.gravity`, N*m). The node, the simulator, the
tuner and the studies find it through the entry point ``pd_gravity`` of the group
``fost_controller.controllers`` (``pyproject.toml``); it has no batch kernel, so the simulator
runs it through its Python loop.
"""

from __future__ import annotations

import math

import numpy as np
from fost_controller.control_laws import ControlLaw
from fost_controller.registry import STATE_FIELDS, ControllerSpec, GainSpec, LawContext


class PdGravityLaw(ControlLaw):
    """``u = kp e + kd (rd - yd) + G(y)`` on the nominal model (unsaturated, N*m)."""

    needs_velocity = True

    def __init__(self, ctx: LawContext) -> None:
        super().__init__(None)
        self.model, self.g = ctx.model, ctx.g
        self.kp = np.array(ctx.per_joint('kp'))
        self.kd = np.array(ctx.per_joint('kd'))

    def step(self, r, rd, y, yd):  # noqa: ANN001, ANN201 - the ControlLaw signature
        """Return ``(u (n,), internals (8, n))`` for one sample."""
        if rd is None or yd is None:
            raise ValueError('pd_gravity needs the reference and joint velocities')
        e, ed = r - y, rd - yd
        u = self.kp * e + self.kd * ed + self.model.gravity(y, self.g)
        rows = np.full((len(STATE_FIELDS), len(u)), math.nan)
        rows[STATE_FIELDS.index('error')] = e
        rows[STATE_FIELDS.index('error_derivative')] = ed
        rows[STATE_FIELDS.index('effort_unsaturated')] = u
        return u, rows

    def reset(self) -> None:
        """Nothing to clear: the law has no memory."""


SPEC = ControllerSpec(
    name='pd_gravity',
    label='PD + gravity',
    summary='PD with gravity compensation of robot_description',
    family='baseline',
    gains=(
        GainSpec('kp', 'kp', 'N*m/rad', (0.0, 1e6), (100.0,),
                 'position gain kp: u = kp e + kd ed + G(y) (N*m/rad)', search=(1.0, 1e5),
                 rationale='1 N*m/rad to a stiff 1e5 N*m/rad'),
        GainSpec('kd', 'kd', 'N*m*s/rad', (0.0, 1e6), (5.0,),
                 'velocity gain kd on ed = reference velocity - measured velocity (N*m*s/rad)',
                 search=(1e-2, 1e3), rationale='damping from 0.01 to 1000 N*m*s/rad'),
    ),
    make_law=PdGravityLaw,
    log_rows=('error', 'error_derivative', 'effort_unsaturated'),
    needs_model=True,
    needs_velocity=True,
    saturates=False,
    color='tab:cyan',
    linestyle='--',
)
