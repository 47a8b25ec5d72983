"""Offline closed-loop simulator: the paper's studies as data, one episode, a population batch.

One closed-loop step ``k`` (``t_k = k h``) follows ``docs/design.md`` exactly:

1. plant state ``theta_k, thetadot_k`` (after ``k`` RK4 steps);
2. reference ``r_k = Reference.at_step(k, h)`` (eqs. 43-45);
3. output disturbance ``y'_k = theta_k + od_k``, ``od_k = OutputDisturbance.sample(k)`` (eq. 49);
4. sensor noise ``y_k = y'_k + r_k * per * rand_k``, ``rand_k = rng.uniform(-1, 1, 3)`` (eq. 50);
5. controller ``u_k = clip(FostController.step(r_k, y_k).u, +-effort_limit)`` (eq. 41);
6. input disturbance ``c_k = u_k + d(t_k)``, ``d = InputDisturbance.at_step(k, h)`` (eq. 48);
7. plant ``tau_k = clip(c_k, +-effort_limit)``, RK4 over ``[t_k, t_k+1]`` with ``tau_k`` held.

Metrics (eqs. 46-47): ``IAE_i = h sum_k |r_ik - theta_ik|`` on the *true* position,
``IACCO_i = h sum_k |tau_ik - tau_i,k-1|`` on the applied torque (``tau_-1 = 0``),
``OBF = 0.999 IAE + 0.001 IACCO``, ``k = 0 .. N-1``.

Two engines compute the same episode:

* ``'classes'``: the step-by-step loop over exactly the objects the ROS nodes use
  (:class:`~arm_sim.dynamics.Plant`, :class:`~.controllers.FostController`, the
  :mod:`arm_sim.signals` classes). It is the reference the node graph must equal.
* ``'kernel'``: one fused ``@njit(cache=True, nogil=True)`` loop over ``k`` that calls
  :func:`arm_sim._jit.rk4_step` and :func:`~._jit.controller_step` on preallocated arrays (no
  allocation per step). The exogenous signals (reference, output disturbance, noise, input
  disturbance) are precomputed per case with the same signal classes (vectorised methods that
  are bit-equal to the per-step ones; the noise draws are the generator's stream
  ``default_rng(seed).uniform(-1, 1, (N, 3))``, which equals ``N`` successive
  ``uniform(-1, 1, 3)`` calls of :class:`~arm_sim.signals.SensorNoise`). Kernel and classes
  agree to rounding (the tests hold them to 1e-12 rad).

:func:`simulate_batch` runs the kernel for a population of gain sets without logging
(single-threaded ``nogil`` kernel; ``n_threads > 1`` splits the population over threads), and
:func:`make_objective` wraps it as the picklable batched objective the cuckoo search calls.

Divergence (a non-finite state or some ``|thetadot_i| > max_velocity`` after a step) ends an
episode: :func:`simulate` raises :class:`~arm_sim.dynamics.PlantDivergedError`, the batch
marks the candidate ``diverged`` with infinite IAE, IACCO and OBF.

Units: s, rad, rad/s, N·m, kg.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from functools import lru_cache
from numbers import Integral, Real
from typing import Any

import numpy as np
from arm_sim._jit import rk4_step
from arm_sim.dynamics import ArmParams, Plant, PlantConfig, PlantDivergedError
from arm_sim.signals import (
    InputDisturbance,
    OutputDisturbance,
    Reference,
    ReferenceConfig,
    SensorNoise,
)
from fost_controller.core._jit import N_OUT, controller_step, njit, set_loop_gains
from fost_controller.core.controllers import (
    GAIN_MAX,
    ControllerConfig,
    ControllerType,
    FostController,
    JointGains,
    pack,
)
from fost_controller.core.gains import DEFAULT_GAINS, GAIN_FIELDS
from fost_controller.core.metrics import W1, W2, Metrics, compute_metrics
from numpy.typing import ArrayLike, NDArray

__all__ = [
    'DEFAULT_GAINS',
    'ENGINES',
    'GAIN_FIELDS',
    'INITIAL_STATES',
    'INPUT_DISTURBANCE_AMPLITUDES',
    'MASS_M3_VALUES',
    'NOISE_PER_VALUES',
    'OUTPUT_DISTURBANCE_AMPLITUDES',
    'STUDIES',
    'STUDY_MAGNITUDES',
    'STUDY_UNITS',
    'BatchObjective',
    'BatchResult',
    'EpisodeResult',
    'SimulationConfig',
    'StudyCase',
    'gains_from_vector',
    'gains_to_vector',
    'make_objective',
    'parameter_names',
    'precompute_signals',
    'simulate',
    'simulate_batch',
    'study_cases',
]

# ---------------------------------------------------------------------------------------------
# Studies (Section 7) as data
# ---------------------------------------------------------------------------------------------

#: The studies of the paper, in the order of its Section 7.
STUDIES = ('tracking', 'input_disturbance', 'output_disturbance', 'noise', 'mass')

#: Meaning / unit of :attr:`StudyCase.magnitude` per study.
STUDY_UNITS = {
    'tracking': 'none (always 0)',
    'input_disturbance': 'A (N·m), eq. 48',
    'output_disturbance': 'pulse amplitude A (rad), eq. 49',
    'noise': 'per (fraction of the reference), eq. 50',
    'mass': 'm3 (kg)',
}

_POS = tuple(round(0.5 * i, 1) for i in range(1, 11))
#: Input-disturbance amplitudes (N·m): +0.5 ... +5, then -0.5 ... -5 (20 cases).
INPUT_DISTURBANCE_AMPLITUDES: tuple[float, ...] = _POS + tuple(-a for a in _POS)
#: Output-disturbance pulse amplitudes (rad): 0.05 ... 0.50 step 0.05 (10 cases).
OUTPUT_DISTURBANCE_AMPLITUDES: tuple[float, ...] = tuple(round(0.05 * i, 2) for i in range(1, 11))
#: Sensor-noise levels ``per``: 0.001 ... 0.010 step 0.001 (10 cases).
NOISE_PER_VALUES: tuple[float, ...] = tuple(round(0.001 * i, 3) for i in range(1, 11))
#: Link-3 tip masses (kg) of the uncertainty study: 0.105 ... 0.125 step 0.005 (5 cases).
MASS_M3_VALUES: tuple[float, ...] = tuple(round(0.1 + 0.005 * i, 3) for i in range(1, 6))

#: The sweep of each study (tracking: the single nominal case).
STUDY_MAGNITUDES: dict[str, tuple[float, ...]] = {
    'tracking': (0.0,),
    'input_disturbance': INPUT_DISTURBANCE_AMPLITUDES,
    'output_disturbance': OUTPUT_DISTURBANCE_AMPLITUDES,
    'noise': NOISE_PER_VALUES,
    'mass': MASS_M3_VALUES,
}

_ID_DECIMALS = {'input_disturbance': 2, 'output_disturbance': 2, 'noise': 3, 'mass': 3}
_ID_PREFIX = {
    'input_disturbance': 'A',
    'output_disturbance': 'A',
    'noise': 'per',
    'mass': 'm3_',
}


def _real(name: str, value: object, valid: str, ok: Any) -> float:
    """``float(value)`` if it is a finite real satisfying ``ok``, else ValueError naming it."""
    if isinstance(value, bool) or not isinstance(value, Real):
        raise ValueError(f'{name} = {value!r} is not a real number; valid range: {valid}')
    v = float(value)
    if not (math.isfinite(v) and ok(v)):
        raise ValueError(f'{name} = {value!r} is out of range; valid range: {valid}')
    return v


def _fmt_id_number(x: float, decimals: int) -> str:
    """Fixed-decimal text of ``x`` if it round-trips, else ``repr``; '.' kept, sign as p/m."""
    text = f'{abs(x):.{decimals}f}'
    if float(text) != abs(x):
        text = repr(abs(x))
    return ('m' if x < 0 else 'p') + text if decimals == 2 and x != 0 else text


@dataclass(frozen=True)
class StudyCase:
    """One case of one study: what is disturbed, by how much, and the run's length.

    Parameters
    ----------
    study : str
        One of :data:`STUDIES`.
    magnitude : float
        Meaning per study (see :data:`STUDY_UNITS`): ``'tracking'`` 0 (required);
        ``'input_disturbance'`` the amplitude ``A`` (N·m, finite, either sign) of eq. 48;
        ``'output_disturbance'`` the pulse amplitude ``A`` (rad, finite) of eq. 49;
        ``'noise'`` the level ``per`` (finite >= 0) of eq. 50; ``'mass'`` the link-3 tip mass
        ``m3`` (kg, finite > 0).
    seed : int
        Seed (>= 0) of the sensor-noise generator. The noise draws happen in every study (with
        ``per = 0`` outside the noise study), so the stream is the same in every case.
    duration : float
        Run length (s), finite > 0, an integer multiple of ``h`` (paper: 10 s, one reference
        period).
    h : float
        Step (s) of the plant, the controller and the signals, finite > 0 (paper: 1 ms).

    Raises
    ------
    ValueError
        Naming the field, the value and the valid range.

    """

    study: str
    magnitude: float = 0.0
    seed: int = 0
    duration: float = 10.0
    h: float = 1e-3

    def __post_init__(self) -> None:
        if self.study not in STUDIES:
            raise ValueError(f'study = {self.study!r} is not one of {STUDIES}')
        checks = {
            'tracking': ('0 (the tracking study has no magnitude)', lambda v: v == 0.0),
            'input_disturbance': ('finite real (N·m)', lambda v: True),
            'output_disturbance': ('finite real (rad)', lambda v: True),
            'noise': ('finite >= 0 (per)', lambda v: v >= 0.0),
            'mass': ('finite > 0 (m3, kg)', lambda v: v > 0.0),
        }
        valid, ok = checks[self.study]
        mag = _real(f'magnitude (study {self.study!r})', self.magnitude, valid, ok)
        object.__setattr__(self, 'magnitude', mag + 0.0)  # -0.0 -> 0.0
        s = self.seed
        if isinstance(s, bool) or not isinstance(s, Integral) or s < 0:
            raise ValueError(f'seed = {s!r} is out of range; valid range: integer >= 0')
        object.__setattr__(self, 'seed', int(s))
        h = _real('h', self.h, 'finite > 0 (s)', lambda v: v > 0.0)
        dur = _real('duration', self.duration, 'finite > 0 (s)', lambda v: v > 0.0)
        n = round(dur / h)
        if n < 1 or abs(n * h - dur) > 1e-9 * max(1.0, dur):
            raise ValueError(
                f'duration = {self.duration!r} is out of range; valid range: a positive integer '
                f'multiple of h = {h!r} s'
            )
        object.__setattr__(self, 'h', h)
        object.__setattr__(self, 'duration', dur)

    @property
    def n_steps(self) -> int:
        """Number of steps ``N = duration / h`` (samples ``k = 0 .. N-1``)."""
        return int(round(self.duration / self.h))

    @property
    def case_id(self) -> str:
        """File-name-safe identifier, e.g. ``'input_disturbance_Am0.50'``, ``'mass_m3_0.105'``.

        The seed, duration and step are appended only when they differ from the defaults
        (``_s<seed>``, ``_T<duration>``, ``_h<h>``).
        """
        if self.study == 'tracking':
            text = 'tracking'
        else:
            dec = _ID_DECIMALS[self.study]
            text = f'{self.study}_{_ID_PREFIX[self.study]}{_fmt_id_number(self.magnitude, dec)}'
        if self.seed != 0:
            text += f'_s{self.seed}'
        if self.duration != 10.0:
            text += f'_T{self.duration:g}'
        if self.h != 1e-3:
            text += f'_h{self.h:g}'
        return text

    def input_disturbance(self) -> InputDisturbance:
        """Eq. 48 generator: amplitude ``magnitude`` in the input study, else 0 (identity)."""
        a = self.magnitude if self.study == 'input_disturbance' else 0.0
        return InputDisturbance(a)

    def output_disturbance(self) -> OutputDisturbance:
        """Eq. 49 generator: amplitude ``magnitude`` in the output study, else 0 (identity)."""
        a = self.magnitude if self.study == 'output_disturbance' else 0.0
        return OutputDisturbance(a, h=self.h)

    def sensor_noise(self) -> SensorNoise:
        """Eq. 50 generator: ``per = magnitude`` in the noise study, else 0; seeded ``seed``."""
        per = self.magnitude if self.study == 'noise' else 0.0
        return SensorNoise(per, self.seed)

    def arm_params(self, nominal: ArmParams | None = None) -> ArmParams:
        """Return the plant of this case: ``nominal`` (paper values), ``m3`` replaced in 'mass'."""
        p = ArmParams() if nominal is None else nominal
        if not isinstance(p, ArmParams):
            raise ValueError(f'nominal = {nominal!r} must be an ArmParams instance')
        return p.with_m3(self.magnitude) if self.study == 'mass' else p


def study_cases(
    study: str, *, seed: int = 0, duration: float = 10.0, h: float = 1e-3
) -> list[StudyCase]:
    """Return the paper's sweep of ``study`` as :class:`StudyCase` objects (1/20/10/10/5)."""
    if study not in STUDIES:
        raise ValueError(f'study = {study!r} is not one of {STUDIES}')
    return [StudyCase(study, m, seed, duration, h) for m in STUDY_MAGNITUDES[study]]


