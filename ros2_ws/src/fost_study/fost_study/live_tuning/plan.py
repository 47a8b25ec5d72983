"""What an episode plays: the tuning trajectory, the move back to its start, their references.

The tuning trajectory is the paper's reference (eqs. 43-45), ``r_i(t) = A sin(omega t + phi_i)``
over ``[0, duration]`` (then brought to rest in ``tail`` s, not scored), sent as a
``trajectory_msgs/JointTrajectory`` whose knots every ``knot_step`` carry the exact positions
and velocities ``A omega cos(omega t + phi_i)``; the controller interpolates them with the
cubic Hermite curve of :class:`fost_controller.core.trajectory.HermiteTrajectory`. The score's
reference is that same curve sampled at each state's stamp (what the controller should track),
so scoring uses no model.
The first knot is at ``time_from_start`` 0: the controller then starts the curve exactly at the
message's stamp, without a knot of its own.

The return to the start is one point, ``r(0)`` at rest, ``move`` s after the message's stamp:
the controller starts it from its reference at that stamp (position and velocity), so the move
is smooth; the first return of a run, from wherever the arm is, starts from the arm's position
at rest (:func:`move_knots`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from arm_sim.signals import Reference, ReferenceConfig
from fost_controller.core.trajectory import HermiteTrajectory
from numpy.typing import NDArray

from fost_study.live_tuning.config import EpisodeConfig

__all__ = ['Knots', 'move_knots', 'tuning_knots']


@dataclass(frozen=True)
class Knots:
    """Knots of a trajectory message.

    ``times`` (m,) s from its start; ``positions`` and ``velocities`` (m, 3) rad and rad/s.
    """

    times: NDArray[np.float64]
    positions: NDArray[np.float64]
    velocities: NDArray[np.float64]

    def curve(self) -> HermiteTrajectory:
        """Return the cubic Hermite curve the controller makes of these knots."""
        return HermiteTrajectory(self.times, self.positions, self.velocities)

    def reference(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        """Return the reference positions (n, 3) rad at times ``t`` (n,) s from the start."""
        c = self.curve()
        return np.array([c.sample(float(x))[0] for x in np.asarray(t, dtype=float)])


def tuning_knots(episode: EpisodeConfig, reference: ReferenceConfig | None = None) -> Knots:
    """Knots of the paper's reference over ``[0, episode.duration]`` every ``knot_step``."""
    ref = Reference(reference)
    m = max(1, math.ceil(episode.duration / episode.knot_step - 1e-9))
    t = np.linspace(0.0, episode.duration, m + 1)
    c = ref.config
    pos = ref.value(t)
    vel = c.amplitude * c.omega * np.cos(c.omega * t[:, None] + np.asarray(c.phases))
    tail = episode.tail
    t = np.append(t, episode.duration + tail)
    pos = np.vstack([pos, pos[-1] + vel[-1] * tail / 2.0])
    vel = np.vstack([vel, np.zeros(3)])
    return Knots(t, pos, vel)


def move_knots(start: NDArray[np.float64], goal: NDArray[np.float64],
               duration: float) -> Knots:
    """Return a rest-to-rest move from ``start`` to ``goal`` (rad) in ``duration`` s."""
    if not (math.isfinite(duration) and duration > 0.0):
        raise ValueError(f'duration = {duration!r} must be finite > 0 (s)')
    p = np.vstack([np.asarray(start, dtype=float), np.asarray(goal, dtype=float)])
    if p.shape != (2, 3) or not np.all(np.isfinite(p)):
        raise ValueError(f'start and goal must be 3 finite positions (rad), got {p.tolist()}')
    return Knots(np.array([0.0, float(duration)]), p, np.zeros((2, 3)))
