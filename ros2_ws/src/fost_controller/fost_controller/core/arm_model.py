"""Rigid-body model of a planar serial arm of revolute z-joints (nominal model for baselines).

A generic model, independent of the printed equations of the plant (the simulator's eqs. 1-19),
used by the model-based baseline :mod:`.computed_torque` and as an independent check of the
plant. It is built from a URDF (:meth:`ArmModel.from_urdf`) or directly from link lengths and
tip masses (:meth:`ArmModel.from_lengths`). SI units: m, kg, rad, s, N·m.

Geometry: joint ``i`` sits at ``(x_i, y_i)`` with a fixed rotation ``yaw_i`` in the frame of
body ``i - 1``, axis ``s_i z`` (``s_i = +-1``); body ``i`` has mass ``m_i`` at ``c_i`` and
inertia ``izz_i``; gravity is ``(0, -g)`` in the base frame (``g`` = 9.8 m/s^2 by default).

Dynamics: ``tau = M(q) qdd + b(q, qd)`` with ``M(q) = sum_i m_i J_i^T J_i + izz_i j_i^T j_i``
(``J_i``, ``j_i`` the Jacobians of the centre of mass and of the angle of body ``i``) and
``b(q, qd) = C(q, qd) qd + G(q)`` by the recursive Newton-Euler algorithm (RNEA) at ``qdd =
0``. :meth:`ArmModel.inverse_dynamics` is the full RNEA; the mass matrix from the Jacobians is a
second, independent route (the tests check ``RNEA(q, qd, qdd) = M qdd + b``). All state methods
broadcast over leading dimensions: ``q`` of shape ``(..., n)``. Geometry and dynamics in full:
``docs/design.md``, "The controller core".
"""

from __future__ import annotations

import math
from collections.abc import Sequence, Sized
from numbers import Real
from typing import NamedTuple, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .planar_urdf import parse_planar_chain

__all__ = ['DEFAULT_G', 'PAPER_LENGTHS', 'PAPER_MASSES', 'ArmModel']

#: Gravitational acceleration of the paper (m/s^2), along -y of the base frame.
DEFAULT_G = 9.8

#: Link lengths l1, l2, l3 of the paper (m).
PAPER_LENGTHS = (0.8, 0.4, 0.2)

#: Tip masses m1, m2, m3 of the paper (kg), nominal (m3 = 0.1 before the mass study).
PAPER_MASSES = (0.1, 0.1, 0.1)

def _real(name: str, value: object, *, low: float | None = None) -> float:
    """Return ``value`` as a finite float (``>= low`` if given), else raise ValueError."""
    rng = 'finite' if low is None else f'finite >= {low:g}'
    if isinstance(value, bool) or not isinstance(value, Real):
        raise ValueError(f'{name} = {value!r} is not a real number; valid range: {rng}')
    v = float(value)
    if not math.isfinite(v) or (low is not None and v < low):
        raise ValueError(f'{name} = {value!r} is out of range; valid range: {rng}')
    return v


def _array(
    name: str, value: object, shape: tuple[int, ...], *, low: float | None = None
) -> NDArray[np.float64]:
    """Return ``value`` as a new read-only finite float64 array of ``shape``, else ValueError."""
    rng = 'finite' if low is None else f'finite >= {low:g}'
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f'{name} = {value!r} is not a numeric array of shape {shape}') from None
    if arr.shape != shape:
        raise ValueError(f'{name} must have shape {shape}, got {arr.shape}')
    bad = ~np.isfinite(arr) if low is None else ~(np.isfinite(arr) & (arr >= low))
    if np.any(bad):
        raise ValueError(f'{name} = {arr.tolist()} is out of range; valid range: {rng}')
    arr.setflags(write=False)
    return arr