# ---------------------------------------------------------------------------------------------
# Configuration and results
# ---------------------------------------------------------------------------------------------

#: Initial-state options of :class:`SimulationConfig`.
INITIAL_STATES = ('reference', 'zero')
#: Engines of :func:`simulate`.
ENGINES = ('kernel', 'classes')
#: The six per-joint gain fields, in the order of the flat vectors and (P, 3, 6) arrays.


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
            v = _real(name, getattr(self, name), 'finite > 0', lambda x: x > 0.0)
            object.__setattr__(self, name, v)
        if self.initial_state not in INITIAL_STATES:
            raise ValueError(
                f'initial_state = {self.initial_state!r} is not one of {INITIAL_STATES}'
            )

    def with_controller_type(self, controller_type: ControllerType | str) -> SimulationConfig:
        """Copy with the controller type replaced (the rest of the controller config kept)."""
        ctrl = dataclasses.replace(self.controller, controller_type=controller_type)
        return dataclasses.replace(self, controller=ctrl)


@dataclass(frozen=True)
class EpisodeResult:
    """Logs and metrics of one episode (:func:`simulate`).

    Every log has shape (N, 3) (``t``: (N,)), sample ``k`` at row ``k``; ``None`` when the
    episode ran with ``record=False``.

    Attributes
    ----------
    case : StudyCase
    config : SimulationConfig
        With the effective controller type.
    gains : tuple of 3 JointGains
    engine : str
    metrics : Metrics
        ``compute_metrics(r, theta, tau, h)`` (IAE on the true position, IACCO on the applied
        torque).
    t : (N,) time ``k h`` (s).
    r, theta, thetadot, y : reference, true position, true velocity, measured position
        (rad, rad/s) at step ``k`` (before the step's RK4).
    u : controller command after its clip (N·m, step 5).
    tau : applied torque (N·m, step 7).
    e, de, E, DE, U, alpha, integral : controller internals (see ``controllers.STEP_FIELDS``).

    """

    case: StudyCase
    config: SimulationConfig
    gains: tuple[JointGains, ...]
    engine: str
    metrics: Metrics
    t: NDArray[np.float64] | None = None
    r: NDArray[np.float64] | None = None
    theta: NDArray[np.float64] | None = None
    thetadot: NDArray[np.float64] | None = None
    y: NDArray[np.float64] | None = None
    u: NDArray[np.float64] | None = None
    tau: NDArray[np.float64] | None = None
    e: NDArray[np.float64] | None = None
    de: NDArray[np.float64] | None = None
    E: NDArray[np.float64] | None = None
    DE: NDArray[np.float64] | None = None
    U: NDArray[np.float64] | None = None
    alpha: NDArray[np.float64] | None = None
    integral: NDArray[np.float64] | None = None

    #: Names of the logged (N, 3) signals.
    SIGNALS = (
        'r',
        'theta',
        'thetadot',
        'y',
        'u',
        'tau',
        'e',
        'de',
        'E',
        'DE',
        'U',
        'alpha',
        'integral',
    )

    @property
    def obf(self) -> float:
        """``metrics.obf`` as a float."""
        return float(self.metrics.obf)

    def logs(self) -> dict[str, NDArray[np.float64]]:
        """``{'t': ..., name: array}`` of every recorded signal (empty without recording)."""
        if self.t is None:
            return {}
        out = {'t': self.t}
        out.update({name: getattr(self, name) for name in self.SIGNALS})
        return out


