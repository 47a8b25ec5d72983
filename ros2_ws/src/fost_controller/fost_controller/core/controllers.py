"""FOSTFPID, FOFPID and IOSTFPID controllers (Section 5, eqs. 21-42).

Per SISO loop (one per joint), with ``e = theta_r - theta_measured`` (rad):

* ``de = D^mu e`` (GL, eq. 20, order ``mu``);
* ``E = sat(kp e)``, ``DE = sat(kd de)`` (saturated to the fuzzy input universe [-1, 1]);
* ``U = FLC_I(E, DE)`` in [-1, 1] (Table 2) and ``alpha = FLC_II(E, DE)`` in [0, 1] (Table 3);
* ``I = I^lam[U]`` (GL of order ``-lam`` on the history of ``U``);
* ``u = alpha (kupd U + kupi I)`` (eq. 41), the unsaturated torque (N·m).

Eq. 41 is garbled in the paper about where ``alpha`` acts on the integral path;
:attr:`ControllerConfig.alpha_integral` chooses: ``'outside'`` (above, as printed) or
``'inside'`` (the default): ``I = I^lam[alpha U]`` and ``u = alpha kupd U + kupi I``, the
reading closest to the paper's tables (``docs/reproduction.md``).

FOFPID is the same law with ``alpha = 1`` (no layer II, eq. 36). IOSTFPID is FOSTFPID with
``mu = lam = 1`` (eq. 42): its orders are **forced** to 1 whatever the :class:`JointGains`
say (the ``mu``/``lam`` fields of its gains are accepted and ignored, so one gain record type
serves all three controllers; :attr:`FostController.orders` shows the effective orders). With
``mu = 1`` the GL derivative is the backward difference and with ``lam = 1`` the integral is
the ``L``-sample rectangular sum ``h sum U``.

Two interchangeable backends: ``'kernel'`` (default; one call of the numba kernel
:func:`~.kernels_controller.controller_step_all` per step on the packed arrays of :func:`pack`) and
``'numpy'`` (the plain reference built from :class:`~.gl.GLOperator` and
:meth:`~.fuzzy.MamdaniLayer.evaluate`, also the naive benchmark baseline).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import Enum
from numbers import Real

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .exact import pow_exact
from .fuzzy import (
    LAYER1_CONFIG,
    LAYER2_CONFIG,
    MamdaniConfig,
    MamdaniLayer,
    make_layer1,
    make_layer2,
)
from .gl import GLOperator, gl_weights, validate_h, validate_memory
from .kernel_layout import (
    FLAG_ALPHA_INSIDE,
    FLAG_GL_BLOCKED,
    GL_BLOCK,
    KIND_FOFPID,
    KIND_FOSTFPID,
    KIND_IOSTFPID,
    N_OUT,
    STATUS_BAD_R,
    STATUS_BAD_Y,
    WORK_TAIL0,
    Packed,
)
from .kernels_controller import controller_step, controller_step_all, reset_loop, set_loop_gains
from .kernels_gl import gl_block_refresh
from .step_result import STEP_FIELDS, StepResult

__all__ = [
    'ALPHA_INTEGRAL',
    'BACKENDS',
    'DEFAULT_ALPHA_INTEGRAL',
    'GL_SCHEMES',
    'GAIN_MAX',
    'STEP_FIELDS',
    'ControllerConfig',
    'ControllerType',
    'FostController',
    'JointGains',
    'Packed',
    'StepResult',
    'controller_step',
    'controller_step_all',
    'pack',
    'reset_loop',
    'set_loop_gains',
]

#: Upper bound of kp, kd, kupd, kupi (inclusive). Far above any useful gain: E and DE saturate
#: at |kp e| = 1, and |u| <= kupd + kupi * h * L is clipped to 200 N·m by the plant anyway.
GAIN_MAX = 1e6

#: Backends of :class:`FostController`.
BACKENDS = ('kernel', 'numpy')

#: Places of ``alpha`` on the integral path (:attr:`ControllerConfig.alpha_integral`).
ALPHA_INTEGRAL = ('outside', 'inside')
#: The default place of ``alpha``: inside the integral, the project's reading
#: (``docs/reproduction.md``); ``'outside'`` is eq. 41 as printed.
DEFAULT_ALPHA_INTEGRAL = 'inside'

#: Evaluation schemes of the GL sums of the kernel backend (:attr:`ControllerConfig.gl_scheme`).
GL_SCHEMES = ('direct', 'blocked')

class ControllerType(str, Enum):  # noqa: UP042 - (str, Enum) by design
    """The three controllers compared in the paper."""

    FOSTFPID = 'fostfpid'
    FOFPID = 'fofpid'
    IOSTFPID = 'iostfpid'

    @property
    def kind(self) -> int:
        """Integer code used by the kernels (``kernel_layout.KIND_*``)."""
        return _KINDS[self]


_KINDS = {
    ControllerType.FOSTFPID: KIND_FOSTFPID,
    ControllerType.FOFPID: KIND_FOFPID,
    ControllerType.IOSTFPID: KIND_IOSTFPID,
}

_GAIN_FIELDS = ('kp', 'kd', 'kupd', 'kupi')
_ORDER_FIELDS = ('mu', 'lam')


@dataclass(frozen=True)
class JointGains:
    """Gains of one loop (dimensionless fuzzy scalings; ``kupd``, ``kupi`` in N·m).

    Parameters
    ----------
    kp, kd : float
        Input gains: ``E = sat(kp e)``, ``DE = sat(kd D^mu e)``; finite, in ``[0, GAIN_MAX]``.
    kupd, kupi : float
        Output gains of layer I (eq. 41); finite, in ``[0, GAIN_MAX]``.
    mu, lam : float
        Orders of the differentiator and integrator, in ``[0, 1]`` (paper: ``0 < mu, lam < 1``
        for the fractional controllers; 1 for IOSTFPID, whose controller forces them to 1).

    """

    kp: float
    kd: float
    kupd: float
    kupi: float
    mu: float
    lam: float

    def __post_init__(self) -> None:
        for name in _GAIN_FIELDS + _ORDER_FIELDS:
            value = getattr(self, name)
            hi = GAIN_MAX if name in _GAIN_FIELDS else 1.0
            if isinstance(value, bool) or not isinstance(value, Real):
                raise ValueError(f'{name} must be a real number in [0, {hi:g}], got {value!r}')
            v = float(value)
            if not (math.isfinite(v) and 0.0 <= v <= hi):
                raise ValueError(f'{name} must be finite and in [0, {hi:g}], got {v!r}')
            object.__setattr__(self, name, v)

    def as_tuple(self) -> tuple[float, float, float, float, float, float]:
        """``(kp, kd, kupd, kupi, mu, lam)``."""
        return (self.kp, self.kd, self.kupd, self.kupi, self.mu, self.lam)

    @classmethod
    def from_sequence(cls, values: Sequence[float]) -> JointGains:
        """Build from ``(kp, kd, kupd, kupi, mu, lam)``."""
        if len(values) != 6:
            raise ValueError(f'expected 6 values (kp, kd, kupd, kupi, mu, lam), got {len(values)}')
        return cls(*(float(v) for v in values))


@dataclass(frozen=True)
class ControllerConfig:
    """Controller structure shared by all loops.

    Parameters
    ----------
    controller_type : ControllerType or str
        ``'fostfpid'``, ``'fofpid'`` or ``'iostfpid'``.
    h : float
        Sample time (s), finite > 0; default 1e-3 (the paper's 1 ms).
    memory : int
        GL memory ``L`` (samples) of both operators; default 100.
    layer1, layer2 : MamdaniConfig
        Fuzzy layers I (output [-1, 1]) and II (output [0, 1]). They must share
        ``universe_in``, ``n_terms`` and ``n_points`` (the kernel stacks their tables).
    alpha_integral : {'outside', 'inside'}
        Where the self-tuning factor acts on the integral path of eq. 41: ``'outside'``
        (eq. 41 as printed) ``u = alpha (kupd U + kupi I^lam[U])``; ``'inside'`` (default,
        the project's reading) ``u = alpha kupd U + kupi I^lam[alpha U]`` (the integrator's
        history holds ``alpha U``, and the ``integral`` output is ``I^lam[alpha U]``). Both
        are the same for FOFPID (alpha = 1).
    gl_scheme : {'direct', 'blocked'}
        How the kernel backend evaluates the two GL sums of eq. 20 (the numpy backend always
        sums directly). ``'direct'`` (default): one sequential sum of the ``L`` terms per step
        (:func:`~.kernels_gl.gl_dot`), ``L`` dependent multiply-adds. ``'blocked'``: the same
        ``L`` products, the newest :data:`~.kernel_layout.GL_BLOCK` summed every step and the
        older ones once per block of that many steps, vectorised
        (:func:`~.kernels_gl.gl_blocked`); equal to the direct sum to rounding (bit-equal for
        ``memory <= GL_BLOCK``), ~10x faster at ``memory = 10_000``.
        Use it for long memories (full memory of an episode).

    """

    controller_type: ControllerType = ControllerType.FOSTFPID
    h: float = 1e-3
    memory: int = 100
    layer1: MamdaniConfig = field(default=LAYER1_CONFIG)
    layer2: MamdaniConfig = field(default=LAYER2_CONFIG)
    alpha_integral: str = DEFAULT_ALPHA_INTEGRAL
    gl_scheme: str = 'direct'

    def __post_init__(self) -> None:
        try:
            ctype = ControllerType(self.controller_type)
        except ValueError:
            raise ValueError(
                f'controller_type must be one of '
                f'{[c.value for c in ControllerType]}, got '
                f'{self.controller_type!r}'
            ) from None
        object.__setattr__(self, 'controller_type', ctype)
        object.__setattr__(self, 'h', validate_h(self.h))
        object.__setattr__(self, 'memory', validate_memory(self.memory))
        for name in ('layer1', 'layer2'):
            if not isinstance(getattr(self, name), MamdaniConfig):
                raise ValueError(
                    f'{name} must be a MamdaniConfig, got {type(getattr(self, name)).__name__}'
                )
        for name in ('universe_in', 'n_terms', 'n_points'):
            a = getattr(self.layer1, name)
            b = getattr(self.layer2, name)
            if a != b:
                raise ValueError(f'layer1.{name} ({a!r}) and layer2.{name} ({b!r}) must be equal')
        if self.layer1.n_terms != 7:
            raise ValueError(
                f'layer n_terms must be 7 (the rule tables are 7x7), got {self.layer1.n_terms}'
            )
        if self.alpha_integral not in ALPHA_INTEGRAL:
            raise ValueError(
                f'alpha_integral must be one of {ALPHA_INTEGRAL}, got {self.alpha_integral!r}'
            )
        if self.gl_scheme not in GL_SCHEMES:
            raise ValueError(f'gl_scheme must be one of {GL_SCHEMES}, got {self.gl_scheme!r}')

    @property
    def kind_code(self) -> int:
        """``kind`` argument of the kernels: the controller's kind with the option flags."""
        code = self.controller_type.kind
        if self.alpha_integral == 'inside':
            code |= FLAG_ALPHA_INSIDE
        if self.gl_scheme == 'blocked':
            code |= FLAG_GL_BLOCKED
        return code

    @property
    def work_columns(self) -> int:
        """Columns of the kernels' ``work`` array: 3 T, plus 2 GL_BLOCK tails if blocked."""
        extra = 2 * GL_BLOCK if self.gl_scheme == 'blocked' else 0
        return 3 * self.layer1.n_terms + extra


def _fuzzy_tables(l1: MamdaniLayer, l2: MamdaniLayer) -> tuple[NDArray, ...]:
    layers = (l1, l2)
    fz_uin = np.array(l1.universe_in, dtype=np.float64)
    fz_cin = np.stack([lay.centres_in for lay in layers]).astype(np.float64)
    fz_kin = np.array([lay.k_in for lay in layers], dtype=np.float64)
    fz_grd = np.stack([lay.grid for lay in layers]).astype(np.float64)
    fz_mf = np.ascontiguousarray(np.stack([lay.mf_out for lay in layers]), dtype=np.float64)
    fz_rul = np.ascontiguousarray(np.stack([lay.rules for lay in layers]), dtype=np.int64)
    fz_mid = np.array([lay.centre_out for lay in layers], dtype=np.float64)
    return fz_uin, fz_cin, fz_kin, fz_grd, fz_mf, fz_rul, fz_mid


class FostController:
    """``N`` independent SISO FOSTFPID / FOFPID / IOSTFPID loops with one gain set each.

    Parameters
    ----------
    config : ControllerConfig
        Controller type, sample time, GL memory and fuzzy layers.
    gains : sequence of JointGains
        One per loop (``N = len(gains)``; 3 for the arm, ``P * 3`` for a batch).
    backend : {'kernel', 'numpy'}
        ``'kernel'``: one call of :func:`~.kernels_controller.controller_step_all` per step
        (numba, or plain Python without numba). ``'numpy'``: the vectorised reference.

    Notes
    -----
    :meth:`step` validates ``r`` and ``y`` (shape (N,), finite) and raises ``ValueError``
    naming the argument with the state unchanged.

    """

    def __init__(
        self,
        config: ControllerConfig,
        gains: Sequence[JointGains],
        *,
        backend: str = 'kernel',
    ) -> None:
        if not isinstance(config, ControllerConfig):
            raise ValueError(f'config must be a ControllerConfig, got {type(config).__name__}')
        if backend not in BACKENDS:
            raise ValueError(f'backend must be one of {BACKENDS}, got {backend!r}')
        gains_t = self._check_gains_seq(gains, None)
        self._config = config
        self._backend = backend
        self._kind = config.controller_type.kind
        self._code = config.kind_code
        self._inside = config.alpha_integral == 'inside'
        self._n = len(gains_t)
        self._layer1 = make_layer1(config.layer1)
        self._layer2 = make_layer2(config.layer2)
        self._gains: list[JointGains] = list(gains_t)
        n, mem = self._n, config.memory
        self._gain_arr = np.zeros((n, 6), dtype=np.float64)
        self._out = np.zeros((N_OUT, n), dtype=np.float64)
        if backend == 'kernel':
            self._packed: Packed | None = Packed(
                self._code,
                self._gain_arr,
                np.zeros((n, mem)),
                np.zeros((n, mem)),
                np.zeros(n),
                np.zeros(n),
                np.zeros((n, mem)),
                np.zeros((n, mem)),
                np.zeros(n, dtype=np.int64),
                np.zeros((n, config.work_columns)),
                *_fuzzy_tables(self._layer1, self._layer2),
            )
            self._packed_tail = tuple(self._packed[1:]) + (self._out,)
        else:
            self._packed = None
            self._gl_d = GLOperator(np.zeros(n), mem, config.h)
            self._gl_i = GLOperator(np.zeros(n), mem, config.h)
        for i, g in enumerate(self._gains):
            self._write_gains(i, g, sync=False)
        self._sync_numpy_orders()

    # ------------------------------------------------------------------ validation helpers
    def _check_gains_seq(
        self, gains: Sequence[JointGains], n: int | None
    ) -> tuple[JointGains, ...]:
        if isinstance(gains, JointGains):
            raise ValueError(
                'gains must be a sequence of JointGains (one per loop), got a single JointGains'
            )
        try:
            gains_t = tuple(gains)
        except TypeError:
            raise ValueError(
                f'gains must be a sequence of JointGains, got {type(gains).__name__}'
            ) from None
        if len(gains_t) < 1:
            raise ValueError('gains must hold at least one JointGains')
        if n is not None and len(gains_t) != n:
            raise ValueError(f'gains must hold {n} JointGains (one per loop), got {len(gains_t)}')
        for k, g in enumerate(gains_t):
            if not isinstance(g, JointGains):
                raise ValueError(f'gains[{k}] must be a JointGains, got {type(g).__name__}')
        return gains_t

    def _effective_orders(self, g: JointGains) -> tuple[float, float]:
        if self._kind == KIND_IOSTFPID:
            return 1.0, 1.0
        return g.mu, g.lam

    def _write_gains(self, i: int, g: JointGains, sync: bool = True) -> None:
        mu, lam = self._effective_orders(g)
        if self._packed is not None:
            p = self._packed
            set_loop_gains(
                i,
                self._kind,
                self._config.h,
                g.kp,
                g.kd,
                g.kupd,
                g.kupi,
                g.mu,
                g.lam,
                p.gains,
                p.wd,
                p.wi,
                p.hd,
                p.hi,
            )
            if self._config.gl_scheme == 'blocked':
                _refresh_tails(p, i)
        else:
            self._gain_arr[i] = (g.kp, g.kd, g.kupd, g.kupi, mu, lam)
            if sync:
                self._sync_numpy_orders()
        self._gains[i] = g

    def _sync_numpy_orders(self) -> None:
        if self._packed is None:
            self._gl_d.set_orders(self._gain_arr[:, 4])
            self._gl_i.set_orders(-self._gain_arr[:, 5])

    def _as_input(self, x: ArrayLike, name: str) -> NDArray[np.float64]:
        xa = np.ascontiguousarray(x, dtype=np.float64)
        if xa.shape != (self._n,):
            raise ValueError(f'{name} must have shape ({self._n},), got {xa.shape}')
        return xa

    # ------------------------------------------------------------------ public API
    @property
    def config(self) -> ControllerConfig:
        """The controller configuration."""
        return self._config

    @property
    def backend(self) -> str:
        """``'kernel'`` or ``'numpy'``."""
        return self._backend

    @property
    def n_loops(self) -> int:
        """Number of SISO loops ``N``."""
        return self._n

    @property
    def gains(self) -> tuple[JointGains, ...]:
        """The gains as given (for IOSTFPID, ``mu``/``lam`` here are ignored: see orders)."""
        return tuple(self._gains)

    @property
    def orders(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Effective ``(mu, lam)`` per loop, each shape (N,) (1, 1 for IOSTFPID)."""
        return self._gain_arr[:, 4].copy(), self._gain_arr[:, 5].copy()

    @property
    def layer1(self) -> MamdaniLayer:
        """Fuzzy layer I (Table 2)."""
        return self._layer1

    @property
    def layer2(self) -> MamdaniLayer:
        """Fuzzy layer II (Table 3)."""
        return self._layer2

    def step(self, r: ArrayLike, y: ArrayLike, *, copy: bool = True) -> StepResult:
        """Advance every loop by one sample and return its signals.

        Parameters
        ----------
        r, y : array_like, shape (N,)
            Reference and measured joint positions (rad); finite.
        copy : bool
            If False (kernel backend), the result views the internal (8, N) buffer, which the
            next step overwrites (saves one small copy).

        Raises
        ------
        ValueError
            Wrong shape or a NaN/inf in ``r`` or ``y`` (the message names it); state unchanged.

        """
        ra = self._as_input(r, 'r')
        ya = self._as_input(y, 'y')
        if self._packed is not None:
            status = controller_step_all(ra, ya, self._code, *self._packed_tail)
            if status:
                self._raise_bad(status, ra, ya)
            return StepResult(self._out.copy() if copy else self._out)
        return StepResult(self._step_numpy(ra, ya))

    def step_u(self, r: ArrayLike, y: ArrayLike) -> NDArray[np.float64]:
        """Like :meth:`step` but return only a copy of ``u`` (N·m), shape (N,)."""
        return self.step(r, y, copy=False).u.copy()

    @staticmethod
    def _raise_bad(status: int, ra: NDArray[np.float64], ya: NDArray[np.float64]) -> None:
        if status == STATUS_BAD_R:
            raise ValueError(f'r must be finite (rad), got {ra!r}')
        if status == STATUS_BAD_Y:
            raise ValueError(f'y must be finite (rad), got {ya!r}')
        raise RuntimeError(f'controller kernel returned unknown status {status}')

    def _step_numpy(self, ra: NDArray[np.float64], ya: NDArray[np.float64]) -> NDArray[np.float64]:
        if not np.all(np.isfinite(ra)):
            raise ValueError(f'r must be finite (rad), got {ra!r}')
        if not np.all(np.isfinite(ya)):
            raise ValueError(f'y must be finite (rad), got {ya!r}')
        g = self._gain_arr
        lo, hi = self._config.layer1.universe_in
        e = ra - ya
        de = self._gl_d.update(e)
        x_e = np.clip(g[:, 0] * e, lo, hi)
        x_de = np.clip(g[:, 1] * de, lo, hi)
        u_f = np.asarray(self._layer1.evaluate(x_e, x_de))
        if self._kind == KIND_FOFPID:
            alpha = np.ones(self._n)
        else:
            alpha = np.asarray(self._layer2.evaluate(x_e, x_de))
        if self._inside:
            integral = self._gl_i.update(alpha * u_f)
            u = alpha * (g[:, 2] * u_f) + g[:, 3] * integral
        else:
            integral = self._gl_i.update(u_f)
            u = alpha * (g[:, 2] * u_f + g[:, 3] * integral)
        return np.stack([e, de, x_e, x_de, u_f, alpha, integral, u])

    def reset(self) -> None:
        """Forget all history (errors and U), keep the gains."""
        if self._packed is not None:
            p = self._packed
            for i in range(self._n):
                reset_loop(i, p.ebuf, p.ubuf, p.pos)
            self._out[:] = 0.0
        else:
            self._gl_d.reset()
            self._gl_i.reset()

    def set_gains(self, i: int, gains: JointGains) -> None:
        """Replace loop ``i``'s gains between steps; its error/U history is kept.

        GL weights are recomputed (if the orders change, the new weights apply to the kept
        history).
        """
        if (
            isinstance(i, bool)
            or not isinstance(i, (int, np.integer))
            or not 0 <= int(i) < self._n
        ):
            raise ValueError(f'i must be an integer loop index in [0, {self._n - 1}], got {i!r}')
        if not isinstance(gains, JointGains):
            raise ValueError(f'gains must be a JointGains, got {type(gains).__name__}')
        self._write_gains(int(i), gains)

    def set_all_gains(self, gains: Sequence[JointGains]) -> None:
        """Replace every loop's gains (``len(gains) == N``); history kept."""
        gains_t = self._check_gains_seq(gains, self._n)
        for i, g in enumerate(gains_t):
            self._write_gains(i, g, sync=False)
        self._sync_numpy_orders()


def pack(controller: FostController) -> Packed:
    """Packed arrays of ``controller`` for a fused numba loop (see :class:`Packed`).

    For the ``'kernel'`` backend these are the controller's *live* arrays: stepping them with
    :func:`~.kernels_controller.controller_step` advances the controller itself (copy them with
    ``Packed(*(np.copy(a) if isinstance(a, np.ndarray) else a for a in p))`` for an
    independent state). For the ``'numpy'`` backend a snapshot is built from its state.
    """
    if not isinstance(controller, FostController):
        raise ValueError(f'controller must be a FostController, got {type(controller).__name__}')
    if controller._packed is not None:
        return controller._packed
    c = controller
    n = c.n_loops
    mem = c.config.memory
    h = c.config.h
    g = c._gain_arr.copy()
    wd = np.stack([gl_weights(g[i, 4], mem) for i in range(n)])
    wi = np.stack([gl_weights(-g[i, 5], mem) for i in range(n)])
    snap = Packed(
        c._code,
        g,
        wd,
        wi,
        pow_exact(h, -g[:, 4]),
        pow_exact(h, g[:, 5]),
        c._gl_d.history,
        c._gl_i.history,
        np.full(n, c._gl_d.position, dtype=np.int64),
        np.zeros((n, c.config.work_columns)),
        *_fuzzy_tables(c._layer1, c._layer2),
    )
    if c.config.gl_scheme == 'blocked':
        for i in range(n):
            _refresh_tails(snap, i)
    return snap


def _refresh_tails(p: Packed, i: int) -> None:
    """Recompute loop ``i``'s GL tails of the current block (blocked scheme) from its history."""
    q = int(p.pos[i])
    gl_block_refresh(p.wd, p.ebuf, p.work, i, q, WORK_TAIL0)
    gl_block_refresh(p.wi, p.ubuf, p.work, i, q, WORK_TAIL0 + GL_BLOCK)