class ArmModel:
    """Planar serial chain of ``n`` revolute z-joints with one rigid body per joint.

    Immutable: the arrays it exposes are read-only; :meth:`with_masses` returns a new model.

    Parameters
    ----------
    joint_origins : array_like, shape (n, 3)
        Row ``i``: ``(x, y, yaw)`` of joint ``i + 1`` in the frame of the body before it (the
        base for joint 1): position in m, fixed rotation in rad; finite.
    tip : array_like, shape (2,)
        Position of the tip (end-effector frame) in the frame of the last body (m); finite.
    masses : array_like, shape (n,)
        Mass of each body (kg), finite >= 0.
    com : array_like, shape (n, 2)
        Centre of mass of each body in its own frame (m); finite.
    izz : array_like, shape (n,), optional
        Rotational inertia of each body about its centre of mass and the z axis (kg·m^2),
        finite >= 0; default 0 (point masses).
    axes : array_like, shape (n,), optional
        Axis sign ``s_i`` of each joint (+1: axis +z, -1: axis -z); default all +1.
    joint_names : sequence of str, optional
        Names of the joints; default ``joint1 .. jointn``.
    effort_limits : array_like, shape (n,), optional
        Torque limits (N·m), finite > 0 or inf; default inf. Informational (the controllers
        saturate with their own limits).

    Raises
    ------
    ValueError
        A parameter of the wrong shape or out of range (the message names it, its value and
        the valid range).

    """

    def __init__(
        self,
        joint_origins: ArrayLike,
        tip: ArrayLike,
        masses: ArrayLike,
        com: ArrayLike,
        izz: ArrayLike | None = None,
        *,
        axes: ArrayLike | None = None,
        joint_names: Sequence[str] | None = None,
        effort_limits: ArrayLike | None = None,
    ) -> None:
        try:
            n = len(cast('Sized', joint_origins))  # a scalar raises TypeError
        except TypeError:
            raise ValueError(
                f'joint_origins = {joint_origins!r} must be a sequence of (x, y, yaw) rows'
            ) from None
        if n < 1:
            raise ValueError('joint_origins must hold at least one joint; valid range: n >= 1')
        self._n = n
        self._origins = _array('joint_origins', joint_origins, (n, 3))
        self._tip = _array('tip', tip, (2,))
        self._masses = _array('masses', masses, (n,), low=0.0)
        self._com = _array('com', com, (n, 2))
        self._izz = _array('izz', np.zeros(n) if izz is None else izz, (n,), low=0.0)
        axes_arr = _array('axes', np.ones(n) if axes is None else axes, (n,))
        if not np.all(np.abs(axes_arr) == 1.0):
            raise ValueError(f'axes = {axes_arr.tolist()} is out of range; valid values: +1, -1')
        self._axes = axes_arr
        if joint_names is None:
            joint_names = tuple(f'joint{i + 1}' for i in range(n))
        names = tuple(joint_names)
        if len(names) != n or not all(isinstance(s, str) and s for s in names):
            raise ValueError(
                f'joint_names = {joint_names!r} must be {n} non-empty strings'
            )
        if len(set(names)) != n:
            raise ValueError(f'joint_names = {joint_names!r} must be distinct')
        self._names = names
        lim = np.full(n, np.inf) if effort_limits is None else effort_limits
        lim_arr = np.array(lim, dtype=np.float64)
        if lim_arr.shape != (n,) or np.any(np.isnan(lim_arr)) or np.any(lim_arr <= 0.0):
            raise ValueError(
                f'effort_limits = {lim!r} is out of range; valid range: shape ({n},), > 0 '
                '(inf allowed)'
            )
        lim_arr.setflags(write=False)
        self._limits = lim_arr
        if float(np.sum(self._masses)) <= 0.0 and float(np.sum(self._izz)) <= 0.0:
            raise ValueError(
                f'masses = {self._masses.tolist()} and izz = {self._izz.tolist()}: the arm '
                'has no inertia; valid range: some mass or izz > 0'
            )
        # Positions of joints 2..n in the previous body frame, the tip in the last body frame.
        self._offsets = np.concatenate([self._origins[1:, :2], self._tip[None, :]], axis=0)
        self._lengths = np.hypot(self._offsets[:, 0], self._offsets[:, 1])
        self._lengths.setflags(write=False)
        # Prefix / suffix sums over the joint axis as products with triangular matrices:
        # (x @ prefix)_i = sum_{j<=i} x_j, prefix_excl: j < i, suffix: j >= i, suffix_excl: j > i.
        self._prefix = np.triu(np.ones((n, n)))
        self._prefix_excl = np.triu(np.ones((n, n)), 1)
        self._suffix = np.tril(np.ones((n, n)))
        self._suffix_excl = np.tril(np.ones((n, n)), -1)
        # weight[i, k] = s_k if joint k moves body i (k <= i), else 0: the angular Jacobians.
        self._weight = np.tril(np.ones((n, n))) * self._axes
        self._rot_inertia = np.einsum('ij,ik,i->jk', self._weight, self._weight, self._izz)

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_lengths(
        cls,
        lengths: ArrayLike = PAPER_LENGTHS,
        masses: ArrayLike = PAPER_MASSES,
        *,
        joint_names: Sequence[str] | None = None,
        effort_limits: ArrayLike | None = None,
    ) -> ArmModel:
        """Point masses at the link tips on a straight chain: the paper's arm model.

        Joint ``i + 1`` sits at the tip of link ``i``, ``(l_i, 0)`` in body ``i``'s frame, with
        zero yaw and axis +z; body ``i``'s mass ``m_i`` is at that tip with ``izz = 0``.

        Parameters
        ----------
        lengths : array_like, shape (n,)
            Link lengths (m), finite > 0; default the paper's ``(0.8, 0.4, 0.2)``.
        masses : array_like, shape (n,)
            Tip masses (kg), finite > 0; default the paper's ``(0.1, 0.1, 0.1)``.
        joint_names, effort_limits
            As for :class:`ArmModel`.

        Returns
        -------
        ArmModel

        """
        try:
            n = len(cast('Sized', lengths))  # a scalar raises TypeError
        except TypeError:
            raise ValueError(f'lengths = {lengths!r} must be a sequence of floats') from None
        lens = _array('lengths', lengths, (n,), low=0.0)
        if n < 1 or np.any(lens <= 0.0):
            raise ValueError(
                f'lengths = {lens.tolist()} is out of range; valid range: n >= 1, finite > 0'
            )
        m = _array('masses', masses, (n,), low=0.0)
        if np.any(m <= 0.0):
            raise ValueError(f'masses = {m.tolist()} is out of range; valid range: finite > 0')
        origins = np.zeros((n, 3))
        origins[1:, 0] = lens[:-1]
        com = np.stack([lens, np.zeros(n)], axis=-1)
        return cls(
            origins,
            (lens[-1], 0.0),
            m,
            com,
            joint_names=joint_names,
            effort_limits=effort_limits,
        )

    @classmethod
    def from_urdf(cls, xml_text: str) -> ArmModel:
        """Build the model from the text of a URDF of a planar serial chain.

        The rules (chain order, fixed joints welded, planarity, the tip) are those of
        :func:`.planar_urdf.parse_planar_chain`.

        Parameters
        ----------
        xml_text : str
            URDF document (``<robot>`` root).

        Returns
        -------
        ArmModel
            Joint names, effort limits (``<limit effort>``; inf for ``continuous`` joints
            without one), masses, centres of mass and geometry from the URDF.

        Raises
        ------
        ValueError
            Unparsable XML, not a serial chain, a non-planar or unsupported joint type
            (prismatic, floating, planar), or an invalid number.

        """
        c = parse_planar_chain(xml_text)
        return cls(
            c.origins,
            c.tip,
            c.masses,
            c.com,
            c.izz,
            axes=c.axes,
            joint_names=c.joint_names,
            effort_limits=c.effort_limits,
        )

    def with_masses(self, masses: ArrayLike) -> ArmModel:
        """Return a copy with the body masses replaced (kg), geometry and inertias kept."""
        return ArmModel(
            self._origins,
            self._tip,
            masses,
            self._com,
            self._izz,
            axes=self._axes,
            joint_names=self._names,
            effort_limits=self._limits,
        )

    # ------------------------------------------------------------------ properties
    @property
    def n_joints(self) -> int:
        """Number of joints ``n``."""
        return self._n

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Joint names, in chain order."""
        return self._names

    @property
    def joint_origins(self) -> NDArray[np.float64]:
        """``(n, 3)`` rows ``(x, y, yaw)`` of each joint in the previous body frame (m, rad)."""
        return self._origins

    @property
    def tip(self) -> NDArray[np.float64]:
        """Tip position in the last body frame (m), shape (2,)."""
        return self._tip

    @property
    def lengths(self) -> NDArray[np.float64]:
        """Link lengths (m): distance from joint ``i`` to joint ``i + 1`` (to the tip for n)."""
        return self._lengths

    @property
    def masses(self) -> NDArray[np.float64]:
        """Body masses (kg), shape (n,)."""
        return self._masses

    @property
    def com(self) -> NDArray[np.float64]:
        """Centres of mass in the body frames (m), shape (n, 2)."""
        return self._com

    @property
    def izz(self) -> NDArray[np.float64]:
        """Rotational inertias about the centres of mass (kg·m^2), shape (n,)."""
        return self._izz

    @property
    def axes(self) -> NDArray[np.float64]:
        """Axis signs ``s_i`` (+1 or -1), shape (n,)."""
        return self._axes

    @property
    def effort_limits(self) -> NDArray[np.float64]:
        """Torque limits (N·m), shape (n,) (inf where none was given)."""
        return self._limits

    def __repr__(self) -> str:
        return (
            f'ArmModel(joints={list(self._names)}, lengths={self._lengths.tolist()}, '
            f'masses={self._masses.tolist()}, com={self._com.tolist()}, '
            f'izz={self._izz.tolist()}, axes={self._axes.tolist()})'
        )

    # ------------------------------------------------------------------ kinematics
    def _vec(self, name: str, x: ArrayLike) -> NDArray[np.float64]:
        a = np.asarray(x, dtype=np.float64)
        if a.shape[-1:] != (self._n,):
            raise ValueError(f'{name} must have shape (..., {self._n}), got {a.shape}')
        return a

    def _kin(self, q: NDArray[np.float64]) -> _Kin:
        """Planar kinematics of every body, as x/y component arrays of shape (..., n).

        ``phi_i = sum_{k<=i} (yaw_k + s_k q_k)``; ``seg_i = R(phi_i) o_{i+1}`` is the segment
        from joint ``i`` to joint ``i + 1`` (to the tip for the last body); joint positions
        ``p_i = p_1 + sum_{k<i} seg_k`` (``p_1`` = joint 1's origin); ``rc_i = R(phi_i) com_i``
        is the vector from joint ``i`` to the centre of mass ``c_i = p_i + rc_i``.
        """
        phi = (self._origins[:, 2] + self._axes * q) @ self._prefix
        cos, sin = np.cos(phi), np.sin(phi)
        ox, oy = self._offsets[:, 0], self._offsets[:, 1]
        sx, sy = cos * ox - sin * oy, sin * ox + cos * oy
        px = self._origins[0, 0] + sx @ self._prefix_excl
        py = self._origins[0, 1] + sy @ self._prefix_excl
        cx, cy = self._com[:, 0], self._com[:, 1]
        rx, ry = cos * cx - sin * cy, sin * cx + cos * cy
        return _Kin(px, py, sx, sy, rx, ry)

    def forward_kinematics(self, q: ArrayLike) -> NDArray[np.float64]:
        """Positions of the tips of the links in the base frame.

        The tip of link ``i < n`` is joint ``i + 1``; the tip of link ``n`` is :attr:`tip`.
        For the paper's arm, ``x_i = sum_{k<=i} l_k cos(q_1 + ... + q_k)`` and
        ``y_i = sum_{k<=i} l_k sin(q_1 + ... + q_k)``.

        Parameters
        ----------
        q : array_like, shape (..., n)
            Joint angles (rad).

        Returns
        -------
        ndarray, shape (..., n, 2)
            ``[[x_1, y_1], ..., [x_n, y_n]]`` (m); y points up (against gravity).

        """
        k = self._kin(self._vec('q', q))
        return np.stack([k.px + k.sx, k.py + k.sy], axis=-1)

    def com_positions(self, q: ArrayLike) -> NDArray[np.float64]:
        """Centres of mass of the bodies in the base frame (m), shape (..., n, 2)."""
        k = self._kin(self._vec('q', q))
        return np.stack([k.px + k.rx, k.py + k.ry], axis=-1)

    def _jac(self, k: _Kin) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Return the x and y rows of the com Jacobians, ``Jx[..., i, j] = d x_{c,i} / d q_j``."""
        # d[..., i, j] = c_i - p_j; column j of J_i is s_j perp(c_i - p_j) for j <= i.
        dx = (k.px + k.rx)[..., :, None] - k.px[..., None, :]
        dy = (k.py + k.ry)[..., :, None] - k.py[..., None, :]
        return -dy * self._weight, dx * self._weight

    def com_jacobians(self, q: ArrayLike) -> NDArray[np.float64]:
        """Jacobians ``J_i = d c_i / d q`` of the centres of mass.

        Column ``k`` of ``J_i`` is ``s_k perp(c_i - p_k)`` for ``k <= i`` and 0 otherwise
        (``perp(x, y) = (-y, x)``).

        Parameters
        ----------
        q : array_like, shape (..., n)
            Joint angles (rad).

        Returns
        -------
        ndarray, shape (..., n, 2, n)
            ``J[..., i, :, k]`` in m/rad.

        """
        jx, jy = self._jac(self._kin(self._vec('q', q)))
        return np.stack([jx, jy], axis=-2)

    # ------------------------------------------------------------------ dynamics
    def _mass(self, k: _Kin) -> NDArray[np.float64]:
        jx, jy = self._jac(k)
        mjx = self._masses[:, None] * jx
        mjy = self._masses[:, None] * jy
        return (
            np.swapaxes(jx, -1, -2) @ mjx + np.swapaxes(jy, -1, -2) @ mjy + self._rot_inertia
        )

    def _rnea(
        self,
        k: _Kin,
        qd: NDArray[np.float64],
        qdd: NDArray[np.float64] | None,
        g: float,
    ) -> NDArray[np.float64]:
        omega = (self._axes * qd) @ self._prefix
        w2 = omega * omega
        if qdd is None:
            # alpha = 0 (bias only): fewer terms.
            tx, ty = -w2 * k.sx, -w2 * k.sy
            ax = tx @ self._prefix_excl - w2 * k.rx
            ay = g + ty @ self._prefix_excl - w2 * k.ry
            moment: float | NDArray[np.float64] = 0.0
        else:
            alpha = (self._axes * qdd) @ self._prefix
            tx = -alpha * k.sy - w2 * k.sx
            ty = alpha * k.sx - w2 * k.sy
            ax = tx @ self._prefix_excl - alpha * k.ry - w2 * k.rx
            ay = g + ty @ self._prefix_excl + alpha * k.rx - w2 * k.ry
            moment = self._izz * alpha
        fx, fy = self._masses * ax, self._masses * ay
        # f_{i+1} = sum_{j>i} F_j, n_i = sum_{j>=i} (moment + rc x F + seg x f_next)_j.
        gx, gy = fx @ self._suffix_excl, fy @ self._suffix_excl
        terms = moment + (k.rx * fy - k.ry * fx) + (k.sx * gy - k.sy * gx)
        return self._axes * (terms @ self._suffix)

    def mass_matrix(self, q: ArrayLike) -> NDArray[np.float64]:
        """Mass matrix ``M(q) = sum_i m_i J_i^T J_i + izz_i j_i^T j_i`` (kg·m^2).

        Parameters
        ----------
        q : array_like, shape (..., n)
            Joint angles (rad).

        Returns
        -------
        ndarray, shape (..., n, n)
            Symmetric positive (semi-)definite mass matrix.

        """
        return self._mass(self._kin(self._vec('q', q)))

    def inverse_dynamics(
        self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, g: float = DEFAULT_G
    ) -> NDArray[np.float64]:
        """Joint torques ``tau = M(q) qdd + C(q, qd) qd + G(q)`` by recursive Newton-Euler.

        Forward recursion (base to tip), with the base accelerating at ``(0, g)`` to account
        for gravity ``(0, -g)``: ``omega_i = omega_{i-1} + s_i qd_i``,
        ``alpha_i = alpha_{i-1} + s_i qdd_i``, joint acceleration
        ``a_{p,i} = a_{p,i-1} + alpha_{i-1} perp(seg_{i-1}) - omega_{i-1}^2 seg_{i-1}``,
        centre-of-mass acceleration ``a_{c,i} = a_{p,i} + alpha_i perp(rc_i) - omega_i^2 rc_i``
        and force ``F_i = m_i a_{c,i}``. Backward recursion (tip to base): joint force
        ``f_i = F_i + f_{i+1}``, moment about joint ``i``
        ``n_i = izz_i alpha_i + rc_i x F_i + seg_i x f_{i+1} + n_{i+1}``, ``tau_i = s_i n_i``.
        The recursions are evaluated as prefix and suffix sums over the joints.

        Parameters
        ----------
        q, qd, qdd : array_like, shape (..., n)
            Joint angles (rad), velocities (rad/s) and accelerations (rad/s^2); broadcast.
        g : float
            Gravitational acceleration along -y of the base frame (m/s^2), finite.

        Returns
        -------
        ndarray, shape (..., n)
            Joint torques (N·m).

        """
        gv = _real('g', g)
        qa, qda, qdda = np.broadcast_arrays(
            self._vec('q', q), self._vec('qd', qd), self._vec('qdd', qdd)
        )
        return self._rnea(self._kin(qa), qda, qdda, gv)

    def bias(self, q: ArrayLike, qd: ArrayLike, g: float = DEFAULT_G) -> NDArray[np.float64]:
        """Bias torques ``b(q, qd) = C(q, qd) qd + G(q)`` (N·m): RNEA at ``qdd = 0``.

        ``tau = M(q) qdd + b(q, qd)``.

        Parameters
        ----------
        q, qd : array_like, shape (..., n)
            Joint angles (rad) and velocities (rad/s).
        g : float
            Gravitational acceleration along -y (m/s^2).

        Returns
        -------
        ndarray, shape (..., n)

        """
        gv = _real('g', g)
        qa, qda = np.broadcast_arrays(self._vec('q', q), self._vec('qd', qd))
        return self._rnea(self._kin(qa), qda, None, gv)

    def mass_matrix_and_bias(
        self, q: ArrayLike, qd: ArrayLike, g: float = DEFAULT_G
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(M(q), b(q, qd))`` sharing one kinematics pass (shapes (..., n, n) and (..., n))."""
        gv = _real('g', g)
        qa, qda = np.broadcast_arrays(self._vec('q', q), self._vec('qd', qd))
        k = self._kin(qa)
        return self._mass(k), self._rnea(k, qda, None, gv)

    def gravity(self, q: ArrayLike, g: float = DEFAULT_G) -> NDArray[np.float64]:
        """Gravity torques ``G(q) = dV/dq`` (N·m), shape (..., n): RNEA at ``qd = qdd = 0``."""
        qa = self._vec('q', q)
        return self.bias(qa, np.zeros_like(qa), g)

    def forward_dynamics(
        self, q: ArrayLike, qd: ArrayLike, tau: ArrayLike, g: float = DEFAULT_G
    ) -> NDArray[np.float64]:
        """Joint accelerations ``qdd = M(q)^-1 (tau - b(q, qd))`` (rad/s^2), shape (..., n).

        Parameters
        ----------
        q, qd : array_like, shape (..., n)
            Joint angles (rad) and velocities (rad/s).
        tau : array_like, shape (..., n)
            Joint torques (N·m).
        g : float
            Gravitational acceleration along -y (m/s^2).

        """
        m, b = self.mass_matrix_and_bias(q, qd, g)
        rhs = self._vec('tau', tau) - b
        m = np.broadcast_to(m, rhs.shape[:-1] + m.shape[-2:])
        return np.linalg.solve(m, rhs[..., None])[..., 0]

    def kinetic_energy(self, q: ArrayLike, qd: ArrayLike) -> NDArray[np.float64]:
        """Kinetic energy ``T = sum_i m_i |J_i qd|^2 / 2 + izz_i (j_i qd)^2 / 2`` (J)."""
        qda = self._vec('qd', qd)
        qa = np.broadcast_to(self._vec('q', q), qda.shape)
        jx, jy = self._jac(self._kin(qa))
        vx = np.einsum('...ik,...k->...i', jx, qda)
        vy = np.einsum('...ik,...k->...i', jy, qda)
        w = (self._axes * qda) @ self._prefix
        return 0.5 * np.sum(self._masses * (vx * vx + vy * vy) + self._izz * w * w, axis=-1)

    def potential_energy(self, q: ArrayLike, g: float = DEFAULT_G) -> NDArray[np.float64]:
        """Gravitational potential energy ``V = g sum_i m_i y_{c,i}`` (J), zero at base height."""
        gv = _real('g', g)
        k = self._kin(self._vec('q', q))
        return gv * np.sum(self._masses * (k.py + k.ry), axis=-1)


class _Kin(NamedTuple):
    """Kinematic quantities of :meth:`ArmModel._kin`, x/y components, each shape (..., n)."""

    px: NDArray[np.float64]
    py: NDArray[np.float64]
    sx: NDArray[np.float64]
    sy: NDArray[np.float64]
    rx: NDArray[np.float64]
    ry: NDArray[np.float64]