@dataclass(frozen=True)
class BatchResult:
    """Metrics of a population of episodes (:func:`simulate_batch`).

    Attributes
    ----------
    iae, iacco : ndarray (P, 3)
        Per-link IAE (rad·s) and IACCO (N·m·s); ``inf`` for diverged candidates.
    obf : ndarray (P,)
        ``0.999 IAE + 0.001 IACCO`` (totals over the links); ``inf`` if diverged.
    diverged : ndarray (P,) bool
    steps : ndarray (P,) int64
        Completed steps (``N`` unless diverged; then the step whose RK4 diverged).

    """

    controller_type: ControllerType
    case: StudyCase
    iae: NDArray[np.float64]
    iacco: NDArray[np.float64]
    obf: NDArray[np.float64]
    diverged: NDArray[np.bool_]
    steps: NDArray[np.int64]


# ---------------------------------------------------------------------------------------------
# Gains helpers
# ---------------------------------------------------------------------------------------------


def parameter_names() -> tuple[str, ...]:
    """Names of the 18 flat-vector entries: ``kp1, kd1, kupd1, kupi1, mu1, lam1, kp2, ...``."""
    return tuple(f'{f}{j + 1}' for j in range(3) for f in GAIN_FIELDS)


def gains_to_vector(gains: Sequence[JointGains]) -> NDArray[np.float64]:
    """Flat (18,) vector ``[kp1, kd1, kupd1, kupi1, mu1, lam1, kp2, ...]`` of 3 JointGains."""
    g = _check_gains3(gains)
    return np.array([v for jg in g for v in jg.as_tuple()], dtype=np.float64)


