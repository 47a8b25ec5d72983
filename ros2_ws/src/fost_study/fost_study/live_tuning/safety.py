"""The per-episode safety monitor: which sample crosses which limit.

Sample ``k`` of an episode (stamp ``t_k``) has the reference ``r_k`` (rad), the arm's joint
positions ``theta_k`` (rad) and speeds ``thetadot_k`` (rad/s) and the command ``u_k`` (N·m) that
answered it. The episode is aborted at the first sample where

* ``max_i |r_ik - theta_ik| > max_error`` (``error``), or
* ``max_i |thetadot_ik| > max_velocity`` (``velocity``), or
* the time spent saturated, ``h * #{j <= k : max_i |u_ij| >= effort_limit}``, exceeds
  ``max_saturation`` (``saturation``), or
* a value is not finite (``nonfinite``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from fost_study.live_tuning.config import Limits

__all__ = ['Abort', 'SafetyMonitor']


@dataclass(frozen=True)
class Abort:
    """Why and when an episode was aborted.

    ``limit`` (error, velocity, saturation, nonfinite), ``time`` (s from the episode's start),
    ``value`` (None when not finite) and ``bound``.
    """

    limit: str
    time: float
    value: float | None
    bound: float

    def to_dict(self) -> dict[str, object]:
        """JSON-ready values."""
        return {'limit': self.limit, 'time': self.time, 'value': self.value,
                'bound': self.bound}


class SafetyMonitor:
    """Check each sample of one episode against :class:`Limits` (see the module notes).

    Parameters
    ----------
    limits : Limits
    h : float
        Sample time (s), > 0.

    """

    def __init__(self, limits: Limits, h: float) -> None:
        if not h > 0.0:
            raise ValueError(f'h = {h!r} must be > 0 (s)')
        self.limits = limits
        self.h = float(h)
        self.saturated = 0.0

    def check(self, t: float, r: NDArray[np.float64], theta: NDArray[np.float64],
              thetadot: NDArray[np.float64], u: NDArray[np.float64]) -> Abort | None:
        """Return the :class:`Abort` sample ``t`` (s) causes, or None."""
        lim = self.limits
        e = float(np.max(np.abs(r - theta)))
        v = float(np.max(np.abs(thetadot)))
        a = float(np.max(np.abs(u)))
        if math.isnan(e + v + a) or math.isinf(e + v + a):
            return Abort('nonfinite', t, None, 0.0)
        if e > lim.max_error:
            return Abort('error', t, e, lim.max_error)
        if v > lim.max_velocity:
            return Abort('velocity', t, v, lim.max_velocity)
        if a >= lim.effort_limit:
            self.saturated += self.h
            if self.saturated > lim.max_saturation + 1e-12:
                return Abort('saturation', t, self.saturated, lim.max_saturation)
        return None
