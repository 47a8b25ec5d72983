"""Reference trajectories: cubic Hermite interpolation, validation, and the reference schedule.

What the controller node's deployment inputs become (``~/joint_trajectory`` as
``joint_trajectory_controller`` takes it, a latest-value reference, or none): a
:class:`ReferenceSchedule` answers "which reference point, at time ``t``?" for every control
cycle. ROS-free (numpy and the standard library); the node only unpacks messages.

:class:`HermiteTrajectory`: between knots ``(t_i, p_i, v_i)`` and ``(t_{i+1}, p_{i+1},
v_{i+1})``, with ``d = t_{i+1} - t_i`` and ``s = (t - t_i) / d``::

    p(t) = h00(s) p_i + h10(s) d v_i + h01(s) p_{i+1} + h11(s) d v_{i+1}
    h00 = 2 s^3 - 3 s^2 + 1,  h10 = s^3 - 2 s^2 + s,  h01 = -2 s^3 + 3 s^2,  h11 = s^3 - s^2

and ``v(t) = dp/dt`` (C^1 at every knot); the first point is held before the first knot, the
last position (zero velocity) after the last. Absent velocities:
:func:`finite_difference_velocities`. :func:`validate_points` checks a message's points
(:class:`TrajectoryError`). A new trajectory takes effect at ``t_eff = max(t0, now)`` and
replaces the rest of the current one. Times in s, positions in rad, velocities in rad/s. The
schedule's rules in full: ``docs/design.md``, "The controller core".
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = [
    'HermiteTrajectory',
    'ReferencePoint',
    'ReferenceSchedule',
    'TrajectoryError',
    'TrajectoryPoints',
    'finite_difference_velocities',
    'validate_points',
]

NS_PER_S = 1_000_000_000


class TrajectoryError(ValueError):
    """A trajectory refused; the message says why.

    ``key`` names the counter: ``names``, ``length``, ``nonfinite``, ``times``, ``empty``,
    ``past``.
    """

    def __init__(self, key: str, message: str) -> None:
        super().__init__(message)
        self.key = key


@dataclass(frozen=True)
class ReferencePoint:
    """A reference sample: positions (rad), velocities (rad/s), and where it came from."""

    position: NDArray[np.float64]
    velocity: NDArray[np.float64]
    source: str


def finite_difference_velocities(times: NDArray[np.float64], positions: NDArray[np.float64],
                                 v_first: NDArray[np.float64]) -> NDArray[np.float64]:
    """Return knot velocities (m, n): ``v_first`` at the first knot, 0 at the last one.

    Interior knot ``i`` (``a = t_i - t_{i-1}``, ``b = t_{i+1} - t_i``)::

        v_i = (a^2 p_{i+1} - b^2 p_{i-1} + (b^2 - a^2) p_i) / (a b (a + b))

    (exact for a parabola through the three points).
    """
    t = np.asarray(times, dtype=float)
    p = np.asarray(positions, dtype=float)
    v = np.zeros_like(p)
    v[0] = v_first
    if len(t) > 2:
        a = (t[1:-1] - t[:-2])[:, None]
        b = (t[2:] - t[1:-1])[:, None]
        v[1:-1] = (a * a * p[2:] - b * b * p[:-2] + (b * b - a * a) * p[1:-1]) / (
            a * b * (a + b))
    if len(t) > 1:
        v[-1] = 0.0
    return v


class HermiteTrajectory:
    """Piecewise cubic Hermite curve through knots ``(t_i, p_i, v_i)`` (see the module notes).

    Parameters
    ----------
    times : (m,) array
        Knot times (s), strictly increasing, finite, m >= 1.
    positions, velocities : (m, n) arrays
        Knot positions (rad) and velocities (rad/s), finite.

    Raises
    ------
    TrajectoryError
        Shapes that disagree, non-finite values, times not strictly increasing.

    """

    def __init__(self, times: Sequence[float] | NDArray[np.float64],
                 positions: Sequence[Sequence[float]] | NDArray[np.float64],
                 velocities: Sequence[Sequence[float]] | NDArray[np.float64]) -> None:
        t = np.array(times, dtype=float)
        p = np.array(positions, dtype=float)
        v = np.array(velocities, dtype=float)
        if t.ndim != 1 or t.size < 1:
            raise TrajectoryError('empty', f'need at least one knot time, got shape {t.shape}')
        if p.ndim != 2 or p.shape[0] != t.size or v.shape != p.shape:
            raise TrajectoryError('length', f'positions {p.shape} and velocities {v.shape} '
                                  f'must be ({t.size}, n)')
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(p)) and np.all(np.isfinite(v))):
            raise TrajectoryError('nonfinite', 'knot times, positions and velocities must be '
                                  'finite')
        if np.any(np.diff(t) <= 0.0):
            i = int(np.argmax(np.diff(t) <= 0.0))
            raise TrajectoryError('times', f'knot times must increase strictly: t[{i + 1}] = '
                                  f'{t[i + 1]:g} s after t[{i}] = {t[i]:g} s')
        for a in (t, p, v):
            a.setflags(write=False)
        self.times, self.positions, self.velocities = t, p, v

    @property
    def end(self) -> float:
        """Time of the last knot (s)."""
        return float(self.times[-1])

    def sample(self, t: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Return position (n,) and velocity (n,) at time ``t`` (s; held outside the knots)."""
        ts = self.times
        if t == ts[0]:
            return self.positions[0].copy(), self.velocities[0].copy()
        if t < ts[0] or t >= ts[-1]:
            k = 0 if t < ts[0] else -1
            return self.positions[k].copy(), np.zeros(self.positions.shape[1])
        i = int(np.searchsorted(ts, t, side='right')) - 1
        d = float(ts[i + 1] - ts[i])
        s = (t - float(ts[i])) / d
        s2, s3 = s * s, s * s * s
        p0, p1 = self.positions[i], self.positions[i + 1]
        m0, m1 = d * self.velocities[i], d * self.velocities[i + 1]
        pos = ((2 * s3 - 3 * s2 + 1) * p0 + (s3 - 2 * s2 + s) * m0
               + (-2 * s3 + 3 * s2) * p1 + (s3 - s2) * m1)
        vel = ((6 * s2 - 6 * s) * p0 + (3 * s2 - 4 * s + 1) * m0
               + (-6 * s2 + 6 * s) * p1 + (3 * s2 - 2 * s) * m1) / d
        return pos, vel


