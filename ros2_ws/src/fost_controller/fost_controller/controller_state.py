"""The controller node's two ``~/state`` messages (``fost_msgs/ControllerState``), reused.

One for the control cycles (per joint: reference, measured (rad), the 8 rows of
:data:`fost_controller.registry.STATE_FIELDS` and the saturated ``effort`` (N·m)), one for the
commands of ``timeout_policy`` (``header.frame_id`` the policy and reason, loop internals NaN).
Both are preallocated: an in-process sink must copy what it keeps before it returns.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from builtin_interfaces.msg import Time
from fost_msgs.msg import ControllerState, JointControllerState
from fost_ros.stamps import ns_to_stamp

__all__ = ['StateMessages']


class StateMessages:
    """The preallocated cycle and loss messages of a controller of ``joints``."""

    def __init__(self, controller_type: str, joints: Sequence[str]) -> None:
        self._cycle = ControllerState(controller_type=controller_type)
        self._cycle_joints = [JointControllerState(name=j) for j in joints]
        self._cycle.joints = self._cycle_joints
        self._loss = ControllerState(controller_type=controller_type)
        self._loss_joints = [JointControllerState(name=j) for j in joints]
        self._loss.joints = self._loss_joints

    def cycle(self, ns: int, index: int, source: str, r: np.ndarray, y: np.ndarray,
              u: np.ndarray, rows: np.ndarray) -> ControllerState:
        """Fill the cycle message: stamp ``ns``, cycle ``index``, ``r``, ``y`` (rad), ``u``.

        ``rows`` (8, n): the law's :data:`~fost_controller.registry.STATE_FIELDS` rows;
        ``source`` goes to ``reference_source``.
        """
        state = self._cycle
        ns_to_stamp(ns, state.header.stamp)
        state.cycle = index
        state.reference_source = source
        for jm, ri, yi, ui, col in zip(self._cycle_joints, r.tolist(), y.tolist(), u.tolist(),
                                       rows.T.tolist(), strict=True):
            jm.reference = ri
            jm.measured = yi
            (jm.error, jm.error_derivative, jm.fuzzy_e, jm.fuzzy_de, jm.layer1_output,
             jm.alpha, jm.integral, jm.effort_unsaturated) = col
            jm.effort = ui
        return state

    def loss(self, stamp: Time, frame_id: str, index: int,
             values: Sequence[float]) -> ControllerState:
        """Fill the loss message: ``effort`` (and unsaturated) ``values`` (N·m), the rest NaN."""
        msg = self._loss
        msg.header.stamp = stamp
        msg.header.frame_id = frame_id
        msg.cycle = index
        nan = math.nan
        for jm, u in zip(self._loss_joints, values, strict=True):
            (jm.reference, jm.measured, jm.error, jm.error_derivative, jm.fuzzy_e, jm.fuzzy_de,
             jm.layer1_output, jm.alpha, jm.integral) = (nan,) * 9
            jm.effort_unsaturated = jm.effort = u
        return msg
