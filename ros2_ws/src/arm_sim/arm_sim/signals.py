"""Reference, disturbances and sensor noise (Section 6 eqs. 43-45, Section 7 eqs. 48-50).

Every generator is a small class built from a validated frozen config dataclass. Time is meant to
be given as ``t = k * h`` from an integer step counter ``k`` (or as ``k`` itself for the stateful
:class:`OutputDisturbance`), so that every run is exactly reproducible. An amplitude (or ``per``)
of zero is exactly transparent: the generators then return exact zeros.

Units: s, rad, N·m.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from arm_sim._jit import first_order_lag

__all__ = [
    'NOISE_LAWS',
    'InputDisturbance',
    'InputDisturbanceConfig',
    'OutputDisturbance',
    'OutputDisturbanceConfig',
    'Reference',
    'ReferenceConfig',
    'SensorNoise',
    'SensorNoiseConfig',
    'hold_steps',
    'reference',
]

_DEFAULT_PHASES = (0.0, -math.pi / 4.0, -math.pi / 2.0)


def _check(name: str, value: object, rng: str, ok: object) -> float:
    """Return ``float(value)`` if it is a finite real number satisfying ``ok``, else ValueError."""
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ValueError(f'{name} = {value!r} is not a number; valid range: {rng}') from None
    if isinstance(value, bool) or not math.isfinite(v) or not ok(v):  # type: ignore[operator]
        raise ValueError(f'{name} = {value!r} is out of range; valid range: {rng}')
    return v


def _finite(name: str, value: object) -> float:
    return _check(name, value, 'finite real', lambda v: True)


def _nonneg(name: str, value: object) -> float:
    return _check(name, value, 'finite >= 0', lambda v: v >= 0.0)


def _positive(name: str, value: object) -> float:
    return _check(name, value, 'finite > 0', lambda v: v > 0.0)


def _phases(value: object) -> tuple[float, float, float]:
    try:
        seq = tuple(value)  # type: ignore[arg-type]
    except TypeError:
        raise ValueError(
            f'phases = {value!r} must be a sequence of 3 finite reals (rad)'
        ) from None
    if len(seq) != 3:
        raise ValueError(f'phases = {value!r} must be a sequence of 3 finite reals (rad)')
    a, b, c = (_finite(f'phases[{i}]', v) for i, v in enumerate(seq))
    return a, b, c


# ---------------------------------------------------------------------------------------------
# Reference trajectory (eqs. 43-45)
# ---------------------------------------------------------------------------------------------


def reference(
    t: float | np.ndarray,
    amplitude: float = 1.0,
    omega: float = 0.2 * math.pi,
    phases: Sequence[float] = _DEFAULT_PHASES,
) -> np.ndarray:
    """Desired joint angles ``theta_r,i(t) = A sin(omega t + phi_i)`` (eqs. 43-45).

    Parameters
    ----------
    t : float or array_like, shape (...)
        Time (s), preferably ``k * h``.
    amplitude : float
        ``A`` (rad); the paper uses 1.
    omega : float
        Angular frequency (rad/s); the paper uses ``0.2 pi``.
    phases : sequence of 3 floats
        ``phi_i`` (rad); the paper uses ``(0, -pi/4, -pi/2)``.

    Returns
    -------
    ndarray, shape (..., 3)
        Reference angles (rad).

    """
    t = np.asarray(t, dtype=np.float64)
    ph = np.asarray(phases, dtype=np.float64)
    if ph.shape != (3,):
        raise ValueError(f'phases must have shape (3,), got {ph.shape}')
    return amplitude * np.sin(omega * t[..., None] + ph)


@dataclass(frozen=True)
class ReferenceConfig:
    """Reference trajectory of eqs. 43-45.

    Parameters
    ----------
    amplitude : float
        Amplitude (rad), finite >= 0.
    frequency_hz : float
        Frequency (Hz), finite >= 0; the paper's ``0.2 pi`` rad/s is 0.1 Hz.
    phases : tuple of 3 floats
        Phase of each joint (rad), finite.

    """

    amplitude: float = 1.0
    frequency_hz: float = 0.1
    phases: tuple[float, float, float] = _DEFAULT_PHASES

    def __post_init__(self) -> None:
        _nonneg('amplitude', self.amplitude)
        _nonneg('frequency_hz', self.frequency_hz)
        object.__setattr__(self, 'phases', _phases(self.phases))

    @property
    def omega(self) -> float:
        """Angular frequency ``2 pi f`` (rad/s)."""
        return 2.0 * math.pi * float(self.frequency_hz)


class Reference:
    """Reference generator of eqs. 43-45 built from a :class:`ReferenceConfig`."""

    def __init__(self, config: ReferenceConfig | None = None) -> None:
        self.config = ReferenceConfig() if config is None else config

    def value(self, t: float | np.ndarray) -> np.ndarray:
        """Return the reference angles (rad) at time ``t`` (s); shape ``(..., 3)``."""
        c = self.config
        return reference(t, float(c.amplitude), c.omega, c.phases)

    def at_step(self, k: int | np.ndarray, h: float) -> np.ndarray:
        """Return the reference angles (rad) at ``t = k * h``."""
        return self.value(np.asarray(k) * h)


# ---------------------------------------------------------------------------------------------
# Input disturbance (eq. 48)
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class InputDisturbanceConfig:
    """Rectangular pulse at the controller output, eq. 48: ``d = A [u(t - t_on) - u(t - t_off)]``.

    Parameters
    ----------
    amplitude : float
        ``A`` (N·m), finite (either sign; the paper uses +-0.5 ... +-5).
    t_on : float
        Switch-on time (s), finite >= 0; the paper uses 2.
    t_off : float
        Switch-off time (s), finite >= t_on; the paper uses 6.

    """

    amplitude: float = 0.0
    t_on: float = 2.0
    t_off: float = 6.0

    def __post_init__(self) -> None:
        _finite('amplitude', self.amplitude)
        t_on = _nonneg('t_on', self.t_on)
        _check('t_off', self.t_off, f'finite >= t_on = {t_on:g}', lambda v: v >= t_on)


class InputDisturbance:
    """Input (torque) disturbance of eq. 48, the same value on all three joints.

    ``d(t) = A`` for ``t_on <= t < t_off``, else 0 (the unit step is taken as right-continuous,
    ``u(0) = 1``). Times are compared exactly as given, so pass ``t = k * h``.

    Parameters
    ----------
    amplitude : float
        ``A`` (N·m).
    t_on, t_off : float
        Switch-on and switch-off times (s).

    """

    def __init__(self, amplitude: float = 0.0, t_on: float = 2.0, t_off: float = 6.0) -> None:
        self.config = InputDisturbanceConfig(amplitude, t_on, t_off)

    @classmethod
    def from_config(cls, config: InputDisturbanceConfig) -> InputDisturbance:
        """Build from a config dataclass."""
        return cls(config.amplitude, config.t_on, config.t_off)

    def value(self, t: float | np.ndarray) -> np.ndarray:
        """Disturbance torque (N·m) on each joint at time ``t`` (s); shape ``(..., 3)``."""
        c = self.config
        t = np.asarray(t, dtype=np.float64)
        on = (t >= c.t_on) & (t < c.t_off)
        d = np.where(on, float(c.amplitude), 0.0)
        return np.repeat(d[..., None], 3, axis=-1)

    def at_step(self, k: int | np.ndarray, h: float) -> np.ndarray:
        """Disturbance torque (N·m) at ``t = k * h``."""
        return self.value(np.asarray(k) * h)

    def scalar(self, t: float) -> float:
        """Return the torque of :meth:`value` at one time ``t`` (s), on every joint (N·m).

        Equal to every element of ``value(t)``; the per-message path of the disturbance node
        (no array per command).
        """
        c = self.config
        return float(c.amplitude) if c.t_on <= t < c.t_off else 0.0


# ---------------------------------------------------------------------------------------------
# Output disturbance (eq. 49)
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class OutputDisturbanceConfig:
    """Filtered pulse train added to the measured joint angles (eq. 49).

    Parameters
    ----------
    amplitude : float
        Pulse height ``A`` (rad), finite (the paper uses 0.05 ... 0.5).
    period : float
        Pulse period (s), finite > 0; the paper uses 4.
    duty : float
        Fraction of the period the pulse is high, in [0, 1]; the paper uses 0.75.
    t_on : float
        Gate-on time ``u(t - t_on)`` (s), finite >= 0; the paper uses 1.
    tau_filter : float
        Time constant of the first-order filter ``1 / (tau s + 1)`` (s), finite > 0; paper: 1.
    h : float
        Sample time (s), finite > 0 (the plant's 1 ms).

    """

    amplitude: float = 0.0
    period: float = 4.0
    duty: float = 0.75
    t_on: float = 1.0
    tau_filter: float = 1.0
    h: float = 1e-3

    def __post_init__(self) -> None:
        _finite('amplitude', self.amplitude)
        _positive('period', self.period)
        _check('duty', self.duty, '[0, 1]', lambda v: 0.0 <= v <= 1.0)
        _nonneg('t_on', self.t_on)
        _positive('tau_filter', self.tau_filter)
        _positive('h', self.h)


class OutputDisturbance:
    """Output disturbance of eq. 49: a gated pulse train through ``1 / (tau s + 1)``.

    The pulse is ``p(t) = A`` when ``t >= t_on`` and ``((t - t_on) mod period) < duty * period``,
    else 0, evaluated at ``t_k = k * h``.

    Discretisation: the pulse is treated as held constant over each sample interval
    (zero-order hold), for which the exact discrete equivalent of the first-order lag is

        x_{k+1} = a x_k + (1 - a) p_k,    a = exp(-h / tau),    x_0 = 0,

    with ``1 - a`` computed as ``-expm1(-h / tau)``. This is exact (no truncation error) for a
    pulse whose edges fall on sample instants, as in the paper's setting with h = 1 ms: at
    ``t_on + n h`` in the first high phase, ``x = A (1 - exp(-n h / tau))``. ``x_k`` depends on
    the pulse up to ``t_{k-1}`` only (causal, no direct feed-through).

    Parameters
    ----------
    amplitude : float
        Pulse height ``A`` (rad).
    period, duty, t_on, tau_filter, h : float
        See :class:`OutputDisturbanceConfig`.

    """

    def __init__(
        self,
        amplitude: float = 0.0,
        period: float = 4.0,
        duty: float = 0.75,
        t_on: float = 1.0,
        tau_filter: float = 1.0,
        h: float = 1e-3,
    ) -> None:
        self.config = OutputDisturbanceConfig(amplitude, period, duty, t_on, tau_filter, h)
        c = self.config
        self._amp = float(c.amplitude)
        self._period = float(c.period)
        self._high = float(c.duty) * self._period
        self._t_on = float(c.t_on)
        self._h = float(c.h)
        x = -self._h / float(c.tau_filter)
        self._a = math.exp(x)
        self._b = -math.expm1(x)
        self.reset()

    @classmethod
    def from_config(cls, config: OutputDisturbanceConfig) -> OutputDisturbance:
        """Build from a config dataclass."""
        c = config
        return cls(c.amplitude, c.period, c.duty, c.t_on, c.tau_filter, c.h)

    @property
    def coefficients(self) -> tuple[float, float]:
        """``(a, 1 - a)`` of the discrete filter."""
        return self._a, self._b

    def reset(self) -> None:
        """Restart at step 0 with the filter at rest."""
        self._x = 0.0
        self._k = 0

    def pulse(self, k: int | np.ndarray) -> np.ndarray:
        """Unfiltered gated pulse ``p(t_k)`` (rad) at steps ``k``; shape of ``k``."""
        t = np.asarray(k) * self._h
        s = t - self._t_on
        high = (t >= self._t_on) & (np.mod(s, self._period) < self._high)
        return np.where(high, self._amp, 0.0)

    def sample(self, k: int) -> np.ndarray:
        """Return the filtered disturbance (rad) at step ``k`` on each joint, shape (3,).

        Must be called with ``k = 0, 1, 2, ...`` in order after construction or :meth:`reset`.

        Raises
        ------
        ValueError
            If ``k`` is not the expected next step.

        """
        if k != self._k:
            raise ValueError(
                f'k = {k!r}: OutputDisturbance.sample must be called in order; '
                f'expected step {self._k} (call reset() to restart at 0)'
            )
        x = self._x
        p = float(self.pulse(k))
        self._x = self._a * x + self._b * p
        self._k += 1
        return np.full(3, x)

    def trajectory(self, n_steps: int) -> np.ndarray:
        """Return the filtered disturbance (rad) of steps ``0 .. n_steps - 1`` (= ``sample``).

        Returns
        -------
        ndarray, shape (n_steps,)

        """
        if isinstance(n_steps, bool) or not isinstance(n_steps, (int, np.integer)) or n_steps < 0:
            raise ValueError(f'n_steps = {n_steps!r} must be an integer >= 0')
        p = np.ascontiguousarray(self.pulse(np.arange(n_steps)), dtype=np.float64)
        out = np.empty(int(n_steps))
        first_order_lag(p, self._a, self._b, out)  # same arithmetic as sample()
        return out


# ---------------------------------------------------------------------------------------------
# Sensor noise (eq. 50)
# ---------------------------------------------------------------------------------------------


#: Laws of the sensor noise's ``rand`` (:class:`SensorNoiseConfig`): ``'uniform_pm1'`` is
#: uniform on [-1, 1) (``rng.uniform(-1, 1, 3)``), ``'uniform_01'`` uniform on [0, 1)
#: (``rng.uniform(0, 1, 3)``, MATLAB's ``rand``).
NOISE_LAWS = ('uniform_pm1', 'uniform_01')
_LAW_BOUNDS = {'uniform_pm1': (-1.0, 1.0), 'uniform_01': (0.0, 1.0)}


def hold_steps(hold: float, h: float) -> int:
    """Return ``hold / h`` as an integer >= 1, or raise ValueError unless a multiple of ``h``.

    ``hold`` and ``h`` (s) must be finite > 0; the ratio must be within ``1e-9`` (relative) of an
    integer >= 1 (``hold = 0.1``, ``h = 1e-3`` gives 100).
    """
    hh = _positive('h', h)
    hd = _positive('hold', hold)
    n = round(hd / hh)
    if n < 1 or abs(n * hh - hd) > 1e-9 * max(hh, hd):
        raise ValueError(
            f'hold = {hold!r} is out of range; valid range: a positive integer multiple of '
            f'h = {h!r} s'
        )
    return int(n)


@dataclass(frozen=True)
class SensorNoiseConfig:
    """Reference-proportional sensor noise of eq. 50.

    Parameters
    ----------
    per : float
        Noise level as a fraction of the instantaneous reference, finite >= 0
        (the paper uses 0.001 ... 0.010).
    seed : int or None
        Seed for ``numpy.random.default_rng``, an integer >= 0 (None: fresh entropy, not
        reproducible).
    hold : float
        Sample-and-hold time of ``rand`` (s), a positive integer multiple of ``h``: a new draw
        every ``hold / h`` steps, held in between. Default 1e-3 (a new draw every step at the
        paper's h; Simulink's random blocks default to 0.1 s).
    h : float
        Step (s) at which :meth:`SensorNoise.sample` is called, finite > 0; default 1e-3.
    law : {'uniform_pm1', 'uniform_01'}
        Distribution of ``rand`` (:data:`NOISE_LAWS`): uniform on [-1, 1) (default) or on
        [0, 1) (MATLAB's ``rand``).

    """

    per: float = 0.0
    seed: int | None = 0
    hold: float = 1e-3
    h: float = 1e-3
    law: str = 'uniform_pm1'

    def __post_init__(self) -> None:
        _nonneg('per', self.per)
        s = self.seed
        bad = isinstance(s, bool) or not isinstance(s, (int, np.integer)) or s < 0
        if s is not None and bad:
            raise ValueError(f'seed = {s!r} is out of range; valid range: integer >= 0 or None')
        hold_steps(self.hold, self.h)
        if self.law not in NOISE_LAWS:
            raise ValueError(f'law = {self.law!r} is not one of {NOISE_LAWS}')

    @property
    def hold_steps(self) -> int:
        """Steps per draw, ``hold / h`` (1: a new draw every step)."""
        return hold_steps(self.hold, self.h)


class SensorNoise:
    """Sensor noise of eq. 50: ``theta_s = theta + theta_r * per * rand``, held ``hold`` s.

    The object counts its :meth:`sample` calls (steps ``k = 0, 1, ...`` since construction or
    :meth:`reset`). At every step with ``k % n_hold == 0`` (``n_hold = hold / h``) it draws
    exactly three uniforms, ``rng.uniform(lo, hi, 3)`` with ``(lo, hi) = (-1, 1)`` for
    ``'uniform_pm1'`` or ``(0, 1)`` for ``'uniform_01'``, one per joint, and holds them until the
    next such step; every step returns ``theta_r(k) * per * rand`` with the *current* reference
    and the held ``rand``. So the ``i``-th draw of the generator is the ``rand`` of hold interval
    ``i``, whatever ``per`` (drawn even for ``per = 0``) and the reference are: the stream
    depends on the seed (and the hold) only, and ``hold = h`` is one draw per step (the
    behaviour without a hold).

    Parameters
    ----------
    per : float
        Noise level (fraction of the reference), finite >= 0.
    seed : int or None
        Seed for ``numpy.random.default_rng``; ignored if ``rng`` is given.
    rng : numpy.random.Generator, optional
        Injected generator. :meth:`reset` restores the state it had at construction.
    hold, h : float
        Hold time and step (s), see :class:`SensorNoiseConfig`; default 1e-3 both.
    law : {'uniform_pm1', 'uniform_01'}
        Distribution of ``rand``, see :data:`NOISE_LAWS`.

    """

    def __init__(
        self,
        per: float = 0.0,
        seed: int | None = 0,
        rng: np.random.Generator | None = None,
        *,
        hold: float = 1e-3,
        h: float = 1e-3,
        law: str = 'uniform_pm1',
    ) -> None:
        self.config = SensorNoiseConfig(per, seed, hold, h, law)
        if rng is not None and not isinstance(rng, np.random.Generator):
            raise ValueError(f'rng = {rng!r} must be a numpy.random.Generator')
        self._rng = np.random.default_rng(seed) if rng is None else rng
        self._initial_state = self._rng.bit_generator.state
        self._per = float(per)
        self._n_hold = self.config.hold_steps
        self._lo, self._hi = _LAW_BOUNDS[law]
        self._k = 0
        self._held = np.zeros(3)

    @classmethod
    def from_config(
        cls, config: SensorNoiseConfig, rng: np.random.Generator | None = None
    ) -> SensorNoise:
        """Build from a config dataclass."""
        c = config
        return cls(c.per, c.seed, rng, hold=c.hold, h=c.h, law=c.law)

    @property
    def step(self) -> int:
        """Number of :meth:`sample` calls (steps) since construction or :meth:`reset`."""
        return self._k

    def reset(self) -> None:
        """Re-seed: restore the generator to its state at construction and restart at step 0."""
        self._rng.bit_generator.state = self._initial_state
        self._k = 0
        self._held = np.zeros(3)

    def set_per(self, per: float) -> None:
        """Change the noise level; the generator, the step count and the held draw are kept."""
        self.config = SensorNoiseConfig(
            per, self.config.seed, self.config.hold, self.config.h, self.config.law
        )
        self._per = float(per)

    def sample(self, theta_r: object) -> np.ndarray:
        """Noise (rad) to add to the measured angles, ``theta_r * per * rand``, shape (3,).

        Draws ``rand`` (3 uniforms) at steps ``k % n_hold == 0`` only, else reuses the held one,
        then advances the step count.

        Parameters
        ----------
        theta_r : array_like, shape (3,)
            Instantaneous reference angles (rad), finite.

        """
        try:
            r = np.array(theta_r, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(
                f'theta_r = {theta_r!r} is not a numeric array of shape (3,)'
            ) from None
        if r.shape != (3,) or not np.all(np.isfinite(r)):
            raise ValueError(f'theta_r must be a finite array of shape (3,), got {theta_r!r}')
        if self._k % self._n_hold == 0:
            self._held = self._rng.uniform(self._lo, self._hi, 3)
        self._k += 1
        return r * self._per * self._held

    def trajectory(self, theta_r: object) -> np.ndarray:
        """Noise (rad) of the next ``n`` steps for references ``theta_r`` (n, 3), shape (n, 3).

        Equal bit for bit to ``n`` successive :meth:`sample` calls, and leaves the generator, the
        step count and the held draw where they would leave them: the ``m`` draws of the range
        are one ``rng.uniform(lo, hi, (m, 3))`` call (the same stream as ``m`` calls of
        ``uniform(lo, hi, 3)``), and ``theta_r * per * rand`` is the same elementwise product.
        """
        r = np.array(theta_r, dtype=np.float64)
        if r.ndim != 2 or r.shape[1] != 3 or not np.all(np.isfinite(r)):
            raise ValueError(f'theta_r must be a finite array of shape (n, 3), got {r.shape}')
        n = r.shape[0]
        k = self._k + np.arange(n)
        starts = k % self._n_hold == 0
        m = int(np.count_nonzero(starts))
        rand = np.concatenate([self._held[None, :], self._rng.uniform(self._lo, self._hi, (m, 3))])
        held = rand[np.cumsum(starts)]
        if n:
            self._held = held[-1].copy()
        self._k += n
        return r * self._per * held