@dataclass(frozen=True)
class TrajectoryPoints:
    """A validated trajectory message, in the controller's joint order.

    ``times`` (m,) s from the start, strictly increasing, >= 0; ``positions`` (m, n) rad;
    ``velocities`` (m, n) rad/s or None (absent in every point).
    """

    times: NDArray[np.float64]
    positions: NDArray[np.float64]
    velocities: NDArray[np.float64] | None


def validate_points(joint_names: Sequence[str], joints: Sequence[str],
                    times: Sequence[float], positions: Sequence[Sequence[float]],
                    velocities: Sequence[Sequence[float]]) -> TrajectoryPoints:
    """Check a trajectory message and map it to the order of ``joints``.

    Parameters
    ----------
    joint_names : sequence of str
        The message's ``joint_names``: every one of ``joints``, once, in any order.
    joints : sequence of str
        The controller's joints.
    times : sequence of float
        ``time_from_start`` of each point (s).
    positions : sequence of sequences of float
        Per point, one position per name (rad).
    velocities : sequence of sequences of float
        Per point, one velocity per name (rad/s), or empty in every point.

    Raises
    ------
    TrajectoryError
        Unknown, duplicate or missing names (``names``); no points (``empty``); a point whose
        positions or velocities do not match the names (``length``); NaN or inf (``nonfinite``);
        negative or not strictly increasing times (``times``).

    """
    names = list(joint_names)
    unknown = [j for j in names if j not in joints]
    if unknown:
        raise TrajectoryError('names', f'unknown joints {unknown} (controlled: {list(joints)})')
    if len(set(names)) != len(names):
        raise TrajectoryError('names', f'duplicate joint names in {names}')
    missing = [j for j in joints if j not in names]
    if missing:
        raise TrajectoryError('names', f'joints {missing} missing (every controlled joint must '
                              'be named)')
    m = len(times)
    if m == 0:
        raise TrajectoryError('empty', 'no points')
    if len(positions) != m or len(velocities) != m:
        raise TrajectoryError('length', 'points, positions and velocities disagree in number')
    n = len(names)
    with_v = [len(v) != 0 for v in velocities]
    if any(with_v) and not all(with_v):
        raise TrajectoryError('length', 'velocities given in some points and not in others')
    for k in range(m):
        if len(positions[k]) != n:
            raise TrajectoryError('length', f'point {k}: {len(positions[k])} positions for '
                                  f'{n} joint names')
        if with_v[k] and len(velocities[k]) != n:
            raise TrajectoryError('length', f'point {k}: {len(velocities[k])} velocities for '
                                  f'{n} joint names')
    t = np.array(times, dtype=float)
    order = [names.index(j) for j in joints]
    p = np.array(positions, dtype=float).reshape(m, n)[:, order]
    v = np.array(velocities, dtype=float).reshape(m, n)[:, order] if all(with_v) else None
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(p))
            and (v is None or np.all(np.isfinite(v)))):
        raise TrajectoryError('nonfinite', 'NaN or infinite time, position or velocity')
    if t[0] < 0.0:
        raise TrajectoryError('times', f'time_from_start of point 0 = {t[0]:g} s is negative')
    bad = np.flatnonzero(np.diff(t) <= 0.0)
    if bad.size:
        i = int(bad[0])
        raise TrajectoryError('times', f'time_from_start must increase strictly: point {i + 1} '
                              f'at {t[i + 1]:g} s after point {i} at {t[i]:g} s')
    return TrajectoryPoints(t, p, v)


