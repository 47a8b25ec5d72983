"""Validated settings of live tuning: the episode, the safety limits and the search.

Every setting is a frozen dataclass checked in ``__post_init__``; a bad value raises
``ValueError`` naming the parameter, the value and the valid range.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

__all__ = ['SEARCHES', 'EpisodeConfig', 'Limits', 'SearchConfig']

#: ``--search`` choices: local CMA-ES (pycma) and Bayesian optimization (optuna's TPE).
SEARCHES = ('cma', 'bayes')


def _positive(name: str, value: float, hi: float = math.inf) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
            math.isfinite(value) and 0.0 < value <= hi):
        raise ValueError(f'{name} = {value!r} must be a finite number in (0, {hi:g}]')


@dataclass(frozen=True)
class EpisodeConfig:
    """Timing of one episode and of the return to the start between episodes.

    Attributes
    ----------
    duration : float
        Length of the tuning trajectory (s, (0, 600]); the paper's reference is 10 s long.
    lead : float
        The trajectory starts this long after the newest state (s of the arm's clock, (0, 5]):
        the message must reach the controller before its start stamp.
    move : float
        Return to the start: length of the move from where the arm is to the start (s, (0, 60]).
    settle : float
        Return to the start: hold the start this long after the move (s, (0, 60]).
    tail : float
        After the tuning trajectory's last point, one more knot ``tail`` s later brings the
        reference to rest (a cubic from ``(r(T), r'(T))`` to ``(r(T) + r'(T) tail / 2, 0)``);
        not scored, it spares the arm the stop of a held last point (s, (0, 10]).
    knot_step : float
        Knot spacing of the tuning trajectory message (s, (0, 1]); the knots carry the
        reference's exact velocities, so the cubic Hermite curve the controller samples is
        within ``A (omega dt)^4 / 384`` of the sine (2e-9 rad at 0.1 s).

    """

    duration: float = 10.0
    lead: float = 0.05
    move: float = 1.0
    settle: float = 0.5
    tail: float = 0.5
    knot_step: float = 0.1

    def __post_init__(self) -> None:
        _positive('duration', self.duration, 600.0)
        _positive('lead', self.lead, 5.0)
        _positive('move', self.move, 60.0)
        _positive('settle', self.settle, 60.0)
        _positive('tail', self.tail, 10.0)
        _positive('knot_step', self.knot_step, 1.0)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready values."""
        return asdict(self)


@dataclass(frozen=True)
class Limits:
    """Per-episode safety limits; crossing one aborts the episode at once.

    Attributes
    ----------
    max_error : float
        Bound on every joint's tracking error ``|r_i - theta_i|`` (rad, (0, 10]).
    max_velocity : float
        Bound on every joint's speed ``|thetadot_i|`` (rad/s, (0, 1000]).
    max_saturation : float
        Longest total time any joint's command may sit at the torque limit
        (``|u_i| >= effort_limit``) in one episode (s, (0, 600]).
    effort_limit : float
        The torque limit the commands saturate at (N·m, (0, 1e6]; the controller's).

    """

    max_error: float = 0.1
    max_velocity: float = 10.0
    max_saturation: float = 0.05
    effort_limit: float = 200.0

    def __post_init__(self) -> None:
        _positive('max_error', self.max_error, 10.0)
        _positive('max_velocity', self.max_velocity, 1000.0)
        _positive('max_saturation', self.max_saturation, 600.0)
        _positive('effort_limit', self.effort_limit, 1e6)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready values."""
        return asdict(self)


@dataclass(frozen=True)
class SearchConfig:
    """The local search around the start gains.

    Attributes
    ----------
    search : {'cma', 'bayes'}
        ``cma``: CMA-ES (pycma) from the start gains with step ``sigma``; ``bayes``: optuna's
        multivariate TPE inside the trust region ``start +- radius * sigma`` (the start
        enqueued first).
    episodes : int
        Search episodes (candidates), [1, 100000]; the start gains are scored first, extra.
    seed : int
        Seed of the search, [0, 2**31 - 1].
    sigma : float
        Step of the log10 coordinates (kp, kd, kupd, kupi): 0.02 = about 4.7 % (0, 1].
    order_sigma : float
        Step of the linear coordinates (the orders mu, lambda) (0, 1].
    popsize : int
        CMA-ES population (0 = pycma's default 4 + 3 ln n), [0, 1000].
    radius : float
        Bayes: half-width of the trust region in steps, (0, 100].
    shrink : float
        Factor applied to the step after an aborted episode, (0, 1].

    """

    search: str = 'cma'
    episodes: int = 100
    seed: int = 0
    sigma: float = 0.02
    order_sigma: float = 0.01
    popsize: int = 0
    radius: float = 3.0
    shrink: float = 0.5

    def __post_init__(self) -> None:
        if self.search not in SEARCHES:
            raise ValueError(f'search = {self.search!r} must be one of {SEARCHES}')
        for name, lo, hi in (('episodes', 1, 100_000), ('seed', 0, 2**31 - 1),
                             ('popsize', 0, 1000)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
                raise ValueError(f'{name} = {v!r} must be an integer in [{lo}, {hi}]')
        _positive('sigma', self.sigma, 1.0)
        _positive('order_sigma', self.order_sigma, 1.0)
        _positive('radius', self.radius, 100.0)
        _positive('shrink', self.shrink, 1.0)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready values."""
        return asdict(self)
