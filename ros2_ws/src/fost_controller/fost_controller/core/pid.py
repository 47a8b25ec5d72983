"""Discrete PID baseline with a filtered derivative, output limits and anti-windup.

One independent SISO loop per joint, vectorised over ``n`` joints (``n = 3`` for the arm,
``3 P`` for a batch of ``P`` arms), in the spirit of ros-controls control_toolbox's ``Pid``
(an independent implementation). At sample ``k`` (sample time ``h``):

* ``e_k = r_k - y_k``; ``I_k = I_{k-1} + e_k h`` (rectangular), then the anti-windup strategy;
* ``D_k = a D_{k-1} + (1 - a) (e_k - e_{k-1}) / h``, ``a = exp(-h / tf)`` (the backward
  difference through ``1 / (tf s + 1)``, zero-order hold; ``tf = 0``: the raw difference;
  ``D_0 = 0`` after construction or :meth:`PidController.reset`);
* ``v_k = kp e_k + ki I_k + kd D_k`` and ``u_k = clip(v_k, u_min, u_max)``, the value returned.

Anti-windup (:data:`ANTIWINDUP`, :func:`antiwindup_step`): ``'none'``, ``'clamp'``,
``'conditional'``, ``'back_calculation'`` (tracking time ``tt >= h``); a joint with ``ki = 0``
has no integral action. Entry points: :class:`PidConfig`, :class:`PidController`. The
strategies in full: ``docs/design.md``, "The controller core".

Units: e in rad, I in rad·s, D in rad/s, kp in N·m/rad, ki in N·m/(rad·s), kd in N·m·s/rad,
u in N·m, h, tf, tt in s.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from numbers import Integral, Real
from typing import cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .gl import validate_h

__all__ = [
    'ANTIWINDUP',
    'DEFAULT_EFFORT_LIMIT',
    'PidConfig',
    'PidController',
    'antiwindup_step',
    'per_joint',
    'validate_antiwindup',
]

#: Anti-windup strategies understood by :func:`antiwindup_step`.
ANTIWINDUP = ('none', 'clamp', 'conditional', 'back_calculation')

#: Torque limit of the paper's arm (N·m): the default output bounds are ``+-`` this.
DEFAULT_EFFORT_LIMIT = 200.0

PerJoint = float | Sequence[float]


def per_joint(
    name: str,
    value: object,
    n: int,
    *,
    low: float = -math.inf,
    allow_inf: bool = False,
) -> tuple[float, ...]:
    """Return ``value`` (a real or a sequence of ``n`` reals) as a tuple of ``n`` floats.

    Parameters
    ----------
    name : str
        Parameter name for the error message.
    value : float or sequence of float
        One value for every joint, or one per joint.
    n : int
        Number of joints.
    low : float
        Smallest admissible value (inclusive).
    allow_inf : bool
        Accept ``+-inf`` (never NaN).

    Raises
    ------
    ValueError
        Wrong length, not a number, NaN, an infinity (unless allowed) or below ``low``; the
        message names the parameter, the value and the valid range.

    """
    rng = f'{"" if allow_inf else "finite "}>= {low:g}'
    if isinstance(value, (Real, np.number)) and not isinstance(value, bool):
        items: list[object] = [value] * n
    else:
        try:
            items = list(cast('Iterable[object]', value))  # not iterable: TypeError
        except TypeError:
            raise ValueError(
                f'{name} = {value!r} is not a number or a sequence of {n}; valid range: {rng}'
            ) from None
        if len(items) != n:
            raise ValueError(f'{name} = {value!r} must hold {n} values (one per joint)')
    out = []
    for v in items:
        if isinstance(v, bool) or not isinstance(v, (Real, np.number)):
            raise ValueError(f'{name} = {value!r} is not numeric; valid range: {rng}')
        f = float(v)
        if math.isnan(f) or (not allow_inf and math.isinf(f)) or f < low:
            raise ValueError(f'{name} = {value!r} is out of range; valid range: {rng}')
        out.append(f)
    return tuple(out)


def validate_antiwindup(
    antiwindup: object,
    n: int,
    h: float,
    u_min: tuple[float, ...],
    u_max: tuple[float, ...],
    i_min: tuple[float, ...],
    i_max: tuple[float, ...],
    tt: object,
) -> tuple[float, ...] | None:
    """Check the saturation / anti-windup settings shared by the baselines; return ``tt``.

    Raises ``ValueError`` (naming parameter, value and valid range) unless ``antiwindup`` is
    one of :data:`ANTIWINDUP`, ``u_min < u_max`` and ``i_min <= i_max`` per joint, and ``tt``
    is ``None`` or finite ``>= h`` (required, not ``None``, for ``'back_calculation'``).
    """
    if antiwindup not in ANTIWINDUP:
        raise ValueError(f'antiwindup = {antiwindup!r} is invalid; valid values: {ANTIWINDUP}')
    for k in range(n):
        if not u_min[k] < u_max[k]:
            raise ValueError(
                f'u_min = {u_min[k]!r}, u_max = {u_max[k]!r} (joint {k}): valid range: '
                'u_min < u_max'
            )
        if not i_min[k] <= i_max[k]:
            raise ValueError(
                f'i_min = {i_min[k]!r}, i_max = {i_max[k]!r} (joint {k}): valid range: '
                'i_min <= i_max'
            )
    if tt is None:
        if antiwindup == 'back_calculation':
            raise ValueError(
                f"tt = None: antiwindup = 'back_calculation' needs a tracking time; "
                f'valid range: finite >= h = {h:g} s'
            )
        return None
    tt_t = per_joint('tt', tt, n, low=0.0)
    for v in tt_t:
        if v < h:
            raise ValueError(f'tt = {tt!r} is out of range; valid range: finite >= h = {h:g} s')
    return tt_t


def antiwindup_step(
    strategy: str,
    integral: NDArray[np.float64],
    e: NDArray[np.float64],
    h: float,
    ki: NDArray[np.float64],
    v_free: NDArray[np.float64],
    u_min: NDArray[np.float64],
    u_max: NDArray[np.float64],
    i_min: NDArray[np.float64],
    i_max: NDArray[np.float64],
    tt: NDArray[np.float64] | None,
    coupling: NDArray[np.float64] | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """One integration step with anti-windup, for an output affine in the integral term.

    The controller's unsaturated output is ``v = v_free + B (ki I)`` with ``B`` the identity
    (``coupling = None``: PID, ``ki I`` in output units) or ``B = coupling`` (computed torque:
    ``B = M_hat(q)``, ``ki I`` in rad/s^2). Pure function (no state), all arrays of shape
    ``(..., n)`` (``coupling`` ``(..., n, n)``).

    With ``I_c = I + e h`` (0 where ``ki = 0``):

    * ``'none'``: ``I_new = I_c``;
    * ``'clamp'``: ``I_new = clip(I_c, i_min / ki, i_max / ki)``, i.e. ``ki I_new`` in
      ``[i_min, i_max]``;
    * ``'conditional'``: ``I_new = I`` where ``v(I) >= u_max`` and ``e > 0``, or
      ``v(I) <= u_min`` and ``e < 0`` (per joint; ``B``'s diagonal is positive, so ``e_j``'s
      sign is the direction it pushes output ``j``), else ``I_c``;
    * ``'back_calculation'``: ``I_new = I_c + h B^-1 (u - v) / (ki tt)``, with ``v = v(I_c)``.

    Parameters
    ----------
    strategy : str
        One of :data:`ANTIWINDUP`.
    integral : ndarray
        ``I_{k-1}``, the integral of the error (rad·s).
    e : ndarray
        Error ``e_k`` (rad).
    h : float
        Sample time (s).
    ki : ndarray
        Integral gains (>= 0).
    v_free : ndarray
        Output without the integral term.
    u_min, u_max : ndarray
        Output bounds.
    i_min, i_max : ndarray
        Bounds of ``ki I`` for ``'clamp'``.
    tt : ndarray or None
        Tracking times (s) for ``'back_calculation'``.
    coupling : ndarray or None
        ``B`` (None = identity).

    Returns
    -------
    integral_new : ndarray
        ``I_k``, the state for the next step.
    v : ndarray
        Unsaturated output of this step.
    u : ndarray
        Saturated output ``clip(v, u_min, u_max)``.

    """
    active = ki > 0.0
    ki_safe = np.where(active, ki, 1.0)

    def output(i_val: NDArray[np.float64]) -> NDArray[np.float64]:
        w = ki * i_val
        if coupling is None:
            return v_free + w
        return v_free + (coupling @ w[..., None])[..., 0]

    cand = np.where(active, integral + e * h, 0.0)
    if strategy == 'none':
        used = cand
    elif strategy == 'clamp':
        used = np.where(active, np.clip(cand, i_min / ki_safe, i_max / ki_safe), 0.0)
    elif strategy == 'conditional':
        v_pre = output(integral)
        hold = active & (((v_pre >= u_max) & (e > 0.0)) | ((v_pre <= u_min) & (e < 0.0)))
        used = np.where(hold, integral, cand)
    elif strategy == 'back_calculation':
        if tt is None:
            raise ValueError("tt = None: antiwindup = 'back_calculation' needs a tracking time")
        v = output(cand)
        u = np.clip(v, u_min, u_max)
        excess = u - v
        if coupling is not None:
            excess = np.linalg.solve(coupling, excess[..., None])[..., 0]
        new = cand + np.where(active, h * excess / (ki_safe * tt), 0.0)
        return new, v, u
    else:
        raise ValueError(f'antiwindup = {strategy!r} is invalid; valid values: {ANTIWINDUP}')
    v = output(used)
    return used, v, np.clip(v, u_min, u_max)


@dataclass(frozen=True)
class PidConfig:
    """Configuration of :class:`PidController` (per-joint values: a float or ``n`` floats).

    Parameters
    ----------
    kp : float or sequence of float
        Proportional gain (N·m/rad), finite >= 0.
    ki : float or sequence of float
        Integral gain (N·m/(rad·s)), finite >= 0; 0 disables the integral of that joint.
    kd : float or sequence of float
        Derivative gain (N·m·s/rad), finite >= 0.
    h : float
        Sample time (s), finite >= 1e-9; default 1e-3 (the paper's 1 ms).
    tf : float or sequence of float
        Derivative filter time constant (s), finite >= 0; 0 = raw backward difference.
    u_min, u_max : float or sequence of float
        Output bounds (N·m), ``u_min < u_max`` (``+-inf`` allowed); default +-200 N·m.
    antiwindup : str
        One of :data:`ANTIWINDUP`; default ``'conditional'``.
    i_min, i_max : float or sequence of float or None
        Bounds of the integral contribution ``ki I`` (N·m) for ``'clamp'``,
        ``i_min <= i_max`` (``+-inf`` allowed); default (None) the output bounds.
    tt : float or sequence of float or None
        Back-calculation tracking time (s), finite ``>= h``; required for
        ``'back_calculation'``, ignored otherwise.
    n_joints : int
        Number of loops ``n``, >= 1; default 3.

    Raises
    ------
    ValueError
        Any value out of range (the message names the parameter, its value and the range).

    Notes
    -----
    After validation every per-joint field holds a tuple of ``n_joints`` floats.

    """

    kp: PerJoint
    ki: PerJoint
    kd: PerJoint
    h: float = 1e-3
    tf: PerJoint = 0.0
    u_min: PerJoint = -DEFAULT_EFFORT_LIMIT
    u_max: PerJoint = DEFAULT_EFFORT_LIMIT
    antiwindup: str = 'conditional'
    i_min: PerJoint | None = None
    i_max: PerJoint | None = None
    tt: PerJoint | None = None
    n_joints: int = 3

    def __post_init__(self) -> None:
        n = self.n_joints
        if isinstance(n, bool) or not isinstance(n, Integral) or int(n) < 1:
            raise ValueError(f'n_joints = {n!r} is out of range; valid range: integer >= 1')
        n = int(n)
        object.__setattr__(self, 'n_joints', n)
        h = validate_h(self.h)
        object.__setattr__(self, 'h', h)
        for name in ('kp', 'ki', 'kd', 'tf'):
            object.__setattr__(self, name, per_joint(name, getattr(self, name), n, low=0.0))
        u_min = per_joint('u_min', self.u_min, n, allow_inf=True)
        u_max = per_joint('u_max', self.u_max, n, allow_inf=True)
        i_min = u_min if self.i_min is None else per_joint('i_min', self.i_min, n, allow_inf=True)
        i_max = u_max if self.i_max is None else per_joint('i_max', self.i_max, n, allow_inf=True)
        tt = validate_antiwindup(self.antiwindup, n, h, u_min, u_max, i_min, i_max, self.tt)
        for name, value in (
            ('u_min', u_min),
            ('u_max', u_max),
            ('i_min', i_min),
            ('i_max', i_max),
            ('tt', tt),
        ):
            object.__setattr__(self, name, value)


class PidController:
    """``n`` independent discrete PID loops (see the module docstring for the equations).

    Parameters
    ----------
    config : PidConfig
        Gains, sample time, filter, limits and anti-windup strategy.

    Notes
    -----
    State (all shape (n,)): the error integral ``I`` (rad·s, :attr:`integral`), the filtered
    derivative ``D`` (rad/s, :attr:`derivative`), the previous error ``e_{k-1}`` and whether
    there is one (false until the first step after construction or :meth:`reset`). The last
    step's signals are kept for logging: :attr:`error`, :attr:`u_unsat`, :attr:`u`.

    """

    def __init__(self, config: PidConfig) -> None:
        if not isinstance(config, PidConfig):
            raise ValueError(f'config must be a PidConfig, got {type(config).__name__}')
        self._config = config
        n = config.n_joints
        self._n = n
        self._kp = np.array(config.kp)
        self._ki = np.array(config.ki)
        self._kd = np.array(config.kd)
        tf = np.array(config.tf)
        # Filter pole a = exp(-h / tf); a = 0 (backward difference) for tf = 0.
        self._a = np.where(tf > 0.0, np.exp(-config.h / np.where(tf > 0.0, tf, 1.0)), 0.0)
        self._u_min = np.array(config.u_min)
        self._u_max = np.array(config.u_max)
        self._i_min = np.array(config.i_min)
        self._i_max = np.array(config.i_max)
        self._tt = None if config.tt is None else np.array(config.tt)
        self._integral = np.zeros(n)
        self._deriv = np.zeros(n)
        self._e_prev = np.zeros(n)
        self._has_prev = False
        self._e = np.zeros(n)
        self._v = np.zeros(n)
        self._u = np.zeros(n)

    @property
    def config(self) -> PidConfig:
        """The configuration."""
        return self._config

    @property
    def n_joints(self) -> int:
        """Number of loops ``n``."""
        return self._n

    @property
    def integral(self) -> NDArray[np.float64]:
        """Error integral ``I`` (rad·s), a copy, shape (n,)."""
        return self._integral.copy()

    @property
    def integral_term(self) -> NDArray[np.float64]:
        """Integral contribution ``ki I`` (N·m) after the last step, a new array."""
        return self._ki * self._integral

    @property
    def derivative(self) -> NDArray[np.float64]:
        """Filtered error derivative ``D`` of the last step (rad/s), a copy."""
        return self._deriv.copy()

    @property
    def error(self) -> NDArray[np.float64]:
        """Error ``e = r - y`` of the last step (rad), a copy."""
        return self._e.copy()

    @property
    def u_unsat(self) -> NDArray[np.float64]:
        """Unsaturated output ``v`` of the last step (N·m), a copy."""
        return self._v.copy()

    @property
    def u(self) -> NDArray[np.float64]:
        """Saturated output of the last step (N·m), a copy."""
        return self._u.copy()

    def _input(self, name: str, x: ArrayLike) -> NDArray[np.float64]:
        try:
            a = np.asarray(x, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f'{name} = {x!r} is not numeric') from None
        if a.shape != (self._n,):
            raise ValueError(f'{name} must have shape ({self._n},), got {a.shape}')
        if not np.isfinite(a).all():
            raise ValueError(f'{name} must be finite (rad), got {a!r}')
        return a

    def step(self, r: ArrayLike, y: ArrayLike) -> NDArray[np.float64]:
        """Advance every loop by one sample.

        Parameters
        ----------
        r, y : array_like, shape (n,)
            Reference and measured positions (rad), finite.

        Returns
        -------
        ndarray, shape (n,)
            Saturated output ``u_k`` (N·m), a new array.

        Raises
        ------
        ValueError
            Wrong shape or a NaN/inf in ``r`` or ``y`` (named); the state is unchanged.

        """
        ra = self._input('r', r)
        ya = self._input('y', y)
        cfg = self._config
        e = ra - ya
        if self._has_prev:
            deriv = self._a * self._deriv + (1.0 - self._a) * (e - self._e_prev) / cfg.h
        else:
            deriv = np.zeros(self._n)
        v_free = self._kp * e + self._kd * deriv
        integral, v, u = antiwindup_step(
            cfg.antiwindup,
            self._integral,
            e,
            cfg.h,
            self._ki,
            v_free,
            self._u_min,
            self._u_max,
            self._i_min,
            self._i_max,
            self._tt,
        )
        self._integral = integral
        self._deriv = deriv
        self._e_prev = e
        self._has_prev = True
        self._e = e
        self._v = v
        self._u = u
        return u.copy()

    def reset(self) -> None:
        """Clear the integral, the derivative filter and the previous error; keep the config."""
        self._integral = np.zeros(self._n)
        self._deriv = np.zeros(self._n)
        self._e_prev = np.zeros(self._n)
        self._has_prev = False
        self._e = np.zeros(self._n)
        self._v = np.zeros(self._n)
        self._u = np.zeros(self._n)