def gains_from_vector(x: ArrayLike) -> tuple[JointGains, JointGains, JointGains]:
    """Inverse of :func:`gains_to_vector` (validated by :class:`JointGains`)."""
    a = np.asarray(x, dtype=np.float64)
    if a.shape != (18,):
        raise ValueError(f'x must have shape (18,), got {a.shape}')
    j1, j2, j3 = (JointGains.from_sequence(a[6 * j : 6 * j + 6].tolist()) for j in range(3))
    return j1, j2, j3


def _check_gains3(gains: Sequence[JointGains]) -> tuple[JointGains, ...]:
    if isinstance(gains, JointGains):
        raise ValueError('gains must be a sequence of 3 JointGains, got a single JointGains')
    try:
        g = tuple(gains)
    except TypeError:
        raise ValueError(
            f'gains must be a sequence of 3 JointGains, got {type(gains).__name__}'
        ) from None
    if len(g) != 3:
        raise ValueError(f'gains must hold 3 JointGains (one per joint), got {len(g)}')
    for j, jg in enumerate(g):
        if not isinstance(jg, JointGains):
            raise ValueError(f'gains[{j}] must be a JointGains, got {type(jg).__name__}')
    return g


def _check_gain_array(gains: ArrayLike) -> NDArray[np.float64]:
    """(P, 3, 6) float64 copy of ``gains``; ValueError naming candidate, joint and field."""
    try:
        g = np.array(gains, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError('gains must be a numeric array of shape (P, 3, 6)') from None
    if g.ndim != 3 or g.shape[1:] != (3, 6) or g.shape[0] < 1:
        raise ValueError(f'gains must have shape (P, 3, 6) with P >= 1, got {g.shape}')
    hi = np.array([GAIN_MAX] * 4 + [1.0, 1.0])
    bad = ~(np.isfinite(g) & (g >= 0.0) & (g <= hi))
    if bad.any():
        p, j, f = (int(v) for v in np.argwhere(bad)[0])
        raise ValueError(
            f'candidate {p}, joint {j + 1}: {GAIN_FIELDS[f]} = {g[p, j, f]!r} is out of range; '
            f'valid range: [0, {hi[f]:g}]'
        )
    return np.ascontiguousarray(g)


# ---------------------------------------------------------------------------------------------
# Precomputed exogenous signals
# ---------------------------------------------------------------------------------------------


@lru_cache(maxsize=64)
def _signals_cached(
    case: StudyCase, reference: ReferenceConfig
) -> tuple[NDArray[np.float64], ...]:
    n, h = case.n_steps, case.h
    k = np.arange(n)
    r = np.ascontiguousarray(Reference(reference).at_step(k, h), dtype=np.float64)
    od1 = case.output_disturbance().trajectory(n)  # bit-equal to sample(k), same on all joints
    od = np.ascontiguousarray(np.repeat(od1[:, None], 3, axis=1))
    noise_cfg = case.sensor_noise().config
    # SensorNoise.sample draws rng.uniform(-1, 1, 3) once per step: the same stream as one
    # (N, 3) draw, and r * per * u is the same elementwise arithmetic.
    draws = np.random.default_rng(noise_cfg.seed).uniform(-1.0, 1.0, (n, 3))
    nz = np.ascontiguousarray(r * float(noise_cfg.per) * draws)
    d = np.ascontiguousarray(case.input_disturbance().at_step(k, h), dtype=np.float64)
    for a in (r, od, nz, d):
        a.setflags(write=False)
    return r, od, nz, d


def precompute_signals(
    case: StudyCase, reference: ReferenceConfig | None = None
) -> dict[str, NDArray[np.float64]]:
    """Per-step exogenous signals of ``case`` (read-only, cached), each (N, 3).

    Keys: ``'r'`` reference (rad), ``'od'`` output disturbance (rad), ``'noise'`` the additive
    sensor noise ``r per rand`` (rad) and ``'d'`` the input disturbance (N·m).
    """
    if not isinstance(case, StudyCase):
        raise ValueError(f'case must be a StudyCase, got {type(case).__name__}')
    ref = ReferenceConfig() if reference is None else reference
    r, od, nz, d = _signals_cached(case, ref)
    return {'r': r, 'od': od, 'noise': nz, 'd': d}


# ---------------------------------------------------------------------------------------------
# Fused numba kernels
# ---------------------------------------------------------------------------------------------

# Rows of the (12, N, 3) log array of the kernel.
_LOG_THETA, _LOG_THETADOT, _LOG_Y, _LOG_U, _LOG_TAU = 0, 1, 2, 3, 4
_LOG_CTRL0 = 5  # rows 5..11: e, de, E, DE, U, alpha, integral (= controller out rows 0..6)
_N_LOG = 12


@njit(cache=True, nogil=True)
def _episode_kernel(
    i0: int,
    R: np.ndarray,
    OD: np.ndarray,
    NZ: np.ndarray,
    D: np.ndarray,
    h: float,
    limit: float,
    vmax: float,
    prm: np.ndarray,
    kind: int,
    gains: np.ndarray,
    wd: np.ndarray,
    wi: np.ndarray,
    hd: np.ndarray,
    hi: np.ndarray,
    ebuf: np.ndarray,
    ubuf: np.ndarray,
    pos: np.ndarray,
    work: np.ndarray,
    fz_uin: np.ndarray,
    fz_cin: np.ndarray,
    fz_kin: np.ndarray,
    fz_grd: np.ndarray,
    fz_mf: np.ndarray,
    fz_rul: np.ndarray,
    fz_mid: np.ndarray,
    out: np.ndarray,
    x: np.ndarray,
    xn: np.ndarray,
    tau: np.ndarray,
    acc: np.ndarray,
    record: bool,
    log: np.ndarray,
) -> int:
    """Run one episode of the arm driven by controller loops ``i0 .. i0+2``; return steps done.

    ``x`` (6,) holds the initial state on entry and the last valid state on exit; ``xn`` (6,)
    and ``tau`` (3,) are scratch. ``acc`` (9,) receives the raw sums ``sum |r - theta|``
    [0:3], ``sum |tau_k - tau_k-1|`` [3:6] and the last applied torque [6:9] (must be zero on
    entry: ``tau_-1 = 0``). With ``record`` the signals of step ``k`` go to ``log[:, k, :]``
    (rows theta, thetadot, y, u, tau, e, de, E, DE, U, alpha, integral). Returns ``N`` or, on
    divergence after step ``k``'s RK4, ``k`` (``xn`` then holds the diverged state).
    Allocates nothing.
    """
    n = R.shape[0]
    for k in range(n):
        for j in range(3):
            th = x[j]
            r = R[k, j]
            yp = th + OD[k, j]  # step 3
            y = yp + NZ[k, j]  # step 4
            u = controller_step(  # step 5
                i0 + j,
                r,
                y,
                kind,
                gains,
                wd,
                wi,
                hd,
                hi,
                ebuf,
                ubuf,
                pos,
                work,
                fz_uin,
                fz_cin,
                fz_kin,
                fz_grd,
                fz_mf,
                fz_rul,
                fz_mid,
                out,
            )
            if u < -limit:
                u = -limit
            elif u > limit:
                u = limit
            c = u + D[k, j]  # step 6
            ta = c
            if ta < -limit:
                ta = -limit
            elif ta > limit:
                ta = limit
            tau[j] = ta
            acc[j] += abs(r - th)
            acc[3 + j] += abs(ta - acc[6 + j])
            acc[6 + j] = ta
            if record:
                log[0, k, j] = th
                log[1, k, j] = x[3 + j]
                log[2, k, j] = y
                log[3, k, j] = u
                log[4, k, j] = ta
                for m in range(7):
                    log[5 + m, k, j] = out[m, i0 + j]
        rk4_step(x, tau, h, prm, xn)  # step 7
        ok = True
        for m in range(6):
            if not math.isfinite(xn[m]):
                ok = False
        for m in range(3, 6):
            if not abs(xn[m]) <= vmax:
                ok = False
        if not ok:
            return k
        for m in range(6):
            x[m] = xn[m]
    return n


@njit(cache=True, nogil=True)
def _batch_kernel(
    p0: int,
    p1: int,
    G: np.ndarray,
    X0: np.ndarray,
    ctrl_h: float,
    R: np.ndarray,
    OD: np.ndarray,
    NZ: np.ndarray,
    D: np.ndarray,
    h: float,
    limit: float,
    vmax: float,
    prm: np.ndarray,
    kind: int,
    gains: np.ndarray,
    wd: np.ndarray,
    wi: np.ndarray,
    hd: np.ndarray,
    hi: np.ndarray,
    ebuf: np.ndarray,
    ubuf: np.ndarray,
    pos: np.ndarray,
    work: np.ndarray,
    fz_uin: np.ndarray,
    fz_cin: np.ndarray,
    fz_kin: np.ndarray,
    fz_grd: np.ndarray,
    fz_mf: np.ndarray,
    fz_rul: np.ndarray,
    fz_mid: np.ndarray,
    out: np.ndarray,
    XS: np.ndarray,
    XN: np.ndarray,
    TAU: np.ndarray,
    ACC: np.ndarray,
    log: np.ndarray,
    steps: np.ndarray,
) -> None:
    """Episodes of candidates ``p0 .. p1-1`` (loops ``3p .. 3p+2``), no logging.

    ``G`` (P, 3, 6) gains; their loops are (re)initialised with :func:`set_loop_gains` (the
    same call :class:`FostController` makes) on zero history. Per-candidate rows of ``XS``,
    ``XN`` (P, 6), ``TAU`` (P, 3), ``ACC`` (P, 9) are scratch/outputs; ``steps[p]`` receives
    the completed step count. Candidates touch disjoint rows, so threads may split ``p``.
    """
    for p in range(p0, p1):
        for j in range(3):
            i = 3 * p + j
            set_loop_gains(
                i,
                kind,
                ctrl_h,
                G[p, j, 0],
                G[p, j, 1],
                G[p, j, 2],
                G[p, j, 3],
                G[p, j, 4],
                G[p, j, 5],
                gains,
                wd,
                wi,
                hd,
                hi,
            )
            for m in range(ebuf.shape[1]):
                ebuf[i, m] = 0.0
                ubuf[i, m] = 0.0
            pos[i] = 0
        for m in range(6):
            XS[p, m] = X0[m]
        for m in range(9):
            ACC[p, m] = 0.0
        steps[p] = _episode_kernel(
            3 * p,
            R,
            OD,
            NZ,
            D,
            h,
            limit,
            vmax,
            prm,
            kind,
            gains,
            wd,
            wi,
            hd,
            hi,
            ebuf,
            ubuf,
            pos,
            work,
            fz_uin,
            fz_cin,
            fz_kin,
            fz_grd,
            fz_mf,
            fz_rul,
            fz_mid,
            out,
            XS[p],
            XN[p],
            TAU[p],
            ACC[p],
            False,
            log,
        )


# ---------------------------------------------------------------------------------------------
# Episode
# ---------------------------------------------------------------------------------------------


def _resolve(
    case: StudyCase, config: SimulationConfig | None, controller_type: ControllerType | str | None
) -> SimulationConfig:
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


def _initial_state(cfg: SimulationConfig, case: StudyCase) -> NDArray[np.float64]:
    x0 = np.zeros(6)
    if cfg.initial_state == 'reference':
        x0[:3] = Reference(cfg.reference).at_step(0, case.h)
    return x0


def _metrics_from_sums(iae_sum: NDArray, iacco_sum: NDArray, h: float) -> Metrics:
    """Metrics from raw sums (same operations and order as :func:`compute_metrics`)."""
    iae = h * iae_sum
    iacco = h * iacco_sum
    iae_total = iae.sum(axis=-1)
    iacco_total = iacco.sum(axis=-1)
    return Metrics(
        iae=iae,
        iacco=iacco,
        obf_per_link=W1 * iae + W2 * iacco,
        iae_total=np.asarray(iae_total),
        iacco_total=np.asarray(iacco_total),
        obf=np.asarray(W1 * iae_total + W2 * iacco_total),
    )


def _divergence_message(
    case: StudyCase, k: int, xn: NDArray, x: NDArray, tau: NDArray, vmax: float
) -> str:
    t_new = (k + 1) * case.h
    return (
        f'plant diverged at t = {t_new:.6g} s (step {k + 1}) in case {case.case_id}: '
        f'q = {xn[:3].tolist()} rad, qd = {xn[3:].tolist()} rad/s (limit |qd| <= {vmax:g} '
        f'rad/s); previous state {x.tolist()} at t = {k * case.h:.6g} s, applied torque '
        f'{tau.tolist()} N·m'
    )


def simulate(
    gains: Sequence[JointGains],
    case: StudyCase,
    config: SimulationConfig | None = None,
    *,
    engine: str = 'kernel',
    record: bool = True,
    controller_type: ControllerType | str | None = None,
) -> EpisodeResult:
    """Run one closed-loop episode of ``case`` with one gain set per joint.

    Parameters
    ----------
    gains : sequence of 3 JointGains
        Joint 1, 2, 3 gains.
    case : StudyCase
        Study, magnitude, seed, duration and step.
    config : SimulationConfig, optional
        Default ``SimulationConfig()`` (FOSTFPID, paper plant, start on the reference).
    engine : {'kernel', 'classes'}
        Fused numba loop, or the step-by-step loop over the node classes (reference).
    record : bool
        Keep the logs (always on for ``'classes'``, which computes its metrics from them).
        Without recording the kernel's metrics come from its in-loop sums.
    controller_type : ControllerType or str, optional
        Overrides ``config.controller.controller_type``.

    Returns
    -------
    EpisodeResult

    Raises
    ------
    PlantDivergedError
        The state became non-finite or some ``|thetadot_i| > config.max_velocity``.
    ValueError
        Bad arguments (named), or a controller sample time different from ``case.h``.

    """
    if engine not in ENGINES:
        raise ValueError(f'engine = {engine!r} is not one of {ENGINES}')
    g = _check_gains3(gains)
    cfg = _resolve(case, config, controller_type)
    if engine == 'classes':
        return _simulate_classes(g, case, cfg)
    return _simulate_kernel(g, case, cfg, bool(record))


def _simulate_classes(
    g: tuple[JointGains, ...], case: StudyCase, cfg: SimulationConfig
) -> EpisodeResult:
    n, h, lim = case.n_steps, case.h, cfg.effort_limit
    x0 = _initial_state(cfg, case)
    plant = Plant(PlantConfig(case.arm_params(cfg.arm), h, lim, cfg.max_velocity), x0[:3], x0[3:])
    ctrl = FostController(cfg.controller, g)
    ref = Reference(cfg.reference)
    od = case.output_disturbance()
    noise = case.sensor_noise()
    ind = case.input_disturbance()
    logs = {name: np.empty((n, 3)) for name in EpisodeResult.SIGNALS}
    ctrl_rows = ('e', 'de', 'E', 'DE', 'U', 'alpha', 'integral')
    for k in range(n):
        theta = plant.q  # 1
        thetadot = plant.qd
        r = ref.at_step(k, h)  # 2
        yp = theta + od.sample(k)  # 3
        y = yp + noise.sample(r)  # 4
        res = ctrl.step(r, y)  # 5
        u = np.clip(res.u, -lim, lim)
        c = u + ind.at_step(k, h)  # 6
        tau = plant.step(c)  # 7 (saturates, integrates; raises PlantDivergedError)
        logs['r'][k] = r
        logs['theta'][k] = theta
        logs['thetadot'][k] = thetadot
        logs['y'][k] = y
        logs['u'][k] = u
        logs['tau'][k] = tau
        for m, name in enumerate(ctrl_rows):
            logs[name][k] = res.array[m]
    metrics = compute_metrics(logs['r'], logs['theta'], logs['tau'], h)
    return EpisodeResult(case, cfg, g, 'classes', metrics, t=np.arange(n) * h, **logs)


def _simulate_kernel(
    g: tuple[JointGains, ...], case: StudyCase, cfg: SimulationConfig, record: bool
) -> EpisodeResult:
    n, h = case.n_steps, case.h
    R, OD, NZ, D = _signals_cached(case, cfg.reference)
    ctrl = FostController(cfg.controller, g)
    pk = pack(ctrl)
    out = np.zeros((N_OUT, 3))
    x = _initial_state(cfg, case)
    xn = np.zeros(6)
    tau = np.zeros(3)
    acc = np.zeros(9)
    log = np.empty((_N_LOG, n, 3)) if record else np.empty((_N_LOG, 1, 3))
    prm = case.arm_params(cfg.arm).as_array()
    done = _episode_kernel(
        0,
        R,
        OD,
        NZ,
        D,
        h,
        cfg.effort_limit,
        cfg.max_velocity,
        prm,
        *pk,
        out,
        x,
        xn,
        tau,
        acc,
        record,
        log,
    )
    if done < n:
        raise PlantDivergedError(_divergence_message(case, done, xn, x, tau, cfg.max_velocity))
    if not record:
        metrics = _metrics_from_sums(acc[0:3].copy(), acc[3:6].copy(), h)
        return EpisodeResult(case, cfg, g, 'kernel', metrics)
    logs = {
        'r': np.array(R),
        'theta': log[_LOG_THETA],
        'thetadot': log[_LOG_THETADOT],
        'y': log[_LOG_Y],
        'u': log[_LOG_U],
        'tau': log[_LOG_TAU],
    }
    for m, name in enumerate(('e', 'de', 'E', 'DE', 'U', 'alpha', 'integral')):
        logs[name] = log[_LOG_CTRL0 + m]
    metrics = compute_metrics(logs['r'], logs['theta'], logs['tau'], h)
    return EpisodeResult(case, cfg, g, 'kernel', metrics, t=np.arange(n) * h, **logs)


# ---------------------------------------------------------------------------------------------
# Batch
# ---------------------------------------------------------------------------------------------


@lru_cache(maxsize=16)
def _fuzzy_template(controller: ControllerConfig) -> tuple[Any, ...]:
    """Return the fuzzy tables ``fz_*`` of ``controller`` (from a packed 1-loop controller)."""
    pk = pack(FostController(controller, [JointGains(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)]))
    return tuple(pk[10:])


def simulate_batch(
    controller_type: ControllerType | str,
    gains: ArrayLike,
    case: StudyCase,
    config: SimulationConfig | None = None,
    *,
    n_threads: int = 1,
) -> BatchResult:
    """Episodes of ``case`` for a population of gain sets, metrics only (fused kernel).

    Parameters
    ----------
    controller_type : ControllerType or str
        Overrides the type in ``config``.
    gains : array_like (P, 3, 6)
        ``[kp, kd, kupd, kupi, mu, lam]`` per candidate and joint (IOSTFPID ignores mu, lam).
    case : StudyCase
        Study case (signals, plant, duration).
    config : SimulationConfig, optional
        Default ``SimulationConfig()``; its controller type is replaced by ``controller_type``.
    n_threads : int
        Threads (>= 1) the population is split over (contiguous blocks); the kernel releases
        the GIL, so threads run in parallel. Results do not depend on ``n_threads``.

    Returns
    -------
    BatchResult
        Per candidate equal to ``simulate(..., engine='kernel').metrics``; diverged candidates
        get ``diverged = True`` and ``inf`` IAE, IACCO and OBF.

    Raises
    ------
    ValueError
        Gains of the wrong shape, or a gain out of range (naming candidate, joint and field).

    """
    cfg = _resolve(case, config, controller_type)
    if isinstance(n_threads, bool) or not isinstance(n_threads, Integral) or n_threads < 1:
        raise ValueError(f'n_threads = {n_threads!r} is out of range; valid range: integer >= 1')
    G = _check_gain_array(gains)
    P = G.shape[0]
    n_loops = 3 * P
    ctrl = cfg.controller
    mem = ctrl.memory
    kind = ctrl.controller_type.kind
    state = (
        np.zeros((n_loops, 6)),  # gains
        np.zeros((n_loops, mem)),  # wd
        np.zeros((n_loops, mem)),  # wi
        np.zeros(n_loops),  # hd
        np.zeros(n_loops),  # hi
        np.zeros((n_loops, mem)),  # ebuf
        np.zeros((n_loops, mem)),  # ubuf
        np.zeros(n_loops, dtype=np.int64),  # pos
        np.zeros((n_loops, 3 * ctrl.layer1.n_terms)),  # work
    )
    fz = _fuzzy_template(ctrl)
    out = np.zeros((N_OUT, n_loops))
    R, OD, NZ, D = _signals_cached(case, cfg.reference)
    x0 = _initial_state(cfg, case)
    XS, XN = np.zeros((P, 6)), np.zeros((P, 6))
    TAU, ACC = np.zeros((P, 3)), np.zeros((P, 9))
    steps = np.zeros(P, dtype=np.int64)
    log = np.empty((_N_LOG, 1, 3))
    prm = case.arm_params(cfg.arm).as_array()
    args = (
        G,
        x0,
        ctrl.h,
        R,
        OD,
        NZ,
        D,
        case.h,
        cfg.effort_limit,
        cfg.max_velocity,
        prm,
        kind,
        *state,
        *fz,
        out,
        XS,
        XN,
        TAU,
        ACC,
        log,
        steps,
    )
    n_thr = min(int(n_threads), P)
    if n_thr == 1:
        _batch_kernel(0, P, *args)
    else:
        edges = np.linspace(0, P, n_thr + 1).round().astype(int)
        with ThreadPoolExecutor(max_workers=n_thr) as pool:
            futures = [
                pool.submit(_batch_kernel, int(a), int(b), *args)
                for a, b in zip(edges[:-1], edges[1:], strict=True)
                if b > a
            ]
            for f in futures:
                f.result()
    diverged = steps < case.n_steps
    m = _metrics_from_sums(ACC[:, 0:3], ACC[:, 3:6], case.h)
    iae = np.where(diverged[:, None], np.inf, m.iae)
    iacco = np.where(diverged[:, None], np.inf, m.iacco)
    obf = np.where(diverged, np.inf, m.obf)
    return BatchResult(cfg.controller.controller_type, case, iae, iacco, obf, diverged, steps)


# ---------------------------------------------------------------------------------------------
# Tuner objective
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class BatchObjective:
    """Picklable batched objective ``X (P, 18) -> OBF (P,)`` for the cuckoo search.

    Row layout: :func:`parameter_names` (``kp1, kd1, kupd1, kupi1, mu1, lam1, kp2, ...``).
    For IOSTFPID ``mu``/``lam`` are ignored (forced to 1). Diverged candidates cost ``inf``.
    """

    controller_type: ControllerType
    case: StudyCase
    config: SimulationConfig
    n_threads: int = 1

    def __call__(self, X: ArrayLike) -> NDArray[np.float64]:
        """OBF of every row of ``X`` (a 1-D ``X`` of 18 values is one candidate)."""
        a = np.array(X, dtype=np.float64)
        if a.ndim == 1:
            a = a[None, :]
        if a.ndim != 2 or a.shape[1] != 18:
            raise ValueError(f'X must have shape (P, 18), got {np.shape(X)}')
        G = a.reshape(a.shape[0], 3, 6)
        if self.controller_type is ControllerType.IOSTFPID:
            G[:, :, 4:6] = 1.0
        res = simulate_batch(
            self.controller_type, G, self.case, self.config, n_threads=self.n_threads
        )
        return res.obf


def make_objective(
    controller_type: ControllerType | str,
    case: StudyCase,
    config: SimulationConfig | None = None,
    *,
    n_threads: int = 1,
) -> BatchObjective:
    """Build the tuner's objective for ``controller_type`` on ``case`` (a BatchObjective)."""
    ctype = ControllerType(controller_type)
    cfg = _resolve(case, config, ctype)
    if isinstance(n_threads, bool) or not isinstance(n_threads, Integral) or n_threads < 1:
        raise ValueError(f'n_threads = {n_threads!r} is out of range; valid range: integer >= 1')
    return BatchObjective(ctype, case, cfg, int(n_threads))


# ---------------------------------------------------------------------------------------------
# Hand-picked default gains
# ---------------------------------------------------------------------------------------------