@dataclass(frozen=True)
class _Entry:
    """One piece of the schedule: from ``effective_ns`` on, a curve started at ``start_ns``."""

    effective_ns: int
    start_ns: int
    curve: HermiteTrajectory
    source: str  # 'trajectory', or the source of a held point


class ReferenceSchedule:
    """The reference over time: trajectories and held points, each replacing the rest.

    Times are integer nanoseconds of the node's clock. :meth:`sample` gives the point at a
    time (None before anything was scheduled); the source is ``'trajectory'`` inside a
    trajectory, ``'trajectory_end'`` after its last point, or the source of a held point.
    """

    def __init__(self, n: int) -> None:
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise ValueError(f'n = {n!r} joints must be an integer >= 1')
        self.n = n
        self._entries: list[_Entry] = []

    @property
    def empty(self) -> bool:
        """Nothing scheduled yet."""
        return not self._entries

    def clear(self) -> None:
        """Forget everything."""
        self._entries.clear()

    def _keep_before(self, effective_ns: int, now_ns: int) -> None:
        """Drop the pieces the new one (from ``effective_ns``) replaces and the spent ones.

        A piece effective at or after ``effective_ns`` is replaced; of the pieces before it,
        those superseded by a piece already in effect at ``now_ns`` are never sampled again.
        The piece in effect now and every one scheduled between now and ``effective_ns`` stay.
        """
        kept = [e for e in self._entries if e.effective_ns < effective_ns]
        active = [i for i, e in enumerate(kept) if e.effective_ns <= now_ns]
        self._entries = kept[active[-1]:] if active else kept

    def hold(self, position: Sequence[float] | NDArray[np.float64],
             velocity: Sequence[float] | NDArray[np.float64] | None, at_ns: int,
             source: str, now_ns: int | None = None) -> None:
        """Hold ``position`` (with ``velocity``, default 0) from ``at_ns`` on.

        ``now_ns`` (default ``at_ns``): the present, for a hold scheduled later than now (the
        pieces in effect until then are kept).
        """
        p = np.asarray(position, dtype=float).reshape(1, self.n)
        v = (np.zeros_like(p) if velocity is None
             else np.asarray(velocity, dtype=float).reshape(1, self.n))
        curve = HermiteTrajectory([0.0], p, v)
        self._keep_before(int(at_ns), int(at_ns if now_ns is None else now_ns))
        self._entries.append(_Entry(int(at_ns), int(at_ns), curve, source))

    def sample(self, t_ns: int) -> ReferencePoint | None:
        """Return the reference at ``t_ns`` (None before the first scheduled piece)."""
        entry = None
        for e in self._entries:
            if e.effective_ns <= t_ns:
                entry = e
        if entry is None:
            return None
        t = (t_ns - entry.start_ns) / NS_PER_S
        pos, vel = entry.curve.sample(t)
        source = entry.source
        if source == 'trajectory':
            if t >= entry.curve.end:
                source = 'trajectory_end'
        elif entry.curve.times.size == 1:
            vel = entry.curve.velocities[0].copy()  # a held point keeps its velocity
        return ReferencePoint(pos, vel, source)

    def accept(self, points: TrajectoryPoints, start_ns: int, now_ns: int) -> int:
        """Schedule a validated trajectory started at ``start_ns`` (0 = ``now_ns``).

        Returns the number of knots of the curve (the starting knot included).

        Raises
        ------
        TrajectoryError
            ``past``: every point is at or before the time it takes effect.

        """
        t0 = int(now_ns if start_ns == 0 else start_ns)
        eff = max(t0, int(now_ns))
        rel = (eff - t0) / NS_PER_S
        times, pos, vel = points.times, points.positions, points.velocities
        prefix = times[0] > 0.0 or rel > 0.0  # start from the current reference
        keep = times > rel if prefix else np.ones(times.size, bool)
        if not keep.any():
            raise TrajectoryError('past', f'the last point at {times[-1]:g} s after the start '
                                  f'is {rel - times[-1]:.6g} s in the past')
        times, pos = times[keep], pos[keep]
        vel = vel[keep] if vel is not None else None
        if prefix:
            here = self.sample(eff)
            if here is None:
                raise TrajectoryError('empty', 'no current reference to start from (the first '
                                      'point must be at time_from_start 0)')
            times = np.concatenate([[rel], times])
            pos = np.vstack([here.position, pos])
            v0 = here.velocity
            vel = (finite_difference_velocities(times, pos, v0) if vel is None
                   else np.vstack([v0, vel]))
        elif vel is None:
            vel = finite_difference_velocities(times, pos, np.zeros(self.n))
        curve = HermiteTrajectory(times, pos, vel)
        self._keep_before(eff, int(now_ns))
        self._entries.append(_Entry(eff, t0, curve, 'trajectory'))
        return int(times.size)

