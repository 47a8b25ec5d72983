"""Computed-torque (inverse-dynamics) baseline with PID outer loop and anti-windup.

With a *nominal* arm model ``(M_hat, b_hat)`` (an :class:`~.arm_model.ArmModel`), at sample
``k`` (sample time ``h``, s):

* ``e = r - q`` (rad), ``ed = rd - qd`` (rad/s), ``I_k = I_{k-1} + e h`` (rad·s, with the
  anti-windup strategy of :func:`~.pid.antiwindup_step`, in acceleration space);
* commanded acceleration ``a = rdd + kp e + kd ed + ki I`` (rad/s^2);
* ``tau_unsat = M_hat(q) a + b_hat(q, qd)`` (N·m), ``tau = clip(tau_unsat, u_min, u_max)``.

On a perfect model and without saturation the closed loop is ``e''' + kd e'' + kp e' + ki e =
0`` per joint; the default gains place its three poles at ``-10`` rad/s (``kp = 300``, ``kd =
30``, ``ki = 1000``). The controller uses only :attr:`ComputedTorqueConfig.model` (default: the
paper's nominal arm) and :attr:`ComputedTorqueConfig.g`, never the plant's true parameters;
``rdd = None`` is fed forward per :attr:`ComputedTorqueConfig.rdd_source`. Entry points:
:class:`ComputedTorqueConfig`, :class:`ComputedTorqueController`. Nominal model, reference
acceleration and anti-windup in full: ``docs/design.md``, "The controller core".

Units: kp in 1/s^2, kd in 1/s, ki in 1/s^3, torques in N·m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from numbers import Integral

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .arm_model import DEFAULT_G, ArmModel
from .gl import validate_h
from .pid import (
    ANTIWINDUP,
    DEFAULT_EFFORT_LIMIT,
    PerJoint,
    antiwindup_step,
    per_joint,
    validate_antiwindup,
)

__all__ = [
    'ANTIWINDUP',
    'RDD_SOURCES',
    'ComputedTorqueConfig',
    'ComputedTorqueController',
]

#: Feedforward used when ``step`` is given ``rdd = None``.
RDD_SOURCES = ('finite_difference', 'zero')


def _paper_model() -> ArmModel:
    return ArmModel.from_lengths()


@dataclass(frozen=True)
class ComputedTorqueConfig:
    """Configuration of :class:`ComputedTorqueController` (per-joint: a float or ``n`` floats).

    Parameters
    ----------
    model : ArmModel
        Nominal model of the arm (never updated from the plant); default the paper's arm
        (``ArmModel.from_lengths()``). ``n`` = ``model.n_joints``.
    kp : float or sequence of float
        Position gain (1/s^2), finite >= 0; default 300.
    kd : float or sequence of float
        Velocity gain (1/s), finite >= 0; default 30.
    ki : float or sequence of float
        Integral gain (1/s^3), finite >= 0; default 1000 (0 disables the integral).
    h : float
        Sample time (s), finite >= 1e-9; default 1e-3.
    u_min, u_max : float or sequence of float
        Torque bounds (N·m), ``u_min < u_max``; default +-200 N·m.
    antiwindup : str
        One of :data:`ANTIWINDUP`; default ``'conditional'``.
    i_min, i_max : float or sequence of float
        Bounds of ``ki I`` (rad/s^2) for ``'clamp'``, ``i_min <= i_max``; default +-inf.
    tt : float or sequence of float or None
        Back-calculation tracking time (s), finite ``>= h``; required for
        ``'back_calculation'``.
    g : float
        Nominal gravitational acceleration along -y (m/s^2), finite >= 0; default 9.8.
    rdd_source : str
        Feedforward when ``rdd`` is None: one of :data:`RDD_SOURCES`; default
        ``'finite_difference'``.

    Raises
    ------
    ValueError
        Any value out of range (the message names the parameter, its value and the range).

    """

    model: ArmModel = field(default_factory=_paper_model)
    kp: PerJoint = 300.0
    kd: PerJoint = 30.0
    ki: PerJoint = 1000.0
    h: float = 1e-3
    u_min: PerJoint = -DEFAULT_EFFORT_LIMIT
    u_max: PerJoint = DEFAULT_EFFORT_LIMIT
    antiwindup: str = 'conditional'
    i_min: PerJoint = -math.inf
    i_max: PerJoint = math.inf
    tt: PerJoint | None = None
    g: float = DEFAULT_G
    rdd_source: str = 'finite_difference'

    def __post_init__(self) -> None:
        if not isinstance(self.model, ArmModel):
            raise ValueError(f'model must be an ArmModel, got {type(self.model).__name__}')
        n = self.model.n_joints
        h = validate_h(self.h)
        object.__setattr__(self, 'h', h)
        for name in ('kp', 'kd', 'ki'):
            object.__setattr__(self, name, per_joint(name, getattr(self, name), n, low=0.0))
        bounds = {
            name: per_joint(name, getattr(self, name), n, allow_inf=True)
            for name in ('u_min', 'u_max', 'i_min', 'i_max')
        }
        tt = validate_antiwindup(
            self.antiwindup,
            n,
            h,
            bounds['u_min'],
            bounds['u_max'],
            bounds['i_min'],
            bounds['i_max'],
            self.tt,
        )
        for name, value in bounds.items():
            object.__setattr__(self, name, value)
        object.__setattr__(self, 'tt', tt)
        (g,) = per_joint('g', self.g, 1, low=0.0)
        object.__setattr__(self, 'g', g)
        if self.rdd_source not in RDD_SOURCES:
            raise ValueError(
                f'rdd_source = {self.rdd_source!r} is invalid; valid values: {RDD_SOURCES}'
            )


class ComputedTorqueController:
    """Computed-torque controller on a nominal model (see the module docstring).

    Parameters
    ----------
    config : ComputedTorqueConfig
        Nominal model, gains, sample time, limits and anti-windup strategy.
    batch_shape : tuple of int
        Leading shape of a batch of independent arms (default ``()``: one arm). Every input
        of :meth:`step` has shape ``batch_shape + (n,)``.

    Notes
    -----
    State (shape ``batch_shape + (n,)``): the error integral ``I`` (rad·s,
    :attr:`integral`), the previous reference velocity (for the ``rdd`` finite difference) and
    whether there is one. The last step's signals are kept: :attr:`error`, :attr:`tau_unsat`,
    :attr:`tau`, :attr:`rdd_used`.

    """

    # the state, set by reset() (annotated here: step(), which also assigns it, comes first)
    _integral: NDArray[np.float64]
    _rd_prev: NDArray[np.float64]
    _has_prev: bool

    def __init__(self, config: ComputedTorqueConfig, batch_shape: tuple[int, ...] = ()) -> None:
        if not isinstance(config, ComputedTorqueConfig):
            raise ValueError(
                f'config must be a ComputedTorqueConfig, got {type(config).__name__}'
            )
        if not isinstance(batch_shape, tuple) or not all(
            isinstance(s, Integral) and not isinstance(s, bool) and s >= 0 for s in batch_shape
        ):
            raise ValueError(
                f'batch_shape = {batch_shape!r} is invalid; valid range: a tuple of integers >= 0'
            )
        shape = tuple(int(s) for s in batch_shape)
        self._config = config
        self._model = config.model
        self._n = config.model.n_joints
        self._shape = shape + (self._n,)
        self._kp = np.array(config.kp)
        self._kd = np.array(config.kd)
        self._ki = np.array(config.ki)
        self._u_min = np.array(config.u_min)
        self._u_max = np.array(config.u_max)
        self._i_min = np.array(config.i_min)
        self._i_max = np.array(config.i_max)
        self._tt = None if config.tt is None else np.array(config.tt)
        self.reset()

    @property
    def config(self) -> ComputedTorqueConfig:
        """The configuration."""
        return self._config

    @property
    def model(self) -> ArmModel:
        """The nominal model the controller uses (never the plant's)."""
        return self._model

    @property
    def n_joints(self) -> int:
        """Number of joints ``n``."""
        return self._n

    @property
    def shape(self) -> tuple[int, ...]:
        """Shape of every input and output: ``batch_shape + (n,)``."""
        return self._shape

    @property
    def integral(self) -> NDArray[np.float64]:
        """Error integral ``I`` (rad·s), a copy."""
        return self._integral.copy()

    @property
    def error(self) -> NDArray[np.float64]:
        """Position error ``r - q`` of the last step (rad), a copy."""
        return self._e.copy()

    @property
    def rdd_used(self) -> NDArray[np.float64]:
        """Reference acceleration fed forward on the last step (rad/s^2), a copy."""
        return self._rdd.copy()

    @property
    def tau_unsat(self) -> NDArray[np.float64]:
        """Unsaturated torque of the last step (N·m), a copy."""
        return self._v.copy()

    @property
    def tau(self) -> NDArray[np.float64]:
        """Saturated torque of the last step (N·m), a copy."""
        return self._u.copy()

    def _input(self, name: str, x: ArrayLike, unit: str) -> NDArray[np.float64]:
        try:
            a = np.asarray(x, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f'{name} = {x!r} is not numeric') from None
        if a.shape != self._shape:
            raise ValueError(f'{name} must have shape {self._shape}, got {a.shape}')
        if not np.isfinite(a).all():
            raise ValueError(f'{name} must be finite ({unit}), got {a!r}')
        return a

    def step(
        self,
        r: ArrayLike,
        rd: ArrayLike,
        rdd: ArrayLike | None,
        q: ArrayLike,
        qd: ArrayLike,
    ) -> NDArray[np.float64]:
        """Compute the saturated joint torques for one sample.

        Parameters
        ----------
        r, rd : array_like, shape ``batch_shape + (n,)``
            Reference position (rad) and velocity (rad/s), finite.
        rdd : array_like or None
            Reference acceleration (rad/s^2), finite; None: see
            :attr:`ComputedTorqueConfig.rdd_source`.
        q, qd : array_like, shape ``batch_shape + (n,)``
            Measured joint position (rad) and velocity (rad/s), finite.

        Returns
        -------
        ndarray, shape ``batch_shape + (n,)``
            ``tau = clip(M_hat(q) (rdd + kp e + kd ed + ki I) + b_hat(q, qd))`` (N·m), new.

        Raises
        ------
        ValueError
            Wrong shape or a NaN/inf input (named); the state is unchanged.

        """
        ra = self._input('r', r, 'rad')
        rda = self._input('rd', rd, 'rad/s')
        qa = self._input('q', q, 'rad')
        qda = self._input('qd', qd, 'rad/s')
        cfg = self._config
        if rdd is not None:
            rdda = self._input('rdd', rdd, 'rad/s^2')
        elif cfg.rdd_source == 'finite_difference' and self._has_prev:
            rdda = (rda - self._rd_prev) / cfg.h
        else:
            rdda = np.zeros(self._shape)
        e = ra - qa
        ed = rda - qda
        m_hat, b_hat = self._model.mass_matrix_and_bias(qa, qda, cfg.g)
        a_free = rdda + self._kp * e + self._kd * ed
        v_free = (m_hat @ a_free[..., None])[..., 0] + b_hat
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
            coupling=m_hat,
        )
        self._integral = integral
        self._rd_prev = rda.copy()
        self._has_prev = True
        self._e = e
        self._rdd = rdda
        self._v = v
        self._u = u
        return u.copy()

    def reset(self) -> None:
        """Clear the integral and the previous reference velocity; keep the config."""
        self._integral = np.zeros(self._shape)
        self._rd_prev = np.zeros(self._shape)
        self._has_prev = False
        self._e = np.zeros(self._shape)
        self._rdd = np.zeros(self._shape)
        self._v = np.zeros(self._shape)
        self._u = np.zeros(self._shape)
